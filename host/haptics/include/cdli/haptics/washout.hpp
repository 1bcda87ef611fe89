// SPDX-License-Identifier: Apache-2.0
#pragma once
// The washout filter (Yoon & Ryu style): the locomotion principle of a treadmill belt. The
// loaded platform carries the stance foot back toward the workspace centre at the "belt"
// velocity; the free platform follows the swinging foot under null-force control (no washout
// command). The belt velocity is driven by a variable impedance on the walker's position
// (the load-weighted mean of the two feet):
//   a_belt = k(load) (x_w - x_c) + b(load) (v_w + v_belt)   bounded by a_max, |v_belt| <= v_max
// where the stiffness and damping scale with the fraction of body weight on the platforms, so
// an unloaded walker is never pulled. The platform displacement the washout commands is
// accumulated in the lab -> virtual-world transform (seed §1.2): the stance foot stays put in
// the virtual world while its platform moves back, and the avatar walks on while the platforms
// stay in their box.
// Yaw: a walker who turns would soon leave the platforms' +-15 deg yaw range, so the belt also
// turns, about the walker, at a rate driven the same way by the walker's heading (the
// load-weighted mean yaw of the feet, low-passed):
//   dw_belt = k_yaw(load) psi_w + b_yaw(load) dpsi_w   bounded by yaw_accel_max, |w_belt| <= yaw_rate_max;
// a loaded platform then moves at -v_belt - w_belt z x (p - walker) and yaws at -w_belt, and the
// rotation accumulates into world_from_lab with the translation, so the avatar turns.
#include <array>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

struct WashoutConfig {
  Eigen::Vector2d centre_G{0.0, 0.0};
  double stiffness_1_s2{6.0};  // per unit load fraction: belt acceleration per metre of offset
  double damping_1_s{6.0};     // per unit load fraction: belt acceleration per m/s of drift
  double accel_max_m_s2{2.5};  // bounded acceleration of the loaded platform
  double speed_max_m_s{2.0};
  double load_full_N{400.0};         // normal load at which the impedance reaches its full value
  double load_min_N{30.0};           // below this the platform is free (swing)
  double walker_filter_s{0.5};       // low-pass of the walker's position estimate (gait sway)
  double yaw_stiffness_1_s2{8.0};    // per unit load fraction: belt yaw acceleration per rad
  double yaw_damping_1_s{6.0};       // per unit load fraction: per rad/s of heading drift
  double yaw_accel_max_rad_s2{4.0};  // bounded angular acceleration of the loaded platform
  double yaw_rate_max_rad_s{1.5};
};

struct WashoutFoot {
  Eigen::Vector2d p_G{Eigen::Vector2d::Zero()};  // platform (foot) position in the lab
  double load_N{0.0};                            // the foot's normal load on its platform
  double yaw_rad{0.0};                           // platform (foot) yaw in the lab, about z
};

struct WashoutOutput {
  std::array<Eigen::Vector2d, 2> v_cmd_G{};    // desired platform velocity; zero for a free foot
  std::array<double, 2> yaw_rate_cmd_rad_s{};  // desired platform yaw rate; zero for a free foot
  std::array<bool, 2> carrying{};              // the platform is loaded and carries its foot
  Eigen::Vector2d belt_v_G{Eigen::Vector2d::Zero()};
  double belt_yaw_rate_rad_s{0.0};
  Eigen::Vector2d walker_G{Eigen::Vector2d::Zero()};
  double walker_yaw_rad{0.0};  // the walker's heading in the lab (low-passed)
  Eigen::Isometry3d world_from_lab{Eigen::Isometry3d::Identity()};
};

class Washout {
 public:
  explicit Washout(const WashoutConfig& cfg = {}) : cfg_(cfg) {}
  WashoutOutput step(const std::array<WashoutFoot, 2>& feet, double dt);
  // Controlled stop (a silent VEM): the belt decelerates at a_max to rest.
  void set_stopping(bool stop) { stopping_ = stop; }
  [[nodiscard]] const Eigen::Isometry3d& world_from_lab() const { return world_from_lab_; }
  void reset();

 private:
  WashoutConfig cfg_;
  bool started_{false};
  bool stopping_{false};
  Eigen::Vector2d belt_v_{Eigen::Vector2d::Zero()};
  Eigen::Vector2d walker_{Eigen::Vector2d::Zero()};
  Eigen::Vector2d walker_prev_{Eigen::Vector2d::Zero()};
  double belt_w_{0.0};
  double walker_yaw_{0.0};
  double walker_yaw_prev_{0.0};
  Eigen::Isometry3d world_from_lab_{Eigen::Isometry3d::Identity()};
};

}  // namespace cdli::haptics
