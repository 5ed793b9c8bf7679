# OMPL.app H_planar: through the H's slot
# Source: https://github.com/ompl/omplapp, file resources/2D/H_planar_env.dae, commit 9c67afbb6354699f92dac6aeb637a63677597375
# Licence of the source: OMPL.app: Rice University software licence (academic, non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause.
# Conversion (benchmarks/maps/convert.py): dae read, crop -55..55 x -55.03..55.03 source units, moved to the origin and scaled 4 cm per unit (workspace 440 x 440.24 cm);
# obstacles simplified outward by 0 cm (never shrunk), cut into hole-free pieces, vertices rounded outward to 0.01 cm: 5 obstacles, 52 vertices.
# Query (ours: the source has no .cfg): up the left column, through the 22 cm slot between the H's
# blocks (100 cm long; the footprint's smallest width is 15.33 cm), then up the right column.
# Tests: narrow passage (a long slot 1.4 times the footprint's smallest width)
# Expect: plan.
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm.
name: h_slot (OMPL.app H_planar)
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
  workspace: [[0, 0], [440, 440.24]]
  obstacles:
    - [[-0.01, 0.03], [220.01, 0.03], [220.01, 208.42], [152.4, 208.42], [152.4, 20.95], [200.83, 20.22], [20.01, 20.22], [20.01, 420.02], [151.67, 420.02], [151.67, 230.31], [220.01, 230.31], [220.01, 420.21], [151.69, 420.21], [151.69, 420.64], [220.01, 420.64], [220.01, 440.21], [-0.01, 440.21]]
    - [[246.56, 0.03], [246.56, 19.72], [226.15, 20.03], [246.56, 20.03], [246.56, 208.42], [219.99, 208.42], [219.99, 0.03]]
    - [[246.56, 230.31], [246.56, 420.21], [219.99, 420.21], [219.99, 230.31]]
    - [[219.99, 440.21], [219.99, 420.64], [246.56, 420.64], [246.56, 440.21]]
    - [[246.54, 440.21], [246.54, 420.64], [252.95, 420.64], [252.73, 420.21], [246.54, 420.21], [246.54, 230.31], [253.07, 230.31], [253.07, 420.02], [419.99, 420.02], [419.99, 20.22], [253.8, 20.22], [253.8, 208.42], [246.54, 208.42], [246.54, 20.03], [253.78, 20.03], [253.78, 19.61], [246.54, 19.72], [246.54, 0.03], [440.01, 0.03], [440.01, 440.21]]
  start: [87, 72.62, 90]
  goal: [347, 352.62, 90]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
