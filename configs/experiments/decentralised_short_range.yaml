# Issue 15: remedies for a team split by short radio range, in the network and belief layers.
# At 5 m and 2 m the robots of two_rooms mostly hear nobody: after comms.timeout each believes
# every teammate failed, divides its own filter among one robot and searches where the others
# search (decentralised.yaml). Two remedies, alone and together, on pf_dwaa (own filter):
#   relay:    comms.hops 4 — messages relayed by teammates in range (multi-hop; each link adds
#             the latency, every retransmission counted in msgs_relayed)
#   in_range: comms.liveness in_range — only the silence while a teammate's last known place is
#             within reach counts towards the timeout, so a teammate out of range is not taken
#             for failed and DWAA keeps dividing among the whole team
# The same seeds without a remedy are the range 5 / 2 m, drop 0, latency 0 rows of
# decentralised.yaml (the same episodes bit for bit).
#   nice acp eval configs/experiments/decentralised_short_range.yaml --out runs/decentralised_short_range --workers 1
name: decentralised_short_range
description: "short radio range: multi-hop relaying and range-aware liveness, pf_dwaa on its own filter"
scenarios:
  - {name: two_rooms, label: relay, overrides: {belief.mode: decentralised, comms.hops: 4}}
  - {name: two_rooms, label: in_range, overrides: {belief.mode: decentralised, comms.liveness: in_range}}
  - name: two_rooms
    label: relay_in_range
    overrides: {belief.mode: decentralised, comms.hops: 4, comms.liveness: in_range}
methods:
  - {name: pf_dwaa, label: pf_dwaa_own, horizon: 20, reachable_only: true}
grid:
  comms.range: [5.0, 2.0]
seeds: 2
episode: {mode: clear, max_time: 600.0}
