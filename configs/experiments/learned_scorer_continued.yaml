# Issue 14, learning beyond the rule: the candidate-scoring PPO run of
# configs/train/macro_scorer_two_rooms.yaml continued from its 401,408 decisions to 753,664
# (--resume with total_steps 750,000: the learning rate's linear decay restarts from ~2.6e-4),
# on the 20 held-out seeds of learned_vs_dwaa, mean action and sampled. Train it first
# (README.md, "A candidate scorer from a uniform start"):
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms_continued
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms_continued --resume --set total_steps=750000
#   acp eval configs/experiments/learned_scorer_continued.yaml --out runs/learned_scorer_continued --workers 2
name: learned_scorer_continued
description: "two_rooms: the candidate-scoring PPO team continued to 753,664 decisions, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: scorer_continued, model: runs/macro_scorer_two_rooms_continued}
  - {name: sb3, label: scorer_continued_sampled, model: runs/macro_scorer_two_rooms_continued, deterministic: false}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
