# Issue 15: decentralised beliefs over a lossy, range-limited network (acp_env/comms.py,
# acp_env/fusion.py). Every robot owns a particle filter fed by the readings its teammates'
# messages bring (fusion "readings", out-of-sequence readings replayed); completion is measured
# on the oracle filter (every reading). pf_dwaa_own divides each robot's own filter among the
# teammates it believes alive (coordination variables differ, subsets overlap: max_overlap_*
# columns, measured against the oracle on the map); pf_dwaa_agreed is the remedy: it divides the
# filter state through the last 1 s grid step for which it holds every teammate's readings,
# identical bit for bit on every robot that holds the same readings. reachable_only: see
# two_rooms_methods.yaml (the fastest PF-DWAA variant there). hospital runs in its own mode,
# find (time to the first true detection): its wards are all reachable and the child walks
# between them, so its belief never leaves the reachable region and clear mode would never end.
# Full budget (2 scenarios x 16 networks x 3 methods x 10 seeds = 960 episodes; hours):
#   acp eval configs/experiments/decentralised.yaml --out runs/decentralised
# The README's table comes from decentralised_quick.yaml (what this machine could run).
name: decentralised
description: "decentralised beliefs: comm range x drop x latency, pf_dwaa (own / agreed) and pf_nodwaa"
scenarios:
  - {name: two_rooms, overrides: {belief.mode: decentralised}}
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
