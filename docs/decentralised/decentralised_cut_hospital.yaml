# The hospital half of configs/experiments/decentralised.yaml (every method, network and seed),
# as run on 2026-12-23 beside the two_rooms half (decentralised_cut_two_rooms.yaml), into a folder
# of its own so that both could run at once:
#   acp eval docs/decentralised/decentralised_cut_hospital.yaml --out runs/decentralised_hospital
# The same name and episodes as the full file's hospital rows.
name: decentralised
description: "decentralised beliefs: comm range x drop x latency, pf_dwaa (own / agreed) and pf_nodwaa (cut: hospital)"
scenarios:
  - {name: hospital, overrides: {belief.mode: decentralised, episode.mode: find}}
methods:
  - {name: pf_dwaa, label: pf_dwaa_own, horizon: 20, reachable_only: true}
  - {name: pf_dwaa, label: pf_dwaa_agreed, horizon: 20, reachable_only: true, allocate_on: agreed}
  - {name: pf_nodwaa, horizon: 20, reachable_only: true}
grid:
  comms.range: [.inf, 10.0, 5.0, 2.0]
  comms.drop: [0.0, 0.3]
  comms.latency: [0.0, 2.0]
seeds: 10
episode: {mode: clear, max_time: 600.0}
