# Paper V-A, second study (Fig. 6: PF-DWAA vs PF-noDWAA vs noPF-noDWAA for m = 1..6 robots):
# the two_rooms map with maximum robot speed 1 m/s, sigma = 0.05, N = 2000 and path size K = 20.
# Everything below is as in two_rooms.yaml, whose notes apply.
# The small room holding the child has no door (see two_rooms.yaml for why and for the layout).
name: two_rooms_slow
description: "Paper V-A second study (Fig. 6): as two_rooms at 1 m/s, sigma 0.05, N = 2000"
map:
  wall_thickness: 0.3
  cell_size: 0.05
  rooms:
    - {name: large, x: [-20.0, 20.0], y: [-4.0, 4.0], accessible: true}
    - {name: small, x: [20.3, 22.3], y: [-1.0, 1.0], accessible: false}
  doors: []
robots:
  count: 4
  radius: 0.3
  max_speed: 1.0
  starts: [[-18.0, -3.0], [-18.0, -1.0], [-18.0, 1.0], [-18.0, 3.0],
           [-16.0, -3.0], [-16.0, -1.0], [-16.0, 1.0], [-16.0, 3.0]]
target:
  start_rooms: [small]
  sigma: 0.05
  room_change_rate: 0.0
sensor: {r50: 0.64, spread: 0.197, max_range: 1.2, fn: 0.0, fp: 0.0, occlusion: true}
filter: {n_particles: 2000, sigma: 0.05}
coordination: {p_ini: [-25.0, 0.0], p_end: [25.0, 0.0]}
episode: {mode: clear, dt: 0.2, physics_substeps: 4, max_time: 1200.0, clear_threshold: 0.01}
