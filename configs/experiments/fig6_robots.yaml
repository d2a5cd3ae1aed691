# Paper V-A, Fig. 6: completion time against the number of robots m, for PF-DWAA, PF-noDWAA and
# noPF-noDWAA (and the robot-robot collisions, which the paper says are far fewer with DWAA).
# two_rooms_slow: the authors' map at 1 m/s, sigma = 0.05, N = 2000; path size K = 20; the
# "authors" planner profile (the default) and every particle allocated, as printed. Robots 5 and
# 6 start where two_rooms_slow.yaml says (the authors' world file has 4).
# The DWAA overlap of the printed algorithm against the consistent variant: dwaa_overlap.yaml.
#   acp eval configs/experiments/fig6_robots.yaml --out runs/fig6_robots
name: fig6_robots
description: "Paper Fig. 6: completion time vs number of robots, PF-DWAA vs PF-noDWAA vs noPF-noDWAA"
scenarios:
  - name: two_rooms_slow
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
  - {name: pf_nodwaa, horizon: 20, profile: authors}
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
grid:
  robots.count: [1, 2, 3, 4, 5, 6]
seeds: 10
traces: true
snapshot: {time_s: 60.0, params: {robots.count: 4}}
