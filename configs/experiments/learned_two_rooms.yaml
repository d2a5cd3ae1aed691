# A learned policy beside the scripted ones on two_rooms (issue 5): PPO with parameter sharing
# (configs/train/ppo_two_rooms.yaml) against random, lawnmower, pf_nodwaa and pf_dwaa on 20
# held-out seeds (training uses seeds from 0 and evaluates on 1,000,000+; these start at 2,000,000).
# Train first, then evaluate (the model path is relative to the working directory):
#   acp train configs/train/ppo_two_rooms.yaml --out runs/ppo
#   acp eval configs/experiments/learned_two_rooms.yaml --out runs/learned_two_rooms
name: learned_two_rooms
description: "two_rooms: PPO (shared policy) vs random, lawnmower, pf_nodwaa, pf_dwaa, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: ppo, model: runs/ppo/model.zip}
  - {name: random}
  - {name: lawnmower}
  - {name: pf_nodwaa, horizon: 20}
  - {name: pf_dwaa, horizon: 20}
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, reachable_only: true}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
traces: true
