# Planning: the frictional block (block_friction.yaml) across a cluttered warehouse floor.
#
# Assembly: 400 x 100 block [0, 400] x [0, 100] on a flat pusher bar [-50, 450] x [-20, 0]
# (about 500 x 120 with the pusher), pushing friction 0.5, mu_s 0.3, 1 kg; units mm.
# Floor 10000 x 8000: six shelves (1500 x 2000 and 1500 x 1500) in three columns and two rows
# with aisles 1500 wide (1000 along the right wall), plus three 400 x 400 pallets standing in
# aisles. Start bottom left heading +y, goal top right heading +x (theta = -90: the push
# direction +y of the assembly frame turned to world +x).
name: frictional block in a cluttered warehouse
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
  workspace: [[0, 0], [10000, 8000]]
  obstacles:
    # shelves, lower row
    - [[1500, 1500], [3000, 1500], [3000, 3500], [1500, 3500]]
    - [[4500, 1500], [6000, 1500], [6000, 3500], [4500, 3500]]
    - [[7500, 1500], [9000, 1500], [9000, 3500], [7500, 3500]]
    # shelves, upper row
    - [[1500, 5000], [3000, 5000], [3000, 6500], [1500, 6500]]
    - [[4500, 5000], [6000, 5000], [6000, 6500], [4500, 6500]]
    - [[7500, 5000], [9000, 5000], [9000, 6500], [7500, 6500]]
    # pallets
    - [[3500, 4000], [3900, 4000], [3900, 4400], [3500, 4400]]
    - [[6500, 700], [6900, 700], [6900, 1100], [6500, 1100]]
    - [[8000, 3900], [8400, 3900], [8400, 4300], [8000, 4300]]
  start: [700, 700, 0]
  goal: [8500, 7300, -90]
  goal_tolerance: {position: 100, angle: 10}
  speed: {linear: 200, angular: 20}
  planner: sst
  time_limit: 30
  seed: 1
