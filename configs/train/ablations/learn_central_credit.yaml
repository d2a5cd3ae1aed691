# Issue 14, learning beyond the rule: configs/train/macro_two_rooms.yaml with a weaker start
# and a larger learning rate (3e-4 -> 3e-5),
# per-robot credit and a centralised critic (policy.critic: central). Evaluated every 100,000 decisions
# on 10 seeds from 1,000,000 beside macro_greedy. README.md, "Learning beyond the rule".
name: learn_central_credit
description: "PPO over macro (goal-cell) actions, 1.2 m cells every 0.6 s, 4 robots sharing one policy, two_rooms, < 1 h on 2 vCPUs"
algorithm: ppo
seed: 0
total_steps: 500_000         # agent-steps = robot decisions
env:
  scenario: two_rooms
  overrides:
    # Reward shaping for learning (the evaluation metrics do not depend on it), per env step:
    # + 100 x the decrease of the accessible belief mass (the paper's objective: ~99 per cleared
    #   episode), - 0.2 per second (time: ~30 over a 150 s episode, so faster clearing pays even
    #   before discounting), - 1 per contact event (robot-robot and robot-wall).
    reward.accessible_mass: 100.0
    reward.time: 0.2
    reward.collision: 1.0
  copies: 16                 # 16 copies x 4 robots = 64 slots
  workers: 0                 # one process (runs side by side)
  macro:
    period_s: 0.6            # 3 env steps per decision
    cell: 1.2                # 1.2 m goal cells: 6 x 33 = 198 cells over the large room
    candidates: 8            # the robot's 8 best-scored cells, best first
    allocation: true
    distance_scale: 3.0      # [m]: a cell 3 m further scores half
    credit: 1.0              # the mass term: each robot's marginal removal (train.macro)
    critic_state: true       # a critic-only 'team' key (train.macro, "Critic input")
policy:
  extractor: combined        # SB3's CombinedExtractor: flattens the (8, 10) goal features + state
  net_arch: [128, 128]
  activation: tanh
  # start at P(top-ranked candidate) = 0.9: the untrained rule macro_greedy is the initial
  # most probable action; from SB3's uniform start PPO had not left uniform after 200,000
  # decisions (entropy 2.0 of ln 8 = 2.08; README, "Training")
  critic: central            # value net on the 'team' key too (train.central)
  top_candidate_prior: 0.6
ppo:
  learning_rate: 3.0e-4
  learning_rate_end: 3.0e-5
  n_steps: 64                # per slot: rollouts of 64 x 64 = 4096 decisions (38 s per copy)
  batch_size: 1024
  n_epochs: 4
  gamma: 0.994               # per 0.6 s decision (0.998 per 0.2 s env step): a ~100 s horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.001            # small: the entropy bonus alone would pull the prior to uniform
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize: {obs: false, reward: true}
eval:
  every: 100_000
  episodes: 10
  first_seed: 1_000_000
  reference: macro_greedy         # the untrained rule on the same seeds: what to beat
  reference_options: {period_s: 0.6, cell: 1.2, distance_scale: 3.0}
  modes: [mean, sampled]
  best_metric: clearing
checkpoint:
  every: 50_000
  keep: 4
torch_threads: 1
progress_bar: false
