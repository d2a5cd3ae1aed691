# Paper V-A, Fig. 5: completion time and plan time against the RRT* maximum path size K, with
# both planner profiles (baselines/policies.py): "authors", where K is the authors' "max path
# size" (a minimum path length that ends the tree's growth early), and "acp", where K caps the
# tree's depth. two_rooms: 4 robots at 2 m/s, sigma = 0.15 m, N = 1000 (the scenario's values,
# restated so the figure's settings are visible in one place); PF-DWAA as printed (every particle
# allocated). Expected (the paper): completion time falls as K grows and stops improving from about
# K = 15; plan time grows with K.
#   acp eval configs/experiments/fig5_horizon.yaml --out runs/fig5_horizon
name: fig5_horizon
description: "Paper Fig. 5: PF-DWAA on two_rooms, completion and plan time vs path size K, both planner profiles"
scenarios:
  - name: two_rooms
    overrides: {robots.count: 4, robots.max_speed: 2.0, filter.sigma: 0.15,
                filter.n_particles: 1000}
methods:
  - {name: pf_dwaa, label: pf_dwaa, profile: authors}
  - {name: pf_dwaa, label: pf_dwaa_acp, profile: acp}
grid:
  horizon: [5, 10, 15, 20, 25, 30]
seeds: 10
traces: true
snapshot: {method: pf_dwaa, time_s: 30.0, params: {horizon: 20}}
