# Planning through an S-shaped corridor that forces turns in both senses: two 10 cm walls, one
# rising from the bottom edge at x = 83..93 up to y = 100 (70 cm gap above it), one hanging from
# the top edge at x = 173..183 down to y = 67 (67 cm gap below it). From the start (bottom left)
# the assembly must go up over the first wall, then down under the second, to the goal.
# Assembly: the Section VII fixture of experiment.yaml: 12 x 8 cm and 8 x 4 cm plexiglass parts
# in a right-angle pusher (inside corner at the assembly-frame origin, about 17 x 16 cm with the
# pusher), analysed with frictionless contacts, so every P push is guaranteed to keep the parts
# together (Section II); units cm. At theta = 0 the assembly frame is aligned with the floor.
name: fixture in an S-shaped corridor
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
  workspace: [[0, 0], [270, 170]]
  obstacles:
    - [[83, 0], [93, 0], [93, 100], [83, 100]]
    - [[173, 67], [183, 67], [183, 170], [173, 170]]
  start: [33, 33, 0]
  goal: [227, 117, 0]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 30
  seed: 1
