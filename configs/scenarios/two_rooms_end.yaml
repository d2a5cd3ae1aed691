# two_rooms_end: the project's first guess at the paper's V-A map, kept as a scenario of its own
# (issue 10) because it shows a real weakness of DWAA: with the small room past the END of the
# p_ini -> p_end axis, the allocation gives the small room's particles (most of the belief once
# the large room is half searched) to the robots at that end, which then have nothing they can
# clear. The paper's own map (the authors' prueba.bmp) is two_rooms.yaml, with the small room above
# the middle of the large room's top wall. Everything below was this project's guess, not the
# paper's: the large room centred on the origin, the small room past its right end, the starts.
#
# Paper V-A, "Performance analysis" (Fig. 2, Fig. 5): two rectangular rooms.
# The robots are in the large room (40 x 8 m, centred on the origin) and have no access to the
# small room (2 x 2 m) which holds the target. The robots cannot enter it to detect the child, so
# they must make sure the child is not in the large room: the episode is complete when the belief
# mass left in the large room falls below episode.clear_threshold (the paper's completion time).
# Paper numbers: 4 robots at 2 m/s, target sigma 0.15, N = 1000 particles, p_ini = (-25, 0),
# p_end = (25, 0). The paper does not say where the small room is or where the robots start:
# here the small room sits just past the right end of the large room, behind a 0.3 m wall with no
# door (the child stays in it, so particles cannot leak back into the large room and "clear" is
# reachable; a door there would let the particles diffuse back at several % per second), and the
# robots start at the left end. Walls block the reader (sensor.occlusion): the paper's robots "cannot
# go into the small room and detect the target"; without occlusion a robot at the right wall would
# detect the child 0.8 m away through the wall and end the search by detection, not by clearing.
name: two_rooms_end
description: "two_rooms with the small room past the right end of the large room (the layout before issue 10)"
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
  max_speed: 2.0
  starts: [[-18.0, -3.0], [-18.0, -1.0], [-18.0, 1.0], [-18.0, 3.0],
           [-16.0, -3.0], [-16.0, -1.0], [-16.0, 1.0], [-16.0, 3.0]]
target:
  start_rooms: [small]
  sigma: 0.05
  room_change_rate: 0.0
sensor: {r50: 0.64, spread: 0.197, max_range: 1.2, fn: 0.0, fp: 0.0, occlusion: true}
filter: {n_particles: 1000, sigma: 0.15}
coordination: {p_ini: [-25.0, 0.0], p_end: [25.0, 0.0]}
episode: {mode: clear, dt: 0.2, physics_substeps: 4, max_time: 600.0, clear_threshold: 0.01}
