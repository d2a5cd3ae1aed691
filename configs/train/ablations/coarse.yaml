# Macro-action PPO on the paper's two_rooms (V-A, the authors' geometry), issue 14: every 2 s each
# of the four robots picks one of its 8 best-scored goal cells (2 m cells of the large room,
# ranked by its DWAA share of the belief over the route length; train/macro.py) and the grid
# router drives it there. One shared policy (an MLP over the 8 x 10 goal features and the robot's
# state), every robot gets the team reward. About 100 decisions per episode instead of 1,000-3,000
# velocity commands.
name: macro_two_rooms_coarse
description: "PPO over macro (goal-cell) actions, 4 robots sharing one policy, two_rooms, < 1 h on 2 vCPUs"
algorithm: ppo
seed: 0
total_steps: 240_000         # agent-steps = robot decisions (4 per 2 s team decision)
env:
  scenario: two_rooms
  overrides:
    # Reward shaping for learning (the evaluation metrics do not depend on it), per env step:
    # + 100 x the decrease of the accessible belief mass (the paper's objective: ~99 per cleared
    #   episode), - 0.2 per second (time: 40 over a 200 s episode, so faster clearing pays even
    #   before discounting), - 1 per contact event (robot-robot and robot-wall).
    reward.accessible_mass: 100.0
    reward.time: 0.2
    reward.collision: 1.0
  copies: 16                 # 16 copies x 4 robots = 64 slots
  workers: 2                 # two env processes: the env steps are ~90 % of the time here
  macro:
    period_s: 2.0            # 10 env steps per decision
    cell: 2.0                # 2 m goal cells: 4 x 20 = 80 cells over the large room
    candidates: 8            # the robot's 8 best-scored cells, best first
    allocation: true
    distance_scale: 10.0
policy:
  extractor: combined        # SB3's CombinedExtractor: flattens the (8, 10) goal features + state
  net_arch: [128, 128]
  activation: tanh
ppo:
  learning_rate: 3.0e-4
  learning_rate_end: 5.0e-5
  n_steps: 32                # per slot: rollouts of 32 x 64 = 2048 decisions (64 s per copy)
  batch_size: 512
  n_epochs: 4
  gamma: 0.98                # per 2 s decision (0.998 per 0.2 s env step): a ~100 s horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize: {obs: false, reward: true}
eval:
  every: 40_000
  episodes: 5
  first_seed: 1_000_000
  reference: pf_dwaa
  reference_options: {reachable_only: true}
  modes: [mean, sampled]
  best_metric: clearing
checkpoint:
  every: 20_000
  keep: 3
torch_threads: 1
progress_bar: true
