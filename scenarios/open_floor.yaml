# Planning on an open floor (the README's default job): no obstacles; the goal is across the
# floor, turned a quarter turn counter-clockwise.
# Assembly: the Section VII fixture of experiment.yaml: 12 x 8 cm and 8 x 4 cm plexiglass parts
# in a right-angle pusher (inside corner at the assembly-frame origin, about 17 x 16 cm with the
# pusher), analysed with frictionless contacts, so every P push is guaranteed to keep the parts
# together (Section II); units cm. At theta = 0 the assembly frame is aligned with the floor.
name: fixture on an open floor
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
  workspace: [[0, 0], [200, 133]]
  obstacles: []
  start: [17, 17, 0]
  goal: [150, 100, 90]
  goal_tolerance: {position: 2, angle: 5}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
