# Two 400 x 100 mm blocks stacked in +y on a flat fence with a side wall at x = 0 (the chain of
# stable_transport.examples.block_stack(2)), with DIFFERENT friction per body pair: part-part
# mu 0.2, part-pusher mu 0.5 (issue 18). Pushed by a translation at 110 degrees the pusher's wall
# moves away from the blocks; the top block is carried by the bottom one only and slides off it
# at Coulomb's rate: relative slip |cos 110 deg| - 0.2 sin 110 deg = 0.154 per unit pushed
# (docs/physics.md section 3). Label I, margin -0.151 (P at the pusher's mu 0.5 everywhere).
name: stacked pair, part-part mu 0.2, pusher mu 0.5
units: {length: mm, mass: kg}
pusher:
  polygon: [[-50, -50], [450, -50], [450, 0], [0, 0], [0, 200], [-50, 200]]
parts:
  - {name: s0, polygon: [[0, 0], [400, 0], [400, 100], [0, 100]], mass: 1.0, mu_support: 0.3}
  - {name: s1, polygon: [[0, 100], [400, 100], [400, 200], [0, 200]], mass: 1.0, mu_support: 0.3}
contacts:
  - {part: s0, other: pusher, point: [0, 0], normal: [0, 1], mu: 0.5}
  - {part: s0, other: pusher, point: [400, 0], normal: [0, 1], mu: 0.5}
  - {part: s0, other: pusher, point: [0, 0], normal: [1, 0], mu: 0.5}
  - {part: s0, other: pusher, point: [0, 100], normal: [1, 0], mu: 0.5}
  - {part: s1, other: s0, point: [0, 100], normal: [0, 1], mu: 0.2}
  - {part: s1, other: s0, point: [400, 100], normal: [0, 1], mu: 0.2}
  - {part: s1, other: pusher, point: [0, 100], normal: [1, 0], mu: 0.5}
  - {part: s1, other: pusher, point: [0, 200], normal: [1, 0], mu: 0.5}
