// SPDX-License-Identifier: Apache-2.0
#pragma once
// The machine as data: frame, two platforms with 8 cables each, reels, tension limits, the
// walker's design loads and the workspace. Read once at start from YAML; a bad file is refused
// with a message that names the field.
#include <array>
#include <string>

#include "cdli/mechanics/types.hpp"

namespace cdli::mech {

struct Aabb {
  Vec3 lo{Vec3::Zero()};
  Vec3 hi{Vec3::Zero()};
};

struct PlatformModel {
  std::string name;
  std::array<Vec3, kCables> anchor;     // a_i, frame anchor (exit point of the pulley), G_g
  std::array<Vec3, kCables> attach_PF;  // b_i, attachment on the platform, G_PF
  double mass_kg{0.0};
  Mat3 inertia_cm_PF{Mat3::Zero()};   // about the centre of mass, axes of G_PF
  Vec3 com_PF{Vec3::Zero()};          // r_cm
  Vec3 ft_origin_PF{Vec3::Zero()};    // measurement origin of the F/T sensor
  Mat3 ft_rot_PF{Mat3::Identity()};   // F/T sensor axes -> G_PF
  Vec3 imu_PF{Vec3::Zero()};          // IMU position
  Mat3 imu_rot_PF{Mat3::Identity()};  // IMU axes -> G_PF
  Aabb body_PF;                       // plate, sensor, binding
  Aabb foot_PF;                       // the walker's foot on it
  Aabb ws;                            // workspace of the G_PF origin, G_g
  double ws_tilt_rad{0.0};            // roll, pitch and yaw each within +-ws_tilt_rad
  Pose home;                          // homing pose (calibration fixture)
  double side{1.0};                   // +1 left foot (y > 0 side of the body), -1 right

  // Union of body and foot: the "bounding box" of the platform for left-right clearance.
  [[nodiscard]] Aabb bounds_PF() const {
    return Aabb{body_PF.lo.cwiseMin(foot_PF.lo), body_PF.hi.cwiseMax(foot_PF.hi)};
  }
};

struct ReelModel {
  double drum_radius_m{0.0};
  double gear_ratio{0.0};  // motor turns per drum turn
  double gear_efficiency{0.0};
  double encoder_counts_per_rev{0.0};  // at the motor
  double drum_inertia_kgm2{0.0};
  double max_cable_speed_m_s{0.0};
  double cable_EA_N{0.0};
  double damping_s{0.0};  // Kelvin-Voigt c = damping_s * k

  // Cable length per encoder count.
  [[nodiscard]] double m_per_count() const {
    return 2.0 * 3.14159265358979323846 * drum_radius_m / (encoder_counts_per_rev * gear_ratio);
  }
};

// The design wrench set of one foot (REFERENCE-MACHINE.md) and the walker's body for
// human-cable interference. Forces act at the sole, in G_PF, moments about the F/T origin.
struct WalkerModel {
  double design_mass_kg{0.0};
  double vertical_bw{0.0};     // push down, in body weights
  double lift_bw{0.0};         // pull up through the binding (swing), in body weights
  double shear_bw{0.0};        // +- along x and y of G_PF
  double cop_x_m{0.0};         // centre of pressure within +-cop_x_m along the foot
  double cop_y_m{0.0};         // and +-cop_y_m across it
  double free_moment_Nm{0.0};  // +- about z
  double leg_radius_m{0.0};    // leg capsule radius
  double ankle_height_m{0.0};  // capsule starts this far above the F/T origin
  double hip_height_m{0.0};    // hip above the F/T origin of the foot, straight to bent
  double hip_height_min_m{0.0};
  double hip_half_width_m{0.0};         // hip joint lateral offset from the body's mid-plane y = 0
  double hip_reach_x_m{0.0};            // hip within +- this of the foot along x
  Vec3 max_lin_acc_m_s2{Vec3::Zero()};  // platform acceleration box of gait (per axis)
  double max_ang_acc_rad_s2{0.0};
  double max_ang_vel_rad_s{0.0};

  [[nodiscard]] double body_weight_N() const { return design_mass_kg * kGravity_m_s2; }
};

struct Machine {
  Vec3 frame_size_m{Vec3::Zero()};  // x, y, z; origin at the floor centre, z up
  double tension_min_N{0.0};
  double tension_max_N{0.0};
  ReelModel reel;
  WalkerModel walker;
  double min_platform_gap_m{0.0};         // between the two bounding boxes
  double cable_clearance_m{0.0};          // required distance of a cable from anything it must miss
  std::array<PlatformModel, 2> platform;  // [0] left, [1] right
};

// Loads and validates. Returns an empty string on success, else one message naming the field,
// e.g. "cdli.yaml: platforms[1].cables[3].anchor_m: outside the frame".
[[nodiscard]] std::string load_machine_file(const std::string& path, Machine& out);
[[nodiscard]] std::string load_machine_text(const std::string& yaml_text, Machine& out,
                                            const std::string& source_name = "config");

// The reference machine as shipped (host/config/cdli.yaml), for tests and tools.
[[nodiscard]] std::string default_config_path();

}  // namespace cdli::mech
