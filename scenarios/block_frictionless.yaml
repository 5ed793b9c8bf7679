# A single 400 x 100 block lying flat against a straight pusher edge, frictionless contacts.
#
# Geometry (assembly frame fixed to the pusher, units mm): the block occupies [0, 400] x [0, 100];
# the pusher is a 500 x 20 bar just below it, [-50, 450] x [-20, 0], so the whole bottom edge of
# the block touches the pusher edge y = 0. contacts: auto turns this edge-edge contact into two
# point contacts at (0, 0) and (400, 0), normal (0, 1) (Section III).
# Choices the paper leaves open: uniform block (CM at the centroid (200, 50), support radius =
# farthest corner = 206.2), mass 1 kg, support friction 0.3 (labels do not depend on mass or mu_s
# for a single part).
# With a flat frictionless fence the pusher can only push the block straight ahead: the only
# P twist is the translation along +y of the assembly frame (rotations are at best U). So the
# planning section below asks for a straight push: the goal lies straight ahead of the start,
# with the same heading. For turning paths use block_friction.yaml.
name: block against a flat frictionless fence
units: {length: mm, mass: kg}
gravity: 9810
pusher:
  polygon: [[-50, -20], [450, -20], [450, 0], [-50, 0]]
parts:
  - name: block
    polygon: [[0, 0], [400, 0], [400, 100], [0, 100]]
    mass: 1.0
    mu_support: 0.3
contact_mu: 0.0
contacts: auto
planning:
  # Open floor, no obstacles; theta = 0 pushes along world +y.
  workspace: [[0, 0], [6000, 4000]]
  obstacles: []
  start: [500, 500, 0]
  goal: [500, 3000, 0]
  goal_tolerance: {position: 50, angle: 5}
  speed: {linear: 200, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
map:
  region: [[-1500, -1500], [1900, 1600]]
  resolution: 25
