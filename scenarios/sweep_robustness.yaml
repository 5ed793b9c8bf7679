# Robustness of a planning scenario (open_floor.yaml: the Section VII fixture on an open
# floor) over friction and mass: do the stable pushes, the control set and the planned path
# survive a frictional pusher (contact_mu 0 to 0.3) and a lighter or heavier small part
# (nominal 0.0952 kg)? Every variant is planned with the same seed and step budget, so its
# row repeats exactly (docs/sweeps.md).
name: open-floor robustness over friction and mass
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
planning:
  workspace: [[0, 0], [200, 133]]
  obstacles: []
  start: [17, 17, 0]
  goal: [150, 100, 90]
  goal_tolerance: {position: 2, angle: 5}
  speed: {linear: 7, angular: 20}
  planner: lattice
  time_limit: 10
  seed: 1
sweep:
  vary:
    - key: contact_mu
      values: [0.0, 0.15, 0.3]
    - key: parts[1].mass
      range: [0.05, 0.2, 4]
  metrics: [translation_width, sphere_coverage, turning_radius, plan_duration]
  objective: plan_duration
  plan_steps: 6000
