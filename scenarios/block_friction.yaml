# The 400 x 100 block of block_frictionless.yaml against the same flat pusher edge, with pushing
# friction mu = 0.5 at the pusher contacts.
#
# Geometry (assembly frame fixed to the pusher, units mm): block [0, 400] x [0, 100], pusher bar
# [-50, 450] x [-20, 0]; contacts: auto gives two point contacts at (0, 0) and (400, 0) with
# normal (0, 1) and mu = 0.5 (friction cone half-angle 26.6 degrees).
# Choices the paper leaves open: uniform block (CM (200, 50), support radius 206.2), mass 1 kg,
# support friction 0.3. Friction at the fence makes stable pushes with rotation possible (CORs
# far to either side of the block), so a car-like path with turns in both senses exists.
# Note: with contact friction, P is a consistent stable solution, not a guarantee (Section VIII).
name: block against a flat fence with friction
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
map:
  region: [[-1500, -1500], [1900, 1600]]
  resolution: 25
