# the part of configs/experiments/failures.yaml run on 2026-12-15 (CPU): seeds 0-4
# Issue 15: robots that fail mid-search (acp_env/failures.py). One and two robots fail at 60 s;
# the shared belief learns it at once, the decentralised one (30 % loss) through the 3 s timeout
# of missed messages, and DWAA re-divides with the m each robot believes. Metric:
# completion_after_failure_s (completion time minus the first failure), beside the same seeds
# without failures.
#   acp eval configs/experiments/failures.yaml --out runs/failures
name: failures
description: "robot failures at 60 s: none / one / two, shared and decentralised beliefs, pf_dwaa"
scenarios:
  - {name: two_rooms, label: shared_none}
  - {name: two_rooms, label: shared_one, overrides: {robots.failures: [{robot: 1, at_s: 60.0}]}}
  - name: two_rooms
    label: shared_two
    overrides: {robots.failures: [{robot: 1, at_s: 60.0}, {robot: 2, at_s: 60.0}]}
  - {name: two_rooms, label: dec_none, overrides: {belief.mode: decentralised, comms.drop: 0.3}}
  - name: two_rooms
    label: dec_one
    overrides:
      belief.mode: decentralised
      comms.drop: 0.3
      robots.failures: [{robot: 1, at_s: 60.0}]
  - name: two_rooms
    label: dec_two
    overrides:
      belief.mode: decentralised
      comms.drop: 0.3
      robots.failures: [{robot: 1, at_s: 60.0}, {robot: 2, at_s: 60.0}]
methods:
  - {name: pf_dwaa, horizon: 20, reachable_only: true}
seeds: [0, 1, 2, 3, 4]
episode: {mode: clear, max_time: 600.0}
