# Paper V-A on two_rooms, the allocating methods beside the default pf_dwaa (whose 20 seeds are
# the first rows of two_rooms_methods.yaml): the project's consistent DWAA (a partition for every
# input), reachable_only (allocate and plan on the large room's particles only; the paper
# allocates every particle) and the fixed areas (paper V-B's comparison). The same episodes as
# the same methods in two_rooms_methods.yaml, seed for seed; cheap to run (an allocated subset is
# a quarter of the belief), so split out to run first.
#   acp eval configs/experiments/two_rooms_dwaa_variants.yaml --out runs/two_rooms_dwaa_variants
name: two_rooms_dwaa_variants
description: "two_rooms, clear mode, 20 seeds: PF-DWAA's variants and the fixed areas (authors' planner)"
scenarios:
  - {name: two_rooms}
methods:
  - {name: pf_dwaa, label: pf_dwaa_reachable, horizon: 20, profile: authors, reachable_only: true}
  - {name: pf_dwaa, label: pf_dwaa_consistent, horizon: 20, profile: authors, variant: consistent}
  - {name: fixed_area, horizon: 20, profile: authors}
seeds: 20
episode: {mode: clear, max_time: 600.0}
traces: true
