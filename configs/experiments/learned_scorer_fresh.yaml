# Issue 14, learning beyond the rule: a confirmation on 40 fresh seeds (4,000,000-4,000,039,
# which no training, evaluation or tuning used before) of the shipped candidate scorer
# (models/macro_scorer_two_rooms, 753,664 decisions), its first phase (401,408 decisions) and
# the untrained rule, mean actions. The shipped model was chosen over the first phase on the
# held-out seeds of learned_vs_dwaa; these seeds check that choice. Train the first phase first
# (README.md, "A candidate scorer from a uniform start"):
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms
#   acp eval configs/experiments/learned_scorer_fresh.yaml --out runs/learned_scorer_fresh --workers 2
name: learned_scorer_fresh
description: "two_rooms: the shipped candidate scorer, its first phase and the rule on 40 fresh seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: scorer, model: models/macro_scorer_two_rooms}
  - {name: sb3, label: scorer_401k, model: runs/macro_scorer_two_rooms}
  - {name: macro_greedy, label: macro_greedy, period_s: 0.6, cell: 1.2, distance_scale: 3.0}
seeds: [4000000, 4000001, 4000002, 4000003, 4000004, 4000005, 4000006, 4000007, 4000008, 4000009, 4000010, 4000011, 4000012, 4000013, 4000014, 4000015, 4000016, 4000017, 4000018, 4000019, 4000020, 4000021, 4000022, 4000023, 4000024, 4000025, 4000026, 4000027, 4000028, 4000029, 4000030, 4000031, 4000032, 4000033, 4000034, 4000035, 4000036, 4000037, 4000038, 4000039]
episode: {mode: clear, max_time: 600.0}
