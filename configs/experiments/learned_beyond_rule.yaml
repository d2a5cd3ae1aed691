# Issue 14, learning beyond the rule: the last checkpoints of the configs/train/ablations/learn_*
# runs on the 5 tuning seeds of learned_action_design (3,000,000-3,000,004, which neither
# training, its in-training evaluations (1,000,000+) nor the held-out evaluation (2,000,000+)
# use), with their mean action and sampling their goals (seeded by the episode), beside the
# untrained rule macro_greedy and the shipped model. extra_metrics has top_candidate_frac (the
# robot decisions that took the top-ranked candidate) and top_candidate_prob_mean/_min (the
# model's probability of it). README.md, "Learning beyond the rule". Train the runs first:
#   acp train configs/train/ablations/learn_prior06.yaml --out runs/learn_prior06   (and the others)
#   acp eval configs/experiments/learned_beyond_rule.yaml --out runs/learned_beyond_rule --workers 1
name: learned_beyond_rule
description: "two_rooms: the learning-beyond-the-rule checkpoints vs macro_greedy, 5 tuning seeds, both action modes"
scenarios:
  - {name: two_rooms}
methods:
  - {name: macro_greedy, label: macro_greedy, period_s: 0.6, cell: 1.2, distance_scale: 3.0}
  - {name: sb3, label: shipped, model: models/macro_two_rooms}
  - {name: sb3, label: shipped_sampled, model: models/macro_two_rooms, deterministic: false}
  - {name: sb3, label: prior06, model: runs/learn_prior06/checkpoints/step_000000151552}
  - {name: sb3, label: prior06_sampled, model: runs/learn_prior06/checkpoints/step_000000151552, deterministic: false}
  - {name: sb3, label: credit, model: runs/learn_credit/checkpoints/step_000000200704}
  - {name: sb3, label: credit_sampled, model: runs/learn_credit/checkpoints/step_000000200704, deterministic: false}
  - {name: sb3, label: credit_g097, model: runs/learn_credit_g097/checkpoints/step_000000102400}
  - {name: sb3, label: credit_g097_sampled, model: runs/learn_credit_g097/checkpoints/step_000000102400, deterministic: false}
  - {name: sb3, label: central_credit, model: runs/learn_central_credit/checkpoints/step_000000102400}
  - {name: sb3, label: central_credit_sampled, model: runs/learn_central_credit/checkpoints/step_000000102400, deterministic: false}
  - {name: sb3, label: central_credit_long, model: runs/learn_central_credit_long/checkpoints/step_000000606208}
  - {name: sb3, label: central_credit_long_sampled, model: runs/learn_central_credit_long/checkpoints/step_000000606208, deterministic: false}
seeds: [3000000, 3000001, 3000002, 3000003, 3000004]
episode: {mode: clear, max_time: 600.0}
