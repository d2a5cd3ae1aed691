# PPO with parameter sharing on the paper's two_rooms scenario (V-A): all four robots learn one
# shared policy over the shared-PF belief raster + own state (BeliefCNN), every robot gets the
# team reward. Evaluated every 1M agent-steps against PF-DWAA on 5 held-out seeds.
#
# Wall time on this 2-vCPU machine: the shipped model (models/ppo_two_rooms) came from this file
# in 4,031 s (67 min): 10.0M agent-steps at 2,495 agent-steps/s, the ten evaluations and the
# PF-DWAA reference included. `acp bench` (train_agent_steps_per_s) measures the learning speed.
name: ppo_two_rooms
description: "PPO, 4 robots sharing one policy, two_rooms (paper V-A), about an hour on 2 vCPUs"
algorithm: ppo
seed: 0
total_steps: 10_000_000      # agent-steps (4 per env step of a copy)
env:
  scenario: two_rooms
  overrides:
    # Reward shaping for learning (the evaluation metrics do not depend on it). With the
    # scenario's default weights (collision 1, accessible_mass 10) a near-random policy loses
    # ~350 per episode to contacts and can win at most ~13 from the belief, and a 1M-step run
    # learned to stand still (0/20 cleared, 0.97 of the mass left). Here clearing the
    # reachable room is worth ~100 and a contact 0.05.
    reward.accessible_mass: 100.0
    reward.collision: 0.05
  copies: 16                 # 16 copies x 4 robots = 64 slots
  workers: 0                 # in-process: on this VM worker processes were slower (the two
                             # vCPUs give ~1-1.5 cores of throughput; see train/bench.py).
                             # On a machine with 2 real cores try `--set env.workers=2`.
policy:
  extractor: belief_cnn
  channels: [6, 12]
  pool: [4, 8]
  features_dim: 64
  state_features: 32
  net_arch: [64, 64]
  activation: tanh
ppo:
  learning_rate: 3.0e-4
  learning_rate_end: 3.0e-5  # linear decay: at a constant 3e-4 a run that cleared every training
                             # episode from 2M to 3.5M agent-steps collapsed at 3.7M (robots
                             # jammed, then standing still) and had not recovered by 4.1M
  n_steps: 128               # per slot: rollouts of 128 x 64 = 8192 samples
  batch_size: 1024
  n_epochs: 2                # the update is ~half the time (~70 us per sample and epoch on one
                             # core): 2 epochs keep ~3,000 agent-steps/s (4 epochs: ~2,000)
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
torch_threads: 1             # a second OpenMP thread was 2-4x slower here, not faster
progress_bar: true
