# Paper V-C, "Real experiments" (Fig. 9, Fig. 10): two PO Mbots search a corridor with two rooms
# the robots cannot enter. The child is in one of the rooms; once the corridor is cleared each
# robot should end up guarding a different room, in front of its door.
# Paper numbers: 2 robots, N = 5000, sigma = 0.05, path size K = 20, p_ini = (3.85, -14.1),
# p_end = (3.85, -13.9). The paper gives no geometry: this is a plausible one. A 2 m wide corridor
# runs along y from -24 to -4 at x = 3.85 (so p_ini / p_end sit in its middle); one 4 x 4 m room
# opens off its right side near the lower end, the other off its left side near the upper end, so
# the two references split the corridor between the two rooms. Robot speed 0.5 m/s (indoor robots).
# Walls block the reader (sensor.occlusion: "they were not able to detect the target"); a robot sees
# into a room only through its open door.
name: corridor
description: "Paper V-C: a corridor with two rooms robots cannot enter, 2 robots guard the doors"
map:
  wall_thickness: 0.3
  cell_size: 0.05
  rooms:
    - {name: corridor, x: [2.85, 4.85], y: [-24.0, -4.0], accessible: true}
    - {name: room_a, x: [5.15, 9.15], y: [-22.0, -18.0], accessible: false}
    - {name: room_b, x: [-1.45, 2.55], y: [-10.0, -6.0], accessible: false}
  doors:
    - {rooms: [corridor, room_a], at: -20.0, width: 0.9}
    - {rooms: [corridor, room_b], at: -8.0, width: 0.9}
robots:
  count: 2
  radius: 0.3
  max_speed: 0.5
  starts: [[3.35, -14.5], [4.35, -13.5], [3.35, -12.5], [4.35, -15.5]]
target:
  start_rooms: [room_a, room_b]
  sigma: 0.02
  room_change_rate: 0.0
sensor: {r50: 0.64, spread: 0.197, max_range: 1.2, fn: 0.0, fp: 0.0, occlusion: true}
filter: {n_particles: 5000, sigma: 0.05}
coordination: {p_ini: [3.85, -14.1], p_end: [3.85, -13.9]}
episode: {mode: track, dt: 0.2, physics_substeps: 4, max_time: 240.0, clear_threshold: 0.01}
