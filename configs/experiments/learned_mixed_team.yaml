# Issue 14, "against DWAA teammates": one robot of the shipped macro-action PPO team
# (models/macro_two_rooms, trained in a team of four learners) dropped into a team of PF-DWAA
# robots (reachable_only), beside the all-PF-DWAA and all-learned teams of learned_vs_dwaa, on
# the same 20 held-out seeds. Run from the repository root:
#   acp eval configs/experiments/learned_mixed_team.yaml --out runs/learned_mixed_team --workers 1
name: learned_mixed_team
description: "two_rooms: 1 learned robot + 3 PF-DWAA (reachable_only), 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: mixed_1_learned, model: models/macro_two_rooms, controlled: [robot_0], teammates: pf_dwaa, teammate_options: {reachable_only: true, profile: acp}}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
