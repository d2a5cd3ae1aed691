# Paper V-A, "Performance analysis" (Fig. 2, Fig. 5): two rectangular rooms, on the authors' own map.
# The robots are in the large room (the paper: 40 x 8 m) and have no access to the small room (the
# paper: 2 x 2 m), which holds the target. The robots cannot enter it to detect the child, so they
# must make sure the child is not in the large room: the episode is complete when the belief mass
# left in the large room falls below episode.clear_threshold (the paper's completion time).
#
# Where every number comes from. The paper gives the room sizes, p_ini = (-25, 0), p_end = (25, 0),
# and for this first study 4 robots at 2 m/s, sigma = 0.15 and N = 1000. It does not say where the
# small room is or where the robots start; those come from the authors' public repository
# jmisrbackup/monarch_active_perception at commit 610bc33 (September 2015, the one matching the
# paper; later commits changed the map):
# - map.rooms: stage_simulation/maps/prueba.bmp with stage_simulation/config/prueba.yaml
#   (0.05 m per pixel, origin (-20.475, -11.5), free = grey level 255). Its free space has exactly
#   two connected parts: the large room x in [-20.075, 19.725], y in [-4.60, 3.00] (39.8 x 7.6 m)
#   and the small room x in [-2.425, -0.375], y in [3.30, 5.25] (2.05 x 1.95 m), closed on every
#   side, directly above the middle of the large room's top wall, which is 0.3 m thick
#   (occupied pixels y in [3.00, 3.30] between them). tests/acp_env/test_scenario_config.py pins
#   these numbers. Room extents here are those pixel edges.
# - robots.starts[0:4]: stage_simulation/config/maiss_4robots.world, poses of pioneer0..3:
#   (12, -2), (-14, -4), (-0.5, 0), (-2.5, -2). The world file has 4 robots only; starts 5 to 8
#   (used with robots.count > 4, e.g. Fig. 6 and the overlap table) are this project's choice:
#   spread along y = 1, between and beyond the authors' robots, so that no robot starts next to
#   another: (6, 1), (-8, 1), (17, 1), (-18, 1).
# - coordination: active_perception_controller/launch/simulation_coop_4.launch (pos_izq/pos_dcha),
#   the same values the paper states.
# - robots.radius 0.3 m: the Pioneer 3-AT of the world file is 0.63 x 0.50 m (half-width 0.25 m,
#   half-length 0.31 m); a disc of 0.3 m.
# - target: the child stays in the small room (no door) and walks with sigma = 0.05 m per step.
# - sensor: the paper's Fig. 4 reading (preset "paper": a 2 x 2 m image, r50 = 0.64 m, range
#   1.2 m); `sensor.preset: authors_code` gives the scale of the authors' code instead (p = 0.5 at
#   1.25 m, see acp_env/sensors.py). Walls block the reader (occlusion): the paper's robots
#   "cannot go into the small room and detect the target"; without occlusion a robot at the top
#   wall would detect the child through it.
name: two_rooms
description: "Paper V-A on the authors' map: 39.8x7.6 m room searched by 4 robots, target in a closed 2x2 m room above its middle"
map:
  wall_thickness: 0.3
  cell_size: 0.05
  rooms:
    - {name: large, x: [-20.075, 19.725], y: [-4.6, 3.0], accessible: true}
    - {name: small, x: [-2.425, -0.375], y: [3.3, 5.25], accessible: false}
  doors: []
robots:
  count: 4
  radius: 0.3
  max_speed: 2.0
  starts: [[12.0, -2.0], [-14.0, -4.0], [-0.5, 0.0], [-2.5, -2.0],
           [6.0, 1.0], [-8.0, 1.0], [17.0, 1.0], [-18.0, 1.0]]
target:
  start_rooms: [small]
  sigma: 0.05
  room_change_rate: 0.0
sensor: {preset: paper, fn: 0.0, fp: 0.0, occlusion: true}
filter: {n_particles: 1000, sigma: 0.15}
coordination: {p_ini: [-25.0, 0.0], p_end: [25.0, 0.0]}
episode: {mode: clear, dt: 0.2, physics_substeps: 4, max_time: 600.0, clear_threshold: 0.01}
