# PPO with parameter sharing on the paper's two_rooms scenario (V-A): all four robots learn one
# shared policy over the shared-PF belief raster + own state (BeliefCNN), every robot gets the
# team reward. Evaluated every 1M agent-steps against PF-DWAA on 5 held-out seeds.
# Wall time on this 2-core machine: see the estimate in the comment on total_steps.
name: ppo_two_rooms
description: "PPO, 4 robots sharing one policy, two_rooms (paper V-A), about an hour on 2 cores"
algorithm: ppo
seed: 0
total_steps: 10_000_000      # agent-steps; see README/BENCHMARKS for the measured rate
env:
  scenario: two_rooms
  overrides: {}
  copies: 8                  # 8 copies x 4 robots = 32 slots
  workers: 2                 # env copies in 2 worker processes (both cores)
policy:
  extractor: belief_cnn
  channels: [8, 16]
  pool: [4, 8]
  features_dim: 128
  state_features: 32
  net_arch: [64, 64]
  activation: tanh
ppo:
  learning_rate: 3.0e-4
  n_steps: 256               # per slot: rollouts of 256 x 32 = 8192 samples
  batch_size: 1024
  n_epochs: 4
  gamma: 0.995               # dt = 0.2 s: a 200-step (40 s) horizon
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
normalize: {obs: false, reward: true}
eval:
  every: 1_000_000
  episodes: 5
  first_seed: 1_000_000
  reference: pf_dwaa
checkpoint:
  every: 500_000
  keep: 3
torch_threads: 1
progress_bar: true
