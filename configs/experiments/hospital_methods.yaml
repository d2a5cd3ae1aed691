# Paper V-B: 3 robots search the hospital floor for a child who changes room; RFID with 5 %
# false negatives and 0.5 % false positives; N = 1000, sigma = 0.15, K = 10.
# PF-DWAA against PF-noDWAA and the fixed-area allocation, in two modes:
#   find  - time to the first true detection (the scenario's mode);
#   track - run the whole time and measure the tracking error after the first detection (the
#           paper: with DWAA the other robots close in once the child is seen, fixed areas don't).
# The planner profile is "acp", the one REPRODUCTION.md's hospital figures were measured with
# (before the "authors" profile existed and became the default).
#   acp eval configs/experiments/hospital_methods.yaml --out runs/hospital
name: hospital_methods
description: "Paper V-B: hospital, 3 robots, fn 5 % / fp 0.5 %, PF-DWAA vs PF-noDWAA vs fixed areas"
scenarios:
  - name: hospital
    overrides: {robots.count: 3, sensor.fn: 0.05, sensor.fp: 0.005}
methods:
  - {name: pf_dwaa, horizon: 10, profile: acp}
  - {name: pf_nodwaa, horizon: 10, profile: acp}
  - {name: fixed_area, horizon: 10, profile: acp}
seeds: 10
episode: {mode: [find, track], max_time: 600.0}
traces: true
snapshot: {time_s: 60.0}
