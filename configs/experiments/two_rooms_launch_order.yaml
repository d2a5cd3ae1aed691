# PF-DWAA on two_rooms with the robots in the authors' ALLOCATION order instead of the world
# file's order. DWAA orders the robots by index (robot i has i robots on its left, paper III-C);
# two_rooms lists the starts in the order of maiss_4robots.world (pioneer0..3), whose robot at
# x = 12 (pioneer0) is robot 0, the leftmost in DWAA's order. In the authors'
# simulation_coop_4.launch each planner is told its own left/right counts instead: pioneer1
# (-14, -4) has 0 robots on its left, pioneer2 (-0.5, 0) 1, pioneer3 (-2.5, -2) 2 and pioneer0
# (12, -2) 3. This experiment runs that order: robot i starts where the authors' robot with
# left_agents = i started (starts 5-8 as in two_rooms.yaml).
#   acp eval configs/experiments/two_rooms_launch_order.yaml --out runs/two_rooms_launch_order
name: two_rooms_launch_order
description: "two_rooms, PF-DWAA with the robots in the authors' allocation order (launch file left_agents)"
scenarios:
  - name: two_rooms
    label: two_rooms_launch_order
    overrides:
      robots.starts: [[-14.0, -4.0], [-0.5, 0.0], [-2.5, -2.0], [12.0, -2.0],
                      [6.0, 1.0], [-8.0, 1.0], [17.0, 1.0], [-18.0, 1.0]]
methods:
  - {name: pf_dwaa, horizon: 20, profile: authors}
seeds: 20
episode: {mode: clear, max_time: 600.0}
