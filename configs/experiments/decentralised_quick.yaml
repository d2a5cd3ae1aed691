# The part of decentralised.yaml this 2-core shared machine could run for the README (issue 15):
# two_rooms only, 30 % loss, range inf / 5 / 2 m x latency 0 / 2 s, pf_dwaa own vs agreed,
# 2 seeds, 300 s episodes (24 episodes, ~20 min on one worker).
#   nice acp eval configs/experiments/decentralised_quick.yaml --out runs/decentralised_quick --workers 1
# Measured before the paper geometry and the authors planner profile became the defaults (issue 10):
# the layout of then is `two_rooms_end` and the planner `profile: acp`, pinned here so the README
# table reproduces.
name: decentralised_quick
description: "decentralised beliefs, the small budget: two_rooms, drop 0.3, range x latency, 2 seeds"
scenarios:
  - {name: two_rooms_end, overrides: {belief.mode: decentralised, comms.drop: 0.3}}
methods:
  - {name: pf_dwaa, profile: acp, label: pf_dwaa_own, horizon: 20, reachable_only: true}
  - {name: pf_dwaa, profile: acp, label: pf_dwaa_agreed, horizon: 20, reachable_only: true, allocate_on: agreed}
grid:
  comms.range: [.inf, 5.0, 2.0]
  comms.latency: [0.0, 2.0]
seeds: 2
episode: {mode: clear, max_time: 300.0}
