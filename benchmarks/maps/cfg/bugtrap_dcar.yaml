# OMPL.app BugTrap_dcar: the dynamic car's bug-trap query
# Source: https://github.com/ompl/omplapp, file resources/2D/BugTrap_planar_env.dae, commit 9c67afbb6354699f92dac6aeb637a63677597375
# Licence of the source: OMPL.app: Rice University software licence (academic, non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause.
# Conversion (benchmarks/maps/convert.py): dae read, crop -50..50 x -50..50 source units, moved to the origin and scaled 5 cm per unit (workspace 500 x 500 cm);
# obstacles simplified outward by 0 cm (never shrunk), cut into hole-free pieces, vertices rounded outward to 0.01 cm: 3 obstacles, 24 vertices.
# Query: BugTrap_dcar.cfg's start (inside the trap, in its upper pocket, facing the pocket's
# closed end) and goal (outside, to the left), robot centre -> the footprint's centre.
# Tests: bug trap (turn round inside the trap, then out through the channel)
# Expect: plan.
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm.
name: bugtrap_dcar (OMPL.app BugTrap_dcar)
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
  workspace: [[0, 0], [500, 500]]
  obstacles:
    - [[-0.01, -0.01], [500.01, -0.01], [500.01, 0.06], [-0.01, 0.06]]
    - [[500.01, 500.01], [-0.01, 500.01], [-0.01, 499.94], [500.01, 499.94]]
    - [[350.01, 350.06], [149.99, 350.06], [149.99, 149.94], [350.01, 149.94], [350.01, 235.06], [264.99, 235.06], [264.99, 219.94], [334.99, 219.94], [334.99, 165.06], [165.01, 165.06], [165.01, 334.94], [334.99, 334.94], [334.99, 280.06], [264.99, 280.06], [264.99, 264.94], [350.01, 264.94]]
  start: [272.5, 303, 0]
  goal: [47.5, 243, 0]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
