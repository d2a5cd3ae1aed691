# Issue 14: a learned team against PF-DWAA on the paper's scenario (two_rooms, the authors'
# geometry: the closed 2 x 2 m room above the middle of the large room), clear mode, 600 s, on 20
# held-out seeds (training starts its copies from seeds 0-15 and evaluates on 1,000,000+; the
# action design was tuned on 3,000,000-3,000,004).
#   learned              the shipped macro-action PPO team (models/macro_scorer_two_rooms, from
#                        configs/train/macro_scorer_two_rooms.yaml: a candidate-scoring actor
#                        trained from a uniform start on 1.2 m goal cells every 0.6 s), its
#                        mean (most probable) action
#   learned_sampled      the same, sampling its goal choices (seeded by the episode)
#   learned_rule_prior   the previous shipped model (models/macro_two_rooms, started at the rule
#                        by top_candidate_prior 0.9; its mean action is the rule at every decision)
#   macro_greedy         the untrained rule on the same macro actions: always the top-ranked goal
#   pf_dwaa              the paper's planner with its defaults (the authors' planner profile):
#                        allocating and planning on every particle, as printed
#   pf_dwaa_reachable    the same on the particles robots can reach (reachable_only)
#   lawnmower            boustrophedon sweep of fixed equal-area regions
# Run from the repository root (the model paths are relative):
#   acp eval configs/experiments/learned_vs_dwaa.yaml --out runs/learned_vs_dwaa --workers 1
name: learned_vs_dwaa
description: "two_rooms: macro-action PPO team vs PF-DWAA (defaults, reachable_only) and lawnmower, 20 held-out seeds"
scenarios:
  - {name: two_rooms}
methods:
  - {name: sb3, label: learned, model: models/macro_scorer_two_rooms}
  - {name: sb3, label: learned_sampled, model: models/macro_scorer_two_rooms, deterministic: false}
  - {name: sb3, label: learned_rule_prior, model: models/macro_two_rooms}
  - {name: macro_greedy, label: macro_greedy, period_s: 0.6, cell: 1.2, distance_scale: 3.0}
  - {name: lawnmower, label: lawnmower}
  - {name: pf_dwaa, label: pf_dwaa_reachable, reachable_only: true}
  - {name: pf_dwaa, label: pf_dwaa}
seeds: [2000000, 2000001, 2000002, 2000003, 2000004, 2000005, 2000006, 2000007, 2000008, 2000009, 2000010, 2000011, 2000012, 2000013, 2000014, 2000015, 2000016, 2000017, 2000018, 2000019]
episode: {mode: clear, max_time: 600.0}
