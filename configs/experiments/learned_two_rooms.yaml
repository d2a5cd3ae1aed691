# A learned policy beside the scripted ones on two_rooms_end (issue 5): PPO with parameter sharing
# (configs/train/ppo_two_rooms.yaml) against random, lawnmower, pf_nodwaa and pf_dwaa on 20
# held-out seeds (training starts its copies from seed 0 and evaluates on 1,000,000+; these start
# at 2,000,000). The model is the one shipped in models/ppo_two_rooms/: the final model.zip and
# policy.json of `acp train configs/train/ppo_two_rooms.yaml --out runs/ppo` (10M agent-steps).
# Paths are relative to the working directory, so run from the repository root:
#   acp eval configs/experiments/learned_two_rooms.yaml --out runs/learned_two_rooms
# The shipped model was trained on the first two_rooms layout, which is now the scenario
# two_rooms_end (issue 10 moved two_rooms to the authors' map, whose belief raster has another
# shape): it is evaluated there. The tree planners keep the "acp" profile the README's learned
# result was measured with.
# To evaluate a model of your own, copy this file and point `model:` at it (runs/ppo/best or
# runs/ppo/model.zip). The PPO policy acts with its mean action (`ppo`) and, seeded per episode,
# by sampling from its action distribution as in training (`ppo_sampled`).
# The model was trained on two_rooms before it moved to the authors' geometry (issue 10); that
# layout is now two_rooms_end, whose raster shape (18 x 86) the model expects.
name: learned_two_rooms
description: "two_rooms_end: PPO (shared policy) vs random, lawnmower, pf_nodwaa, pf_dwaa, 20 held-out seeds"
scenarios:
  - {name: two_rooms_end}   # the geometry the model was trained on (two_rooms before issue 10)
methods:
  - {name: sb3, label: ppo, model: models/ppo_two_rooms}
  - {name: sb3, label: ppo_sampled, model: models/ppo_two_rooms, deterministic: false}
  - {name: random}
  - {name: lawnmower}
  - {name: pf_nodwaa, horizon: 20, profile: acp}
  - {name: pf_dwaa, horizon: 20, profile: acp}
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, profile: acp, reachable_only: true}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
traces: true
