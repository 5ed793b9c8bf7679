# Issue 21, input 2: a block on a fence with contacts at (3, 0), normal (0, 1), and at
# (1.9999999998, 0), normal (9e-10, 1); support_radius 1e-5. Exact label of --translate 90: I
# (a rational Farkas certificate exists; violation 2.5e-5). The merged contacts said P.
name: fence with 1e-10 offsets
units: {length: mm, mass: kg}
gravity: 9810
pusher:
  polygon: [[-1, -1], [5, -1], [5, 0], [-1, 0]]
parts:
  - name: block
    polygon: [[0, 0], [4, 0], [4, 1], [0, 1]]
    mass: 1.0
    mu_support: 0.3
    support_radius: 1.0e-5
contacts:
  - {part: block, other: pusher, point: [3, 0], normal: [0, 1]}
  - {part: block, other: pusher, point: [1.9999999998, 0], normal: [9.0e-10, 1]}
