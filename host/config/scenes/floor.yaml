# A rigid floor at z = 0 and nothing else (tests, the rigid-floor figure).
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
objects:
  - {name: floor, kind: floor, material: concrete, height_m: 0.0}
