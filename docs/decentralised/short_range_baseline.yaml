# The baseline of decentralised_short_range.yaml: no remedy, the same seeds (0-1), pf_dwaa on its
# own filter at 5 and 2 m; seed 0 is also in decentralised.yaml's grid (range 5 / 2, drop 0,
# latency 0: the same episodes bit for bit).
#   nice acp eval docs/decentralised/short_range_baseline.yaml --out runs/short_range_baseline --workers 1
name: decentralised_short_range_baseline
description: "short radio range without a remedy, pf_dwaa on its own filter"
scenarios:
  - {name: two_rooms, label: none, overrides: {belief.mode: decentralised}}
methods:
  - {name: pf_dwaa, label: pf_dwaa_own, horizon: 20, reachable_only: true}
grid:
  comms.range: [5.0, 2.0]
seeds: 2
episode: {mode: clear, max_time: 600.0}
