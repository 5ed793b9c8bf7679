# Planning through an S-bend between two walls (issue 8): a 10 m x 7 m floor; one wall rises
# from the bottom edge at x = 3.3..3.6 up to y = 4.6 (2.4 m gap above it), one hangs from the
# top edge at x = 6.4..6.7 down to y = 2.4 (2.4 m gap below it). From the start (bottom left)
# the assembly must go up over the first wall, then down under the second, to the goal.
# Assembly: a two-part stack in an L pusher WITH friction at the contacts (mu 0.3): a 0.6 x 0.4 m
# crate in the pusher's inside corner (the assembly-frame origin) and a 0.4 x 0.2 m box on top
# of it against the pusher's wall; units m. With contact friction, P is a consistent stable
# solution rather than a guarantee (Section VIII).
name: two-part stack in an S-bend (with friction)
units: {length: m, mass: kg}
gravity: 9.81
pusher:
  polygon: [[-0.05, -0.05], [0.8, -0.05], [0.8, 0], [0, 0], [0, 0.75], [-0.05, 0.75]]
parts:
  - name: crate
    polygon: [[0, 0], [0.6, 0], [0.6, 0.4], [0, 0.4]]
    mass: 12.0
    mu_support: 0.4
  - name: box
    polygon: [[0, 0.4], [0.4, 0.4], [0.4, 0.6], [0, 0.6]]
    mass: 4.0
    mu_support: 0.4
contact_mu: 0.3
contacts: auto
planning:
  workspace: [[0, 0], [10, 7]]
  obstacles:
    - [[3.3, 0], [3.6, 0], [3.6, 4.6], [3.3, 4.6]]
    - [[6.4, 2.4], [6.7, 2.4], [6.7, 7], [6.4, 7]]
  start: [1.2, 1.2, 0]
  goal: [8.6, 5.6, 0]
  goal_tolerance: {position: 0.15, angle: 10}
  speed: {linear: 0.35, angular: 20}
  planner: lattice
  time_limit: 20
  seed: 1
