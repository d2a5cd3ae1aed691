# Paper V-A with every method: two_rooms (the authors' map; 4 robots at 2 m/s, N = 1000,
# sigma = 0.15), mode clear, 20 seeds, the same seeds for all methods. The paper's claim:
# PF-DWAA clears the large room fastest and with fewer robot-robot collisions than PF-noDWAA and
# noPF-noDWAA. Each tree planner is run with both planner profiles (baselines/policies.py):
# "authors" (the authors' code: 500 iterations of 0.5 m, node cost 10 H + 0.2 d + 0.05 L, path to
# the least-cost node, event-driven replanning) and "acp" (this project's fixed-depth tree).
# pf_dwaa_reachable allocates and plans on the particles in the large room only (reachable_only);
# the paper's methods allocate every particle. The last two are the most expensive to run (with
# the authors' cost a tree over all N particles never reaches K, so every plan spends 500 iterations).
#   acp eval configs/experiments/two_rooms_methods.yaml --out runs/two_rooms_methods
name: two_rooms_methods
description: "two_rooms, clear mode, 20 seeds: the paper's planners (both profiles) and the classic baselines"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
  - {name: pf_dwaa, label: pf_dwaa_acp, horizon: 20, profile: acp}
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, profile: authors, reachable_only: true}
  - {name: pf_nodwaa, label: pf_nodwaa_acp, horizon: 20, profile: acp}
  - {name: nopf_nodwaa, label: nopf_nodwaa_acp, horizon: 20, profile: acp}
  - {name: lawnmower}
  - {name: greedy}
  - {name: random}
  - {name: pf_dwaa, label: pf_dwaa_consistent, horizon: 20, profile: authors, variant: consistent}
  - {name: fixed_area, horizon: 20, profile: authors}
  - {name: pf_nodwaa, horizon: 20, profile: authors}
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
seeds: 20
episode: {mode: clear, max_time: 600.0}
traces: true
snapshot: {method: pf_dwaa, time_s: 30.0}
