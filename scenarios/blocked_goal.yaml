# Planning: the frictional block (block_friction.yaml) asked to reach a goal that is walled in.
#
# Assembly: 400 x 100 block [0, 400] x [0, 100] on a flat pusher bar [-50, 450] x [-20, 0]
# (about 500 x 120 with the pusher), pushing friction 0.5, mu_s 0.3, 1 kg; units mm.
# Floor 6000 x 4000. Four 200-thick walls enclose the room [4000, 5000] x [2400, 3600] with no
# door. The goal pose (4500, 2800, 90 degrees) lies inside that room and is itself free (the
# assembly there covers [4400, 4520] x [2750, 3250]), but no path can enter the room: a planner
# must report failure (exit status 1), not a path.
name: frictional block, goal walled in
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
  workspace: [[0, 0], [6000, 4000]]
  obstacles:
    - [[3800, 2200], [5200, 2200], [5200, 2400], [3800, 2400]]   # bottom wall
    - [[3800, 3600], [5200, 3600], [5200, 3800], [3800, 3800]]   # top wall
    - [[3800, 2400], [4000, 2400], [4000, 3600], [3800, 3600]]   # left wall
    - [[5000, 2400], [5200, 2400], [5200, 3600], [5000, 3600]]   # right wall
  start: [500, 500, 0]
  goal: [4500, 2800, 90]
  goal_tolerance: {position: 50, angle: 5}
  speed: {linear: 200, angular: 20}
  planner: sst
  time_limit: 5
  seed: 1
