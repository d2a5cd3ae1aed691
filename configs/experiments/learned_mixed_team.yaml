# Issue 14, "against DWAA teammates": one learned robot (robot_0) in a team of three PF-DWAA
# robots (reachable_only, the default authors' planner profile), beside the all-PF-DWAA and
# all-learned teams, on the 20 held-out seeds of learned_vs_dwaa (2,000,000-2,000,019).
#   pf_dwaa_reachable      four PF-DWAA robots (reachable_only): the team the learner joins
#   mixed_1_learned        robot_0 of the shipped team model (models/macro_two_rooms, trained in a
#                          team of four learners): its zero-shot behaviour beside PF-DWAA
#   mixed_1_learned_tuned  models/macro_mixed_two_rooms: the same network fine-tuned beside three
#                          PF-DWAA teammates (configs/train/macro_mixed_two_rooms.yaml)
#   learned                four robots of the shipped team model (its mean action)
# Run from the repository root (a PF-DWAA robot costs ~10 s of wall time per episode on a free
# core):
#   acp eval configs/experiments/learned_mixed_team.yaml --out runs/learned_mixed_team --workers 1
name: learned_mixed_team
description: "two_rooms: 4 PF-DWAA (reachable_only) vs 3 PF-DWAA + 1 learned vs 4 learned, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, label: pf_dwaa_reachable, reachable_only: true}
  - {name: sb3, label: mixed_1_learned, model: models/macro_two_rooms, controlled: [robot_0], teammates: pf_dwaa, teammate_options: {reachable_only: true}}
  - {name: sb3, label: mixed_1_learned_tuned, model: models/macro_mixed_two_rooms}
  - {name: sb3, label: learned, model: models/macro_two_rooms}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
