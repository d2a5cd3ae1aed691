# Paper V-C (the real experiment, Fig. 9-10): 2 robots search a corridor with two rooms they
# cannot enter; the child is in one of the rooms. Once the corridor is cleared each robot should
# end up guarding a different room's door. The column guards_distinct_doors (1/0) says whether,
# at the end (240 s), every robot is within 3 m of a different closed room's door; its mean per
# method is the fraction of seeds where that happens, with DWAA (pf_dwaa) and without (pf_nodwaa).
# clear_time_s says when the corridor was cleared.
# The planner profile is "acp", the one REPRODUCTION.md's corridor figures were measured with
# (before the "authors" profile existed and became the default).
#   acp eval configs/experiments/corridor.yaml --out runs/corridor
name: corridor
description: "Paper V-C: corridor, 2 robots; fraction of seeds where each robot guards a different door"
scenarios:
  - name: corridor
methods:
  - {name: pf_dwaa, horizon: 20, profile: acp}
  - {name: pf_nodwaa, horizon: 20, profile: acp}
seeds: 50
guard_radius_m: 3.0
traces: true
snapshot: {time_s: 200.0}
