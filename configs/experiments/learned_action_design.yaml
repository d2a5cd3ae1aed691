# Issue 14: how the macro action design was chosen. The untrained rule macro_greedy (every robot
# always takes its top-ranked goal cell, train/macro.py) on two_rooms for goal cell sizes
# [m], decision periods [s] and ranking distance scales [m], on 5 tuning seeds that neither
# training (0-15, 1,000,000+) nor the held-out evaluation (2,000,000+) uses. The chosen design
# (1.2 m cells every 0.6 s, distance scale 3 m) is configs/train/macro_two_rooms.yaml; the
# previous one (2 m, 2 s, 10 m) is configs/train/ablations/coarse.yaml. README.md, "Action design".
#   acp eval configs/experiments/learned_action_design.yaml --out runs/learned_action_design --workers 1
name: learned_action_design
description: "two_rooms: macro_greedy over goal cell size, decision period and ranking scale, 5 tuning seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: macro_greedy, label: c2.0_p2.0_d10, cell: 2.0, period_s: 2.0, distance_scale: 10.0}
  - {name: macro_greedy, label: c1.0_p1.0_d10, cell: 1.0, period_s: 1.0, distance_scale: 10.0}
  - {name: macro_greedy, label: c1.0_p1.0_d3, cell: 1.0, period_s: 1.0, distance_scale: 3.0}
  - {name: macro_greedy, label: c1.0_p1.0_d3_noalloc, cell: 1.0, period_s: 1.0, distance_scale: 3.0, allocation: false}
  - {name: macro_greedy, label: c1.0_p0.6_d3, cell: 1.0, period_s: 0.6, distance_scale: 3.0}
  - {name: macro_greedy, label: c1.2_p0.6_d3, cell: 1.2, period_s: 0.6, distance_scale: 3.0}
seeds: [3000000, 3000001, 3000002, 3000003, 3000004]
episode: {mode: clear, max_time: 600.0}
