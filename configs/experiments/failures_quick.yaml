# The small budget of failures.yaml that this machine could run for the README: 2 seeds, 400 s.
# Issue 15: robots that fail mid-search (acp_env/failures.py). One and two robots fail at 60 s;
# the shared belief learns it at once, the decentralised one (30 % loss) through the 3 s timeout
# of missed messages, and DWAA re-divides with the m each robot believes. Metric:
# completion_after_failure_s (completion time minus the first failure), beside the same seeds
# without failures.
#   nice acp eval configs/experiments/failures_quick.yaml --out runs/failures_quick --workers 1
# Measured before the paper geometry and the authors planner profile became the defaults (issue 10):
# the layout of then is `two_rooms_end` and the planner `profile: acp`, pinned here so the README
# table reproduces.
name: failures_quick
description: "robot failures at 60 s: none / one / two, shared and decentralised beliefs, pf_dwaa"
scenarios:
  - {name: two_rooms_end, label: shared_none}
  - {name: two_rooms_end, label: shared_one, overrides: {robots.failures: [{robot: 1, at_s: 60.0}]}}
  - name: two_rooms_end
    label: shared_two
    overrides: {robots.failures: [{robot: 1, at_s: 60.0}, {robot: 2, at_s: 60.0}]}
  - {name: two_rooms_end, label: dec_none, overrides: {belief.mode: decentralised, comms.drop: 0.3}}
  - name: two_rooms_end
    label: dec_one
    overrides:
      belief.mode: decentralised
      comms.drop: 0.3
      robots.failures: [{robot: 1, at_s: 60.0}]
  - name: two_rooms_end
    label: dec_two
    overrides:
      belief.mode: decentralised
      comms.drop: 0.3
      robots.failures: [{robot: 1, at_s: 60.0}, {robot: 2, at_s: 60.0}]
methods:
  - {name: pf_dwaa, profile: acp, horizon: 20, reachable_only: true}
seeds: 2
episode: {mode: clear, max_time: 400.0}
