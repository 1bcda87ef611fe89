# A rigid floor and a soft mat (5 cm of foam) under the start position: the platforms' home is at
# x 0.5 m, y +-0.15 m in the lab, the world at the start. Tests, the soft-mat figure.
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
  - {name: foam, id: 2, kind: soft, stiffness_N_m: 5000, damping_N_s_m: 60, mu_s: 0.9, mu_c: 0.7, restitution: 0.1}
objects:
  - {name: floor, kind: floor, material: concrete, height_m: 0.0}
  - {name: mat, kind: mat, material: foam, centre_m: [0.25, 0.0, 0.025], size_m: [2.5, 1.0, 0.05]}
