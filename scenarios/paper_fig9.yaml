# The three-part assembly of Fig. 9 / Fig. 10, as closely as the text allows.
#
# The paper gives: two rectangles 400 units long and a longer one; pushing friction 0.5 at all
# contacts; the same support friction for all parts; mass of the longer part = 10/7 x the mass
# of each of the others; the origin for CORs at the lower left corner of the horizontal
# rectangle; sphere length scale l = 188; grid resolution 25 units.
# Chosen here (the figure itself is not available):
# * all rectangles are 100 wide; the longer one is 600 x 100 (its mass is set to 10/7 directly,
#   not derived from its area);
# * an L-shaped pusher (fixture) with its inside corner at the origin: a floor edge y = 0 for
#   x in [0, 450] and a wall edge x = 0 for y in [0, 550];
# * "horizontal": [0, 400] x [0, 100], sitting in the pusher corner (floor and wall contacts);
# * "vertical": [0, 100] x [100, 500], standing on the horizontal one against the wall;
# * "long": [100, 700] x [100, 200], lying on the horizontal one against the vertical one and
#   overhanging it by 300 to the right.
# contacts: auto finds 12 point contacts (ends of each common edge); a three-body point at
# (100, 100) is resolved into pairwise contacts (Fig. 5). Masses 1, 1 and 10/7; mu_s = 0.3.
name: paper Fig. 9 three-part assembly
units: {length: units, mass: units}
gravity: 9.81
pusher:
  polygon: [[-20, -20], [450, -20], [450, 0], [0, 0], [0, 550], [-20, 550]]
parts:
  - name: horizontal
    polygon: [[0, 0], [400, 0], [400, 100], [0, 100]]
    mass: 1.0
    mu_support: 0.3
  - name: vertical
    polygon: [[0, 100], [100, 100], [100, 500], [0, 500]]
    mass: 1.0
    mu_support: 0.3
  - name: long
    polygon: [[100, 100], [700, 100], [700, 200], [100, 200]]
    mass: 1.4285714285714286   # 10/7
    mu_support: 0.3
contact_mu: 0.5
contacts: auto
map:
  region: [[-1500, -1500], [1500, 1500]]
  resolution: 25
  length_scale: 188
