# CI smoke run: the whole pipeline (episodes, resume, summary, plots, snapshot) in seconds.
# two_rooms with 2 robots, 300 particles and a 15 s time limit; the random floor and PF-DWAA.
#   acp eval smoke --out runs/smoke
name: smoke
description: "CI smoke test: two_rooms, 15 s episodes, random and pf_dwaa, 2 seeds"
scenarios:
  - {name: two_rooms, overrides: {robots.count: 2, filter.n_particles: 300}}
methods:
  - {name: random}
  - {name: pf_dwaa, horizon: 10}
seeds: 2
episode: {max_time: 15.0}
traces: true
snapshot: {method: pf_dwaa, time_s: 5.0}
