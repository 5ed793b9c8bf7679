# OMPL.app BugTrap_planar, small: goal inside the trap
# Source: https://github.com/ompl/omplapp, file resources/2D/BugTrap_planar_env.dae, commit 9c67afbb6354699f92dac6aeb637a63677597375
# Licence of the source: OMPL.app: Rice University software licence (academic, non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause.
# Conversion (benchmarks/maps/convert.py): dae read, crop -50..50 x -50..50 source units, moved to the origin and scaled 2.2 cm per unit (workspace 220 x 220 cm);
# obstacles simplified outward by 0 cm (never shrunk), cut into hole-free pieces, vertices rounded outward to 0.01 cm: 3 obstacles, 24 vertices.
# Query (ours): the bug trap at 2.2 cm per unit; the goal is inside the trap, whose only opening is a
# 13.2 cm channel (source y -3..3), narrower than the footprint's smallest width (15.33 cm): no plan
# exists, though the goal pose is free and the lower bound is finite.
# Tests: no plan (goal in a pocket the assembly cannot enter)
# Expect: no plan.
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm.
name: bugtrap_no_plan (OMPL.app BugTrap_planar, small)
units: {length: cm, mass: kg}
gravity: 981
pusher:
  polygon: [[-1, -1], [16, -1], [16, 0], [0, 0], [0, 15], [-1, 15]]
parts:
  - name: large
    polygon: [[0, 0], [12, 0], [12, 8], [0, 8]]
    mass: 0.2856
    mu_support: 0.3
  - name: small
    polygon: [[0, 8], [8, 8], [8, 12], [0, 12]]
    mass: 0.0952
    mu_support: 0.3
contact_mu: 0.0
contacts: auto
planning:
  workspace: [[0, 0], [220, 220]]
  obstacles:
    - [[-0.01, 0.03], [-0.01, -0.01], [220.01, -0.01], [220.01, 0.03]]
    - [[220.01, 220.01], [-0.01, 220.01], [-0.01, 219.97], [220.01, 219.97]]
    - [[154.01, 154.03], [65.99, 154.03], [65.99, 65.97], [154.01, 65.97], [154.01, 103.43], [116.59, 103.43], [116.59, 96.77], [147.39, 96.77], [147.39, 72.63], [72.61, 72.63], [72.61, 147.37], [147.39, 147.37], [147.39, 123.23], [116.59, 123.23], [116.59, 116.57], [154.01, 116.57]]
  start: [21.14, 81, 0]
  goal: [101.6, 102.5, 90]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
