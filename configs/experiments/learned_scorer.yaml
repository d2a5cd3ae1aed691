# Issue 14, learning beyond the rule: the candidate-scoring PPO team trained from a uniform start
# (configs/train/macro_scorer_two_rooms.yaml, train/scorer.py) on the 20 held-out seeds of
# learned_vs_dwaa (2,000,000-2,000,019: neither training (0-15), its in-training evaluations
# (1,000,000+) nor the action design (3,000,000+) used them), beside the untrained rule it
# started without (macro_greedy: always the top-ranked candidate) and the previous model, which
# started at that rule (models/macro_two_rooms, top_candidate_prior 0.9). extra_metrics has
# top_candidate_frac (the robot decisions that took the top-ranked candidate) and
# top_candidate_prob_mean/_min. README.md, "A candidate scorer from a uniform start".
#   acp eval configs/experiments/learned_scorer.yaml --out runs/learned_scorer --workers 1
name: learned_scorer
description: "two_rooms: the candidate-scoring PPO team (uniform start) vs its rule macro_greedy and the rule-started model, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: scorer, model: models/macro_scorer_two_rooms}
  - {name: sb3, label: scorer_sampled, model: models/macro_scorer_two_rooms, deterministic: false}
  - {name: macro_greedy, label: macro_greedy, period_s: 0.6, cell: 1.2, distance_scale: 3.0}
  - {name: sb3, label: rule_prior, model: models/macro_two_rooms}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
