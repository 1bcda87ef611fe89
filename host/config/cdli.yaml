# cdli machine geometry. Read once at start by cdli_mechanics (host/mechanics/geometry.hpp).
# SI units; a field's unit is in its name (_m, _deg, _N, _kg, _kgm2, _Nm, _m_s2, _rad_s2, _s), and
# a value may also carry an explicit unit, e.g. "30 N" or "150 mm", which is checked.
# Hardware values: ../shared/REFERENCE-MACHINE.md. Anchor design (cdli-design, CMA-ES) and its proof:
# docs/mechanics.md (cdli-workspace). The right platform is the left one mirrored in y.
frame:
  size_m: [6.0, 3.5, 3.0]     # x (walking), y, z; origin at the floor centre, z up
tension:
  min_N: 30                   # anti-sag
  max_N: 2000                 # reel, sensor and cable rating
reel:
  drum_radius_m: 0.030
  gear_ratio: 5.0
  gear_efficiency: 0.92
  encoder_counts_per_rev: 16384   # at the motor: about 2.3 um of cable per count
  drum_inertia_kgm2: 2.0e-3
  max_cable_speed_m_s: 3.1
  cable_EA_N: 150000
  damping_s: 2.0e-4
walker:                       # design wrench set per foot and the body for human-cable checks
  design_mass_kg: 100
  vertical_bw: 1.3            # push down
  lift_bw: 0.1               # pull up through the binding in swing
  shear_bw: 0.3
  cop_x_m: 0.13               # centre of pressure along the 0.26 m foot
  cop_y_m: 0.02              # and across it
  free_moment_Nm: 10
  leg_radius_m: 0.07
  ankle_height_m: 0.08
  hip_height_m: 0.95
  hip_height_min_m: 0.75
  hip_half_width_m: 0.09
  hip_reach_x_m: 0.35
  max_lin_acc_m_s2: [20, 10, 20]    # gait accelerations of the platform (2 g fore-aft and vertical)
  max_ang_acc_rad_s2: 100
  max_ang_vel_rad_s: 8
clearance:
  platform_gap_m: 0.05        # between the two platforms' bounding boxes
  cable_m: 0.01               # a cable's distance from what it must miss
platforms:
  - name: left
    side: left
    mass_kg: 3.0                         # plate, F/T sensor, foot binding
    inertia_cm_kgm2: [0.020, 0.045, 0.055]
    com_PF_m: [0, 0, -0.04]              # 0.04 m below the F/T origin
    ft_origin_PF_m: [0, 0, 0]            # G_PF is at the F/T origin
    ft_rpy_deg: [0, 0, 0]
    imu_PF_m: [0.03, 0, -0.035]          # near the centre of mass (seed 2.3)
    imu_rpy_deg: [0, 0, 0]
    body_PF_m: {lo: [-0.4, -0.06, -0.074], hi: [0.4, 0.06, 0]}   # plate + sensor + binding on a 0.8 m outrigger (design choice, docs/mechanics.md)
    foot_PF_m: {lo: [-0.13, -0.05, 0], hi: [0.13, 0.05, 0.08]}     # 0.26 x 0.10 x 0.08 m above the F/T origin
    workspace:
      x_m: [-1.0, 1.0]
      y_m: [-0.3, 0.3]
      z_m: [0.25, 1.25]
      tilt_deg: 15
    home: {p_m: [0.5, 0.15, 0.6], rpy_deg: [0, 0, 0]}   # the homing fixture
    cables:   # anchor: pulley exit point on the frame, G_g; attach: on the platform, G_PF
      - {anchor_m: [0.225, 1.15, 3], attach_PF_m: [0.4, 0.06, -0.072]}  # ceiling, outer side, over the plate end (x-mirror of the next)
      - {anchor_m: [-0.225, 1.15, 3], attach_PF_m: [-0.4, 0.06, -0.072]}  # its mirror in x
      - {anchor_m: [-1.077, -0.515, 0], attach_PF_m: [-0.166, -0.056, -0.074]}  # floor, inner side: pulls down and across, under the other foot
      - {anchor_m: [1.077, -0.515, 0], attach_PF_m: [0.166, -0.056, -0.074]}  # its mirror in x
      - {anchor_m: [1.875, 1.692, 0], attach_PF_m: [0.4, -0.058, -0.002]}  # floor, outer side, far fore/aft: down and out
      - {anchor_m: [-1.875, 1.692, 0], attach_PF_m: [-0.4, -0.058, -0.002]}  # its mirror in x
      - {anchor_m: [-1.502, -1.75, 2.664], attach_PF_m: [-0.375, -0.06, -0.071]}  # inner wall, high: up and across, over the other foot
      - {anchor_m: [1.502, -1.75, 2.664], attach_PF_m: [0.375, -0.06, -0.071]}  # its mirror in x
  - name: right
    side: right
    mass_kg: 3.0                         # plate, F/T sensor, foot binding
    inertia_cm_kgm2: [0.020, 0.045, 0.055]
    com_PF_m: [0, 0, -0.04]              # 0.04 m below the F/T origin
    ft_origin_PF_m: [0, 0, 0]            # G_PF is at the F/T origin
    ft_rpy_deg: [0, 0, 0]
    imu_PF_m: [0.03, 0, -0.035]          # near the centre of mass (seed 2.3)
    imu_rpy_deg: [0, 0, 0]
    body_PF_m: {lo: [-0.4, -0.06, -0.074], hi: [0.4, 0.06, 0]}   # plate + sensor + binding on a 0.8 m outrigger (design choice, docs/mechanics.md)
    foot_PF_m: {lo: [-0.13, -0.05, 0], hi: [0.13, 0.05, 0.08]}     # 0.26 x 0.10 x 0.08 m above the F/T origin
    workspace:
      x_m: [-1.0, 1.0]
      y_m: [-0.3, 0.3]
      z_m: [0.25, 1.25]
      tilt_deg: 15
    home: {p_m: [-0.5, -0.15, 0.6], rpy_deg: [0, 0, 0]}   # the homing fixture
    cables:   # anchor: pulley exit point on the frame, G_g; attach: on the platform, G_PF
      - {anchor_m: [0.225, -1.15, 3], attach_PF_m: [0.4, -0.06, -0.072]}  # ceiling, outer side, over the plate end (x-mirror of the next)
      - {anchor_m: [-0.225, -1.15, 3], attach_PF_m: [-0.4, -0.06, -0.072]}  # its mirror in x
      - {anchor_m: [-1.077, 0.515, 0], attach_PF_m: [-0.166, 0.056, -0.074]}  # floor, inner side: pulls down and across, under the other foot
      - {anchor_m: [1.077, 0.515, 0], attach_PF_m: [0.166, 0.056, -0.074]}  # its mirror in x
      - {anchor_m: [1.875, -1.692, 0], attach_PF_m: [0.4, 0.058, -0.002]}  # floor, outer side, far fore/aft: down and out
      - {anchor_m: [-1.875, -1.692, 0], attach_PF_m: [-0.4, 0.058, -0.002]}  # its mirror in x
      - {anchor_m: [-1.502, 1.75, 2.664], attach_PF_m: [-0.375, 0.06, -0.071]}  # inner wall, high: up and across, over the other foot
      - {anchor_m: [1.502, 1.75, 2.664], attach_PF_m: [0.375, 0.06, -0.071]}  # its mirror in x

