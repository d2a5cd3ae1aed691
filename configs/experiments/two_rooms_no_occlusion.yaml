# PF-DWAA on two_rooms with a reader that sees through walls (sensor.occlusion: false), as the
# authors' code does (their sensor model is an image lookup around the reader, with no walls;
# the paper's Fig. 4 has none either). two_rooms itself blocks the reader at walls, because the
# paper's robots "cannot go into the small room and detect the target". Without occlusion a robot
# at the top wall reads the bottom ~0.4 m of the closed room (the paper preset's range is 1.2 m),
# so the robots DWAA allocates the closed room's particles are no longer idle there. A diagnostic
# of REPRODUCTION.md V-A, not the paper's scenario.
#   acp eval configs/experiments/two_rooms_no_occlusion.yaml --out runs/two_rooms_no_occlusion
name: two_rooms_no_occlusion
description: "two_rooms with a reader that sees through walls: PF-DWAA (diagnostic)"
scenarios:
  - name: two_rooms
    label: two_rooms_no_occlusion
    overrides: {sensor.occlusion: false}
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
seeds: 10
episode: {mode: clear, max_time: 600.0}
traces: true
