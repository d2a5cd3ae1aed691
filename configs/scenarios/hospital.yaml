# Paper V-B, "Use case in complex scenario" (Fig. 7, Fig. 8): three robots search a hospital-like
# floor of connected rooms for a child who moves between rooms during the search.
# Paper numbers: 3 robots, RFID false-negative rate 5 % and false-positive rate 0.5 %, N = 1000,
# sigma = 0.15, path size K = 10, p_ini = (-45, 0), p_end = (45, 0).
# The paper gives no geometry: this is a plausible one, 90 m wide. A 3 m wide corridor runs along
# x from -45 to 45; six wards (about 14.7 x 8 m) open off each side of it, and neighbouring wards
# are connected in pairs by inner doors. The child starts in a ward and changes room about once a
# minute (room_change_rate = 1/60 per second). Robot speed 1 m/s (not given for V-B).
# Generated layout; edit freely (every room is a rectangle, doors span the 0.3 m wall gaps).
name: hospital
description: "Paper V-B: 3 robots, a 90 m hospital floor of connected wards, a child who changes room"
map:
  wall_thickness: 0.3
  cell_size: 0.05
  rooms:
    - {name: corridor, x: [-45.0, 45.0], y: [-1.5, 1.5], accessible: true}
    - {name: n1, x: [-45.0, -30.3], y: [1.8, 9.8], accessible: true}
    - {name: n2, x: [-30.0, -15.3], y: [1.8, 9.8], accessible: true}
    - {name: n3, x: [-15.0, -0.3], y: [1.8, 9.8], accessible: true}
    - {name: n4, x: [0.0, 14.7], y: [1.8, 9.8], accessible: true}
    - {name: n5, x: [15.0, 29.7], y: [1.8, 9.8], accessible: true}
    - {name: n6, x: [30.0, 45.0], y: [1.8, 9.8], accessible: true}
    - {name: s1, x: [-45.0, -30.3], y: [-9.8, -1.8], accessible: true}
    - {name: s2, x: [-30.0, -15.3], y: [-9.8, -1.8], accessible: true}
    - {name: s3, x: [-15.0, -0.3], y: [-9.8, -1.8], accessible: true}
    - {name: s4, x: [0.0, 14.7], y: [-9.8, -1.8], accessible: true}
    - {name: s5, x: [15.0, 29.7], y: [-9.8, -1.8], accessible: true}
    - {name: s6, x: [30.0, 45.0], y: [-9.8, -1.8], accessible: true}
  doors:
    - {rooms: [n1, corridor], at: -37.65, width: 1.2}
    - {rooms: [n2, corridor], at: -22.65, width: 1.2}
    - {rooms: [n3, corridor], at: -7.65, width: 1.2}
    - {rooms: [n4, corridor], at: 7.35, width: 1.2}
    - {rooms: [n5, corridor], at: 22.35, width: 1.2}
    - {rooms: [n6, corridor], at: 37.5, width: 1.2}
    - {rooms: [s1, corridor], at: -37.65, width: 1.2}
    - {rooms: [s2, corridor], at: -22.65, width: 1.2}
    - {rooms: [s3, corridor], at: -7.65, width: 1.2}
    - {rooms: [s4, corridor], at: 7.35, width: 1.2}
    - {rooms: [s5, corridor], at: 22.35, width: 1.2}
    - {rooms: [s6, corridor], at: 37.5, width: 1.2}
    - {rooms: [n1, n2], at: 5.8, width: 1.0}
    - {rooms: [n3, n4], at: 5.8, width: 1.0}
    - {rooms: [n5, n6], at: 5.8, width: 1.0}
    - {rooms: [s1, s2], at: -5.8, width: 1.0}
    - {rooms: [s3, s4], at: -5.8, width: 1.0}
    - {rooms: [s5, s6], at: -5.8, width: 1.0}
robots:
  count: 3
  radius: 0.3
  max_speed: 1.0
  starts: [[-43.0, 0.0], [-41.0, 0.8], [-41.0, -0.8], [-39.0, 0.0], [-37.0, 0.8], [-37.0, -0.8]]
target:
  start_rooms: [n2, n3, n4, n5, s2, s3, s4, s5]
  sigma: 0.05
  speed: 0.5
  room_change_rate: 0.0166667
sensor: {r50: 0.64, spread: 0.197, max_range: 1.2, fn: 0.05, fp: 0.005, occlusion: false}
filter: {n_particles: 1000, sigma: 0.15}
coordination: {p_ini: [-45.0, 0.0], p_end: [45.0, 0.0]}
episode: {mode: find, dt: 0.2, physics_substeps: 4, max_time: 1200.0, clear_threshold: 0.01}
