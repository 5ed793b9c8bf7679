# OMPL.app Barriers_easy: across a hall of barriers
# Source: https://github.com/ompl/omplapp, file resources/2D/Barriers_easy_env.dae, commit 9c67afbb6354699f92dac6aeb637a63677597375
# Licence of the source: OMPL.app: Rice University software licence (academic, non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause.
# Conversion (benchmarks/maps/convert.py): dae read, crop 0..661.03 x -440.23..0.49 source units, moved to the origin and scaled 1 cm per unit (workspace 661.03 x 440.72 cm);
# obstacles simplified outward by 0 cm (never shrunk), cut into hole-free pieces, vertices rounded outward to 0.01 cm: 20 obstacles, 92 vertices.
# Query: Barriers.cfg's start and goal, robot centre -> the footprint's centre; 1 cm per unit, so the
# gaps between the barriers are 40-80 cm; the goal faces back the way the assembly comes.
# Tests: clutter (a hall of barriers; the goal heading reversed)
# Expect: plan.
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm.
name: barriers (OMPL.app Barriers_easy)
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
  workspace: [[0, 0], [661.03, 440.72]]
  obstacles:
    - [[-0.01, 440.24], [-0.01, -0.01], [330.52, -0.01], [330.52, 17.15], [17.1, 17.15], [17.1, 423.26], [330.52, 423.26], [330.52, 440.24]]
    - [[82.46, 384.52], [82.46, 325.05], [102.57, 325.05], [102.57, 384.52]]
    - [[83.71, 279.04], [83.71, 219.57], [103.82, 219.57], [103.82, 279.04]]
    - [[83.98, 178.54], [83.98, 119.07], [104.09, 119.07], [104.09, 178.54]]
    - [[182.62, 109.62], [162.51, 109.62], [162.51, 50.16], [182.62, 50.16]]
    - [[183.89, 312.12], [163.78, 312.12], [163.78, 252.66], [183.89, 252.66]]
    - [[164.05, 211.62], [164.05, 152.16], [184.16, 152.16], [184.16, 211.62]]
    - [[245.04, 76.87], [245.04, 17.4], [265.14, 17.4], [265.14, 76.87]]
    - [[245.05, 325.38], [265.16, 325.38], [265.16, 384.85], [245.05, 384.85]]
    - [[246.31, 279.37], [246.31, 219.9], [266.42, 219.9], [266.42, 279.37]]
    - [[330.5, 440.24], [330.5, 423.26], [643.92, 423.26], [643.92, 17.15], [330.5, 17.15], [330.5, -0.01], [643.94, -0.01], [643.94, 0.48], [661.03, 0.48], [661.03, 440.73], [643.92, 440.73], [643.92, 440.24]]
    - [[338.55, 107.76], [338.55, 48.29], [358.65, 48.29], [358.65, 107.76]]
    - [[339.82, 250.79], [359.93, 250.79], [359.93, 310.26], [339.82, 310.26]]
    - [[340.09, 209.75], [340.09, 150.29], [360.2, 150.29], [360.2, 209.75]]
    - [[460.96, 384], [440.85, 384], [440.85, 324.54], [460.96, 324.54]]
    - [[442.11, 278.52], [442.11, 219.05], [462.21, 219.05], [462.21, 278.52]]
    - [[462.49, 118.55], [462.49, 178.02], [442.38, 178.02], [442.38, 118.55]]
    - [[555, 55.83], [555, 115.3], [534.89, 115.3], [534.89, 55.83]]
    - [[536.16, 258.33], [556.27, 258.33], [556.27, 317.8], [536.16, 317.8]]
    - [[536.43, 217.3], [536.43, 157.83], [556.54, 157.83], [556.54, 217.3]]
  start: [27.31, 358.23, 0]
  goal: [627.5, 72.23, -180]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
