# Paper V-A's completion time is "the time that the team of robots needs to be confident that the
# target is not in the accessible zone". With one shared filter (PF-DWAA, PF-noDWAA) that is when
# the shared filter clears (two_rooms_methods.yaml). noPF-noDWAA has no common belief: each robot's
# own filter holds only its own readings. This run lets noPF-noDWAA go on past the shared filter's
# clearing (mode track: no termination, the same episodes as in two_rooms_methods.yaml up to
# there, seed for seed) and reports when the first and the last robot's own filter clears
# (extra_metrics own_belief_clear_time_s_first / _last; clear_time_s is the shared filter's, as in
# clear mode). 1200 s: twice the V-A limit, so that "not confident in 600 s" is visible as such.
#   acp eval configs/experiments/two_rooms_team_confident.yaml --out runs/two_rooms_team_confident
name: two_rooms_team_confident
description: "two_rooms, 20 seeds: when noPF-noDWAA's robots are each confident (own filters), past the shared filter's clearing"
scenarios:
  - {name: two_rooms}
methods:
  - {name: nopf_nodwaa, horizon: 20, profile: authors}
seeds: 20
episode: {mode: track, max_time: 1200.0}
traces: true
