# Paper V-A on two_rooms, the two methods without allocation (authors' planner): noPF-noDWAA (each
# robot its own PF, fed only by its own readings) and PF-noDWAA (one shared PF). The same episodes
# as these methods in two_rooms_methods.yaml, seed for seed; split out because they are the most
# expensive to simulate (the authors' tree over a robot's whole belief spends all 500 iterations at
# every replanning). Seeds 5-19 first: seeds 0-4 ran on 2026-12-15 (REPRODUCTION.md) and come last
# here, for the own-belief columns (extra_metrics: own_belief_accessible_mass_min/_max, the mass
# the most and least sure robot's own belief still puts in the large room when the shared filter
# clears).
#   acp eval configs/experiments/two_rooms_no_allocation.yaml --out runs/two_rooms_no_allocation
name: two_rooms_no_allocation
description: "two_rooms, clear mode, 20 seeds: noPF-noDWAA and PF-noDWAA (authors' planner)"
scenarios:
  - {name: two_rooms}
methods:
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
  - {name: pf_nodwaa, horizon: 20, profile: authors}
seeds: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 0, 1, 2, 3, 4]
episode: {mode: clear, max_time: 600.0}
traces: true
