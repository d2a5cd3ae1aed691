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
  copies: 16                 # 16 copies x 4 robots = 64 slots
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
  n_steps: 128               # per slot: rollouts of 128 x 64 = 8192 samples
  batch_size: 1024
  n_epochs: 2                # an update pass costs ~70 us/sample on one core: 2 epochs keep
                             # the run at >= 3000 agent-steps/s (4 epochs: ~2000)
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
