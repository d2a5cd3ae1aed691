# Issue 14, "against DWAA teammates": one learned robot (robot_0) in a team of three PF-DWAA
# robots (reachable_only, the default authors' planner profile), beside the all-PF-DWAA and
# all-learned teams of learned_vs_dwaa, on the first 10 of its 20 held-out seeds (a PF-DWAA
# teammate costs ~10 s of wall time per episode on a free core: 10 seeds for the session's CPU).
#   mixed_1_learned        robot_0 of the shipped team model (models/macro_two_rooms, trained in a
#                          team of four learners): its zero-shot behaviour beside PF-DWAA
#   mixed_1_learned_tuned  models/macro_mixed_two_rooms: the same network fine-tuned beside three
#                          PF-DWAA teammates (configs/train/macro_mixed_two_rooms.yaml)
# Run from the repository root:
#   acp eval configs/experiments/learned_mixed_team.yaml --out runs/learned_mixed_team --workers 1
name: learned_mixed_team
description: "two_rooms: 1 learned robot + 3 PF-DWAA (reachable_only), 10 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: mixed_1_learned, model: models/macro_two_rooms, controlled: [robot_0], teammates: pf_dwaa, teammate_options: {reachable_only: true}}
  - {name: sb3, label: mixed_1_learned_tuned, model: models/macro_mixed_two_rooms}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009]
episode: {mode: clear, max_time: 600.0}
