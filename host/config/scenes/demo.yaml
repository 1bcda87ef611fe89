# The walk scene of the simulator issue: the avatar starts near x = 0 and walks along +x at the
# real gait's 0.55 m/s for 60 s (~33 m). Floor, a 4-degree slope up, a plateau, the slope down,
# then at 22 m (~42 s) 3 stairs (rise 0.15 m, run 0.60 m) onto a landing that runs to the end.
# World frame, z up, SI units. Format: docs/vem.md.
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
  - {name: wood, id: 2, kind: rigid, stiffness_N_m: 8.0e4, damping_N_s_m: 400, mu_s: 0.6, mu_c: 0.5, restitution: 0.3}
objects:
  - {name: floor, kind: floor, material: concrete, height_m: 0.0}
  - {name: slope-up, kind: slope, material: concrete, start_m: [6.0, 0.0, 0.0], length_m: 4.0, rise_m: 0.28,
     width_m: 3.0, thickness_m: 0.3}
  - {name: plateau, kind: box, material: concrete, centre_m: [11.5, 0.0, 0.14], size_m: [3.0, 3.0, 0.28]}
  - {name: slope-down, kind: slope, material: concrete, start_m: [13.0, 0.0, 0.28], length_m: 4.0, rise_m: -0.28,
     width_m: 3.0, thickness_m: 0.3}
  - {name: stairs, kind: stairs, material: wood, start_m: [22.0, 0.0, 0.0], steps: 3, rise_m: 0.15, run_m: 0.60,
     width_m: 3.0, landing_m: 60.0}
