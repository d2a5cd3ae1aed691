# Paper V-A, Fig. 5: completion time and plan time against the RRT* maximum path size K.
# two_rooms: 4 robots at 2 m/s, the PF's random-walk sigma = 0.15 m, N = 1000 particles
# (the scenario's values, restated here so the figure's settings are visible in one place).
# Expected: completion time falls as K grows and stops improving from about K = 15; plan time
# grows with K.
#   acp eval configs/experiments/fig5_horizon.yaml --out runs/fig5
name: fig5_horizon
description: "Paper Fig. 5: PF-DWAA on two_rooms, completion and plan time vs path size K"
scenarios:
  - name: two_rooms
    overrides: {robots.count: 4, robots.max_speed: 2.0, filter.sigma: 0.15,
                filter.n_particles: 1000}
# reachable_only: the paper's allocation (every particle) leaves most robots on particles in the
# small room they cannot clear, and then no run clears the large room within 600 s
# (two_rooms_methods.yaml compares both); K is what this experiment varies.
methods:
  - {name: pf_dwaa, reachable_only: true}
grid:
  horizon: [5, 10, 15, 20, 25, 30]
seeds: 10
traces: true
snapshot: {time_s: 30.0, params: {horizon: 20}}
