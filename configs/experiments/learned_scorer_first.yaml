# Issue 14, learning beyond the rule: the first phase of the shipped candidate-scoring run,
# configs/train/macro_scorer_two_rooms.yaml as written (401,408 decisions, 26.9 min), before it
# was continued to the shipped models/macro_scorer_two_rooms (753,664 decisions), on the 20
# held-out seeds of learned_vs_dwaa, mean action and sampled. Train it first (README.md, "A
# candidate scorer from a uniform start"):
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms
#   acp eval configs/experiments/learned_scorer_first.yaml --out runs/learned_scorer_first --workers 2
name: learned_scorer_first
description: "two_rooms: the candidate-scoring PPO team after its first 401,408 decisions, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: scorer_401k, model: runs/macro_scorer_two_rooms}
  - {name: sb3, label: scorer_401k_sampled, model: runs/macro_scorer_two_rooms, deterministic: false}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
