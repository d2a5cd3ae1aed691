# Issue 14, learning beyond the rule: PPO with a permutation-equivariant candidate scorer
# (train/scorer.py) from a uniform start, on the chosen macro design of macro_two_rooms.yaml
# (1.2 m goal cells every 0.6 s, the robot's 8 best-ranked cells by its DWAA share over
# 1 + route length / 3 m). One small MLP scores each candidate from its own feature row (the
# 10 goal features and the 6 extra ones, env.macro.extra_features: the ranking score over the
# best one, the robot's share of the cell, its own and its neighbourhood's allocated mass,
# the distance to the nearest teammate's goal and to the nearest teammate), the robot's state
# and a pooled summary of all rows; the scores are the categorical logits. No
# top_candidate_prior: the policy starts near uniform over the 8 candidates. A centralised
# critic (the 'team' key) and per-robot credit for the mass term. README.md, "A candidate
# scorer from a uniform start". The shipped models/macro_scorer_two_rooms is this run (401,408
# decisions, 26.9 min) continued to 753,664 decisions (28.2 min more), which restarts the
# learning rate's linear decay from ~2.6e-4:
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms
#   cp -r runs/macro_scorer_two_rooms runs/macro_scorer_two_rooms_continued
#   acp train configs/train/macro_scorer_two_rooms.yaml --out runs/macro_scorer_two_rooms_continued --resume --set total_steps=750000
name: macro_scorer_two_rooms
description: "PPO with a candidate-scoring actor over macro (goal-cell) actions from a uniform start, 1.2 m cells every 0.6 s, 4 robots sharing one policy, two_rooms, < 1 h on 2 vCPUs"
algorithm: ppo
seed: 0
total_steps: 400_000         # agent-steps = robot decisions (4 per 0.6 s team decision)
env:
  scenario: two_rooms
  overrides:
    # Reward shaping for learning, as macro_two_rooms.yaml (the evaluation metrics do not
    # depend on it): + 100 x the decrease of the accessible belief mass, - 0.2 per second,
    # - 1 per contact event (robot-robot and robot-wall).
    reward.accessible_mass: 100.0
    reward.time: 0.2
    reward.collision: 1.0
  copies: 16                 # 16 copies x 4 robots = 64 slots
  workers: 2                 # two env processes
  macro:
    period_s: 0.6            # 3 env steps per decision
    cell: 1.2                # 1.2 m goal cells: 6 x 33 = 198 cells over the large room
    candidates: 8            # the robot's 8 best-scored cells, best first
    allocation: true
    distance_scale: 3.0      # [m]: a cell 3 m further scores half
    credit: 1.0              # the mass term: each robot's marginal removal (train.macro)
    critic_state: true       # a critic-only 'team' key for the central critic
    extra_features: true     # the goals_extra table (train.macro, "Extra candidate features")
policy:
  extractor: scorer          # train.scorer.CandidateScorerPolicy
  net_arch: [64, 64]         # the per-candidate encoder (and the value net's widths)
  activation: tanh
  critic: central            # the value net also reads the 'team' key; the actor never does
ppo:
  learning_rate: 5.0e-4
  learning_rate_end: 5.0e-5
  n_steps: 64                # per slot: rollouts of 64 x 64 = 4096 decisions
  batch_size: 1024
  n_epochs: 6
  gamma: 0.994               # per 0.6 s decision (0.998 per 0.2 s env step): a ~100 s horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.002
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize: {obs: false, reward: true}
eval:
  every: 100_000
  episodes: 5
  first_seed: 1_000_000
  reference: macro_greedy
  reference_options: {period_s: 0.6, cell: 1.2, distance_scale: 3.0}
  modes: [mean, sampled]
  best_metric: clearing
checkpoint:
  every: 25_000
  keep: 4
torch_threads: 1
progress_bar: false
