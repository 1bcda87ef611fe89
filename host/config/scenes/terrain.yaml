# Uneven ground: a generated height grid (5 m x 3 m, 5 cm cells, +-4 cm bumps) written as a
# triangle mesh, and a small listed one (a 3 x 3 grid with a 3 cm hump). Tests, bench_vem.
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
  - {name: turf, id: 3, kind: rigid, stiffness_N_m: 6.0e4, damping_N_s_m: 300, mu_s: 0.9, mu_c: 0.7, restitution: 0.1}
objects:
  - {name: floor, kind: floor, material: concrete, height_m: -0.1}
  - name: bumps
    kind: terrain
    material: turf
    origin_m: [-1.0, -1.5, 0.0]
    spacing_m: 0.05
    generate: {nx: 101, ny: 61, amplitude_m: 0.04, wavelength_m: 0.8}
  - name: hump
    kind: terrain
    material: turf
    origin_m: [5.0, -0.5, 0.0]
    spacing_m: 0.5
    heights_m:
      - [0.0, 0.0, 0.0]
      - [0.0, 0.03, 0.0]
      - [0.0, 0.0, 0.0]
