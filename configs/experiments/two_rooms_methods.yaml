# Paper V-A with every method: two_rooms (4 robots at 2 m/s, N = 1000, sigma = 0.15), mode clear,
# 20 seeds, the same seeds for all methods. The paper's claim: PF-DWAA clears the large room
# fastest and with fewer collisions than PF-noDWAA and noPF-noDWAA. The *_reachable variants
# allocate and plan on the particles in the large room only (reachable_only: see
# baselines/policies.py); the paper's methods allocate every particle.
#   acp eval configs/experiments/two_rooms_methods.yaml --out runs/two_rooms_methods
name: two_rooms_methods
description: "two_rooms, clear mode, 20 seeds: the paper's planners and the classic baselines"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, horizon: 20}
  - {name: pf_dwaa, label: pf_dwaa_consistent, horizon: 20, variant: consistent}
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, reachable_only: true}
  - {name: pf_nodwaa, horizon: 20}
  - {name: pf_nodwaa, label: pf_nodwaa_reachable, horizon: 20, reachable_only: true}
  - {name: nopf_nodwaa, horizon: 20}
  - {name: fixed_area, horizon: 20}
  - {name: lawnmower}
  - {name: greedy}
  - {name: random}
seeds: 20
episode: {mode: clear, max_time: 600.0}
traces: true
snapshot: {method: pf_dwaa, time_s: 30.0}
