# DWAA as printed (paper III-C, Algorithms 1-2; variant "paper", with the authors' m_left : 1
# split) against the "consistent" variant, which is disjoint and covers every particle by
# construction. Per episode, max_overlap_particles is the most particles two robots claimed at
# one allocation round and unassigned_particles the most that no robot claimed. The paper says
# (V-A): "there were no overlapping particle assignments during these simulations".
# Short episodes suffice: the counts come from every allocation round. The "acp" planner profile
# is used because it allocates at a fixed period (every 5 s, the whole team); with the "authors"
# profile each robot allocates alone, when it replans, and no round holds every robot's subset.
#   acp eval configs/experiments/dwaa_overlap.yaml --out runs/dwaa_overlap
name: dwaa_overlap
description: "DWAA overlap / unassigned particle counts: the printed algorithm vs the consistent variant"
scenarios:
  - {name: two_rooms}
  - {name: two_rooms_slow}
methods:
  - {name: pf_dwaa, label: pf_dwaa_paper, horizon: 20, profile: acp, variant: paper}
  - {name: pf_dwaa, label: pf_dwaa_consistent, horizon: 20, profile: acp, variant: consistent}
grid:
  robots.count: [2, 3, 4, 5, 6]
seeds: 10
episode: {max_time: 120.0}
snapshot: {method: pf_dwaa_paper, time_s: 30.0, params: {robots.count: 4}}
