# Planning in a cluttered warehouse: two rows of three shelves and three pallets; the goal is in
# the far corner, heading -90 degrees. Aisles are at least 50 cm wide (3 assembly lengths).
# Assembly: the Section VII fixture of experiment.yaml: 12 x 8 cm and 8 x 4 cm plexiglass parts
# in a right-angle pusher (inside corner at the assembly-frame origin, about 17 x 16 cm with the
# pusher), analysed with frictionless contacts, so every P push is guaranteed to keep the parts
# together (Section II); units cm. At theta = 0 the assembly frame is aligned with the floor.
name: fixture in a cluttered warehouse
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
  workspace: [[0, 0], [330, 265]]
  obstacles:
    # shelves, lower row
    - [[50, 50], [100, 50], [100, 117], [50, 117]]
    - [[150, 50], [200, 50], [200, 117], [150, 117]]
    - [[250, 50], [300, 50], [300, 117], [250, 117]]
    # shelves, upper row
    - [[50, 167], [100, 167], [100, 217], [50, 217]]
    - [[150, 167], [200, 167], [200, 217], [150, 217]]
    - [[250, 167], [300, 167], [300, 217], [250, 217]]
    # pallets
    - [[117, 133], [130, 133], [130, 147], [117, 147]]
    - [[217, 23], [230, 23], [230, 37], [217, 37]]
    - [[267, 130], [280, 130], [280, 143], [267, 143]]
  start: [23, 23, 0]
  goal: [283, 243, -90]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 30
  seed: 1
