# A frictional planning scenario (issue 9): the Section VII fixture on an open floor with the
# contact friction the paper estimated for its plexiglass parts (mu = 0.2 at every pusher and
# part-part contact), so P pushes are consistent stable solutions, not guarantees (Section II);
# `stable-transport classify --json` reports whether each is also unique (uniqueness.py).
# Assembly: 12 x 8 cm and 8 x 4 cm plexiglass parts in a right-angle pusher (inside corner at
# the assembly-frame origin), units cm; masses from plexiglass density 1.19 g/cm^3, support
# friction 0.3. The goal is across the floor, turned a quarter turn counter-clockwise; planned
# trajectories are replayed in MuJoCo by benchmarks/sim_planned.py (Coulomb support friction).
name: fixture with contact friction on an open floor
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
contact_mu: 0.2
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
