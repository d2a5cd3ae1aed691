# The part of configs/experiments/decentralised.yaml run on 2026-12-15 (CPU): two_rooms only,
# pf_dwaa own / agreed (pf_nodwaa and hospital not run), seed 0.
name: decentralised
description: 'decentralised beliefs: comm range x drop x latency, pf_dwaa (own / agreed)
  and pf_nodwaa (cut: two_rooms, pf_dwaa own/agreed, seed 0)'
scenarios:
- name: two_rooms
  overrides:
    belief.mode: decentralised
methods:
- name: pf_dwaa
  label: pf_dwaa_own
  horizon: 20
  reachable_only: true
- name: pf_dwaa
  label: pf_dwaa_agreed
  horizon: 20
  reachable_only: true
  allocate_on: agreed
grid:
  comms.range:
  - .inf
  - 10.0
  - 5.0
  - 2.0
  comms.drop:
  - 0.0
  - 0.3
  comms.latency:
  - 0.0
  - 2.0
seeds:
- 0
episode:
  mode: clear
  max_time: 600.0
