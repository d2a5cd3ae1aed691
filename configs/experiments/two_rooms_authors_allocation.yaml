# PF-DWAA on two_rooms with the allocation as the authors CODED it (variant "authors":
# divide_points/divide_1to1 of motion_planner_coop.py at commit 610bc33, whose divide keeps up to
# 0.1 of the belief's mass above a subset's desired weight; baselines/allocation.py) instead of
# Algorithm 2 as printed (variant "paper", the default). Both robot orders: the world file's
# (two_rooms as shipped) and the authors' launch file's (robot i has i robots on its left, see
# two_rooms_launch_order.yaml) — the latter with the authors' divide is the authors' own
# configuration of DWAA. The question: is the default pf_dwaa's end game (robots waiting at the
# closed room's wall) an artefact of following the printed algorithm?
#   acp eval configs/experiments/two_rooms_authors_allocation.yaml --out runs/two_rooms_authors_allocation
name: two_rooms_authors_allocation
description: "two_rooms, PF-DWAA with the authors' coded allocation, world-file and launch-file robot orders"
scenarios:
  - {name: two_rooms}
  - name: two_rooms
    label: two_rooms_launch_order
    overrides:
      robots.starts: [[-14.0, -4.0], [-0.5, 0.0], [-2.5, -2.0], [12.0, -2.0],
                      [6.0, 1.0], [-8.0, 1.0], [17.0, 1.0], [-18.0, 1.0]]
methods:
  - {name: pf_dwaa, label: pf_dwaa_authors_alloc, horizon: 20, profile: authors, variant: authors}
seeds: 20
episode: {mode: clear, max_time: 600.0}
traces: true
