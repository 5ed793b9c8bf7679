# The two-part experiment of Section VII (Fig. 13), analysed with frictionless contacts.
#
# The paper gives: 2.5 cm thick plexiglass parts, 8 x 4 cm and 12 x 8 cm, resting against a
# stationary right-angle pusher on a turntable; analysis with frictionless contacts (the real
# contact friction was about 0.2).
# Chosen here (the arrangement is not given in the text):
# * units cm and kg; a right-angle pusher with its inside corner at the origin: floor edge y = 0
#   for x in [0, 16], wall edge x = 0 for y in [0, 15] (1 cm thick);
# * "large" 12 x 8 cm lies in the corner, [0, 12] x [0, 8];
# * "small" 8 x 4 cm lies on top of it against the wall, [0, 8] x [8, 12];
# * masses from plexiglass density 1.19 g/cm^3: 8 x 4 x 2.5 cm -> 0.0952 kg, 12 x 8 x 2.5 cm
#   -> 0.2856 kg; support friction 0.3 for both (not given; with frictionless contacts and equal
#   mu_s the labels do not depend on it).
# contacts: auto gives 8 point contacts (large-floor, large-wall, small-wall, small-large).
name: Section VII experiment (plexiglass parts, right-angle pusher)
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
contact_mu: 0.0
contacts: auto
map:
  region: [[-40, -40], [40, 40]]
  resolution: 1
  length_scale: 15
