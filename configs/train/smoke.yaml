# A few thousand agent-steps of PPO on a short two_rooms episode: exercises every part of
# `acp train` (copies, VecNormalize, evaluation against pf_dwaa, checkpoints, resume, the final
# model) in well under a minute on one core. For CI, not for results.
name: smoke
description: "CI smoke run: tiny network, 20 s episodes, 4096 agent-steps"
algorithm: ppo
seed: 0
total_steps: 4096            # agent-steps: 2 copies x 4 robots = 8 slots, 512 env steps each
env:
  scenario: two_rooms
  overrides: {episode.max_time: 20.0, filter.n_particles: 300}
  copies: 2
  workers: 0
policy:
  extractor: belief_cnn
  channels: [4, 8]
  pool: [2, 4]
  features_dim: 32
  state_features: 8
  net_arch: [32]
ppo:
  n_steps: 128               # per slot: rollouts of 128 x 8 = 1024 samples
  batch_size: 256
  n_epochs: 2
  learning_rate: 3.0e-4
normalize: {obs: false, reward: true}
eval:
  every: 2048
  episodes: 2
  reference: pf_dwaa
checkpoint:
  every: 2048
  keep: 2
progress_bar: false
