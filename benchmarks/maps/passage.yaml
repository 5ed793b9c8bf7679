# OMPL.app Passage_planar: a narrow slanted passage
# Source: https://github.com/ompl/omplapp, file resources/2D/Passage_planar_env.dae, commit 9c67afbb6354699f92dac6aeb637a63677597375
# Licence of the source: OMPL.app: Rice University software licence (academic, non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause.
# Conversion (benchmarks/maps/convert.py): dae read, crop -50..50 x -50..50 source units, moved to the origin and scaled 3.5 cm per unit (workspace 350 x 350 cm);
# obstacles simplified outward by 0 cm (never shrunk), cut into hole-free pieces, vertices rounded outward to 0.01 cm: 3 obstacles, 18 vertices.
# Query (ours: the source has no .cfg): bottom left to top right. Both walls touch the workspace edge,
# so the only way is the 30 cm gap between their tips.
# Tests: narrow passage (a slanted gap twice the footprint's width; walls touch the boundary)
# Expect: plan.
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm.
name: passage (OMPL.app Passage_planar)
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
  workspace: [[0, 0], [350, 350]]
  obstacles:
    - [[161.1, 349.89], [160.69, 349.89], [160.72, 350.01], [-0.01, 350.01], [-0.02, 349.99], [142.85, 349.85], [142.85, 285.91], [172.42, 163.32], [217.44, 193.31]]
    - [[161.09, 349.87], [350.02, 349.99], [350.01, 350.01], [161.04, 350.01]]
    - [[273.37, 205.31], [256.63, 212.65], [178.2, 1.46], [177.64, -0.01], [198.83, -0.01]]
  start: [59.5, 45, 90]
  goal: [304.5, 290, 90]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
