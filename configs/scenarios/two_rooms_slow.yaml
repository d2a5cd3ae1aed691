# Paper V-A, second study (Fig. 6: PF-DWAA vs PF-noDWAA vs noPF-noDWAA for m = 1..6 robots): the
# two_rooms map (the authors' prueba.bmp; see two_rooms.yaml for where every number comes from)
# with maximum robot speed 1 m/s, sigma = 0.05 and N = 2000 (the paper, V-A; the same N and sigma
# as the authors' active_perception_controller/launch/simulation_coop_4.launch, num_particles and
# sigma_person, whose planners also use max_path_size 20 = the paper's K). The episode runs 1200 s
# at 1 m/s, twice two_rooms' 600 s at 2 m/s.
name: two_rooms_slow
description: "Paper V-A second study (Fig. 6): as two_rooms at 1 m/s, sigma 0.05, N = 2000"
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
  max_speed: 1.0
  starts: [[12.0, -2.0], [-14.0, -4.0], [-0.5, 0.0], [-2.5, -2.0],
           [6.0, 1.0], [-8.0, 1.0], [17.0, 1.0], [-18.0, 1.0]]
target:
  start_rooms: [small]
  sigma: 0.05
  room_change_rate: 0.0
sensor: {preset: paper, fn: 0.0, fp: 0.0, occlusion: true}
filter: {n_particles: 2000, sigma: 0.05}
coordination: {p_ini: [-25.0, 0.0], p_end: [25.0, 0.0]}
episode: {mode: clear, dt: 0.2, physics_substeps: 4, max_time: 1200.0, clear_threshold: 0.01}
