# Planning: the frictional block (block_friction.yaml) through an S-shaped corridor that forces
# turns in both senses.
#
# Assembly: 400 x 100 block [0, 400] x [0, 100] on a flat pusher bar [-50, 450] x [-20, 0]
# (about 500 x 120 with the pusher), pushing friction 0.5, mu_s 0.3, 1 kg; units mm.
# At theta = 0 the push direction (+y of the assembly frame) is world +y.
# Floor 8000 x 5000 with two 300-thick walls: one rising from the bottom edge at x = 2500..2800
# up to y = 3000 (2000 wide gap above it), one hanging from the top edge at x = 5200..5500 down
# to y = 2000 (2000 wide gap below it). From the start (bottom left, heading +y) the block must
# turn clockwise over the first wall, then counter-clockwise under the second, to the goal on
# the right heading +y. Every gap and lane is >= 2000 wide (4 assembly lengths).
name: frictional block in an S-shaped corridor
units: {length: mm, mass: kg}
gravity: 9810
pusher:
  polygon: [[-50, -20], [450, -20], [450, 0], [-50, 0]]
parts:
  - name: block
    polygon: [[0, 0], [400, 0], [400, 100], [0, 100]]
    mass: 1.0
    mu_support: 0.3
contact_mu: 0.5
contacts: auto
planning:
  workspace: [[0, 0], [8000, 5000]]
  obstacles:
    - [[2500, 0], [2800, 0], [2800, 3000], [2500, 3000]]
    - [[5200, 2000], [5500, 2000], [5500, 5000], [5200, 5000]]
  start: [1000, 1000, 0]
  goal: [6800, 3500, 0]
  goal_tolerance: {position: 100, angle: 10}
  speed: {linear: 200, angular: 20}
  planner: sst
  time_limit: 30
  seed: 1
