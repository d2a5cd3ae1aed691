# Every registered method (acp_env.policies entry points of acp_env and baselines; check with
# `python -c "import acp_env.policies as p; print(p.available_policies())"`) with its default
# options on two_rooms (clear) and the hospital (find), the same seeds for all.
#   acp eval configs/experiments/all_baselines.yaml --out runs/all_baselines
name: all_baselines
description: "Every registered method on two_rooms and hospital, default options"
scenarios:
  - {name: two_rooms}
  - {name: hospital}
methods:
  - {name: pf_dwaa}
  - {name: pf_nodwaa}
  - {name: nopf_nodwaa}
  - {name: fixed_area}
  - {name: greedy}
  - {name: lawnmower}
  - {name: random}
seeds: 10
episode: {max_time: 600.0}
traces: true
snapshot: {time_s: 30.0}
