# CI smoke run: the whole pipeline (episodes, resume, summary, plots, snapshot) in seconds.
# two_rooms with 2 robots and a 15 s time limit, the random floor and the scripted lawnmower.
name: smoke
description: "CI smoke test: two_rooms, 15 s episodes, random and lawnmower, 2 seeds"
scenarios:
  - {name: two_rooms, overrides: {robots.count: 2, filter.n_particles: 300}}
methods:
  - {name: random}
  - {name: lawnmower}
seeds: 2
episode: {max_time: 15.0}
traces: true
snapshot: {method: lawnmower, time_s: 5.0}
