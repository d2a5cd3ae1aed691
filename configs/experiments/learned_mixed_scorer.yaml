# Issue 14, "against DWAA teammates", with the shipped candidate scorer
# (models/macro_scorer_two_rooms, trained from a uniform start in a team of four learners):
# one scorer robot (robot_0, zero-shot) in a team of three PF-DWAA robots (reachable_only, the
# default authors' planner profile), beside the all-PF-DWAA and all-scorer teams, on the 20
# held-out seeds of learned_vs_dwaa (2,000,000-2,000,019). learned_mixed_team.yaml is the same
# table for the previous, rule-started model.
#   pf_dwaa_reachable   four PF-DWAA robots (reachable_only): the team the learner joins
#   mixed_1_scorer      robot_0 of the shipped scorer team beside three PF-DWAA robots
#   learned             four robots of the shipped scorer team (its mean action)
# Run from the repository root:
#   acp eval configs/experiments/learned_mixed_scorer.yaml --out runs/learned_mixed_scorer --workers 1
name: learned_mixed_scorer
description: "two_rooms: 4 PF-DWAA (reachable_only) vs 3 PF-DWAA + 1 candidate scorer vs 4 scorers, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, label: pf_dwaa_reachable, reachable_only: true}
  - {name: sb3, label: mixed_1_scorer, model: models/macro_scorer_two_rooms, controlled: [robot_0], teammates: pf_dwaa, teammate_options: {reachable_only: true}}
  - {name: sb3, label: learned, model: models/macro_scorer_two_rooms}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
