# Issue 14, "against DWAA teammates": one learning robot (robot_0) beside three PF-DWAA robots
# (reachable_only, the default authors' planner profile) on two_rooms, on the macro actions of
# configs/train/macro_two_rooms.yaml. A short fine-tune: the network starts from the shipped
# team model (init_from), trained in a team of four learners, and PPO adapts it to teammates
# that plan their own paths (their planned goals fill feature 4 of its goal table). The
# PF-DWAA teammates cost ~10 s of wall time per episode, so a decision here is ~20x dearer than
# in the all-learner run. Run from the repository root (init_from is a relative path):
#   acp train configs/train/macro_mixed_two_rooms.yaml --out runs/macro_mixed_two_rooms
name: macro_mixed_two_rooms
description: "PPO over macro actions, 1 learned robot beside 3 PF-DWAA (reachable_only), two_rooms, fine-tuned from the team model"
algorithm: ppo
seed: 0
total_steps: 4_096           # agent-steps = decisions of the one learner (~24 episodes)
init_from: models/macro_two_rooms
env:
  scenario: two_rooms
  overrides:
    reward.accessible_mass: 100.0
    reward.time: 0.2
    reward.collision: 1.0
  copies: 8                  # 8 copies x 1 learner = 8 slots
  workers: 2
  controlled: [robot_0]
  teammates: pf_dwaa
  teammate_options: {reachable_only: true}
  macro:
    period_s: 0.6
    cell: 1.2
    candidates: 8
    allocation: true
    distance_scale: 3.0
policy:
  extractor: combined
  net_arch: [128, 128]
  activation: tanh
ppo:
  learning_rate: 5.0e-5
  learning_rate_end: 1.0e-5
  n_steps: 256               # per slot: rollouts of 256 x 8 = 2048 decisions
  batch_size: 512
  n_epochs: 4
  gamma: 0.994
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize: {obs: false, reward: true}
eval:
  every: 0
  at_end: false              # evaluated by configs/experiments/learned_mixed_team.yaml instead
  save_best: false
  reference: null
  modes: [mean]
checkpoint:
  every: 2_048
  keep: 2
torch_threads: 1
progress_bar: false
