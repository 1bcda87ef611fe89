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
// stay in their box. Planar translation (x, y); yaw washout for turning is not implemented yet.
#include <array>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

struct WashoutConfig {
  Eigen::Vector2d centre_G{0.0, 0.0};
  double stiffness_1_s2{6.0};  // per unit load fraction: belt acceleration per metre of offset
  double damping_1_s{6.0};     // per unit load fraction: belt acceleration per m/s of drift
  double accel_max_m_s2{2.5};  // bounded acceleration of the loaded platform
  double speed_max_m_s{2.0};
  double load_full_N{400.0};    // normal load at which the impedance reaches its full value
  double load_min_N{30.0};      // below this the platform is free (swing)
  double walker_filter_s{0.5};  // low-pass of the walker's position estimate (gait sway)
};

struct WashoutFoot {
  Eigen::Vector2d p_G{Eigen::Vector2d::Zero()};  // platform (foot) position in the lab
  double load_N{0.0};                            // the foot's normal load on its platform
};

struct WashoutOutput {
  std::array<Eigen::Vector2d, 2> v_cmd_G{};  // desired platform velocity; zero for a free foot
  std::array<bool, 2> carrying{};            // the platform is loaded and carries its foot
  Eigen::Vector2d belt_v_G{Eigen::Vector2d::Zero()};
  Eigen::Vector2d walker_G{Eigen::Vector2d::Zero()};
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
  Eigen::Isometry3d world_from_lab_{Eigen::Isometry3d::Identity()};
};

}  // namespace cdli::haptics
