# Issue 14: a learned team against PF-DWAA on the paper's scenario (two_rooms, authors' geometry:
# the closed 2 x 2 m room above the middle of the large room), 20 held-out seeds, clear mode, 600 s.
name: learned_vs_dwaa
description: "two_rooms: macro-action PPO team vs PF-DWAA (default, reachable_only) and lawnmower, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, label: pf_dwaa}
  - {name: pf_dwaa, label: pf_dwaa_reachable, reachable_only: true}
  - {name: lawnmower, label: lawnmower}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
