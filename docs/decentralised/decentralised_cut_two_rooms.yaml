# The two_rooms half of configs/experiments/decentralised.yaml (every method, network and seed;
# hospital not run), as run on 2026-12-23:
#   acp eval docs/decentralised/decentralised_cut_two_rooms.yaml --out runs/decentralised
# The same name and episodes as the full file, so the full budget continues in the same folder:
#   acp eval configs/experiments/decentralised.yaml --out runs/decentralised --resume
name: decentralised
description: "decentralised beliefs: comm range x drop x latency, pf_dwaa (own / agreed) and pf_nodwaa (cut: two_rooms)"
scenarios:
  - {name: two_rooms, overrides: {belief.mode: decentralised}}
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
