# Paper V-A, Fig. 6 with 2 seeds instead of 10 (fig6_robots.yaml): the budget issue 10's second
# session could spend once issue 9's compiled tree planner landed; otherwise fig6_robots.yaml
# (the same scenario, methods and grid; episodes are seeded per episode, so these are its seeds
# 0 and 1). Episodes run grid point by grid point (m = 1 first), every method at each.
#   acp eval configs/experiments/fig6_robots_quick.yaml --out runs/fig6_robots_quick
name: fig6_robots_quick
description: "Paper Fig. 6, 2 seeds: completion time vs number of robots, PF-DWAA vs PF-noDWAA vs noPF-noDWAA"
scenarios:
  - name: two_rooms_slow
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
  - {name: pf_nodwaa, horizon: 20, profile: authors}
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
grid:
  robots.count: [1, 2, 3, 4, 5, 6]
seeds: 2
traces: true
