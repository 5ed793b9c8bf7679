# The two-part assembly of Fig. 11 / Fig. 12: a right triangle resting in an interior corner of
# the other part, frictionless contacts everywhere.
#
# The paper gives: a right triangle with 200-unit legs; it rests in an interior (concave) corner
# of the other part; frictionless pushing contacts; the same support friction for both parts;
# mass ratio triangle / other = 5/9; origin for CORs at the corner of the pusher; l = 235.
# Chosen here (the figure itself is not available):
# * an L-shaped pusher with its inside corner at the origin: floor edge y = 0 for x in [0, 550],
#   wall edge x = 0 for y in [0, 350];
# * "holder": an L-shaped part in the pusher corner, [0, 500] x [0, 100] plus [0, 100] x
#   [100, 300]; its own interior 90-degree corner is at (100, 100);
# * "triangle": right angle at (100, 100), legs along the holder's two inner edges to (300, 100)
#   and (100, 300), hypotenuse free;
# * masses 5 (triangle) and 9 (holder), set directly; mu_s = 0.3 for both.
# contacts: auto: holder-pusher 4 contacts (edge-edge on floor and wall), triangle-holder
# 4 contacts (edge-edge on both legs; the concave-corner rule at (100, 100) gives the same two
# normals).
name: paper Fig. 11 triangle in a corner
units: {length: units, mass: units}
gravity: 9.81
pusher:
  polygon: [[-20, -20], [550, -20], [550, 0], [0, 0], [0, 350], [-20, 350]]
parts:
  - name: holder
    polygon: [[0, 0], [500, 0], [500, 100], [100, 100], [100, 300], [0, 300]]
    mass: 9.0
    mu_support: 0.3
  - name: triangle
    polygon: [[100, 100], [300, 100], [100, 300]]
    mass: 5.0
    mu_support: 0.3
contact_mu: 0.0
contacts: auto
map:
  region: [[-1500, -1500], [1500, 1500]]
  resolution: 25
  length_scale: 235
