# two_rooms_end: the first layout of this project (the small room past the right end of the
# large room, robots starting at the left end), beside two_rooms_methods on the authors' map.
# With the room at the end of the p_ini -> p_end axis, DWAA as printed gives the small room's
# particles (most of the belief once the large room is half searched) to the robots at that end,
# which then have nothing they can clear: "an end room starves DWAA".
#   acp eval configs/experiments/two_rooms_end_methods.yaml --out runs/two_rooms_end_methods
name: two_rooms_end_methods
description: "two_rooms_end (small room at the end of the axis): PF-DWAA (both profiles, reachable_only) vs PF-noDWAA, noPF-noDWAA"
scenarios:
  - {name: two_rooms_end}
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
  - {name: pf_nodwaa, horizon: 20, profile: authors}
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
  - {name: pf_dwaa, label: pf_dwaa_acp, horizon: 20, profile: acp}
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, profile: authors, reachable_only: true}
  - {name: pf_dwaa, label: pf_dwaa_acp_reachable, horizon: 20, profile: acp, reachable_only: true}
seeds: 10
episode: {mode: clear, max_time: 600.0}
traces: true
