// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/washout.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cdli::haptics {

void Washout::reset() {
  started_ = false;
  stopping_ = false;
  belt_v_.setZero();
  walker_.setZero();
  walker_prev_.setZero();
  belt_w_ = walker_yaw_ = walker_yaw_prev_ = 0.0;
  world_from_lab_.setIdentity();
}

WashoutOutput Washout::step(const std::array<WashoutFoot, 2>& feet, double dt) {
  WashoutOutput out;
  double load = 0.0;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  Eigen::Vector2d heading = Eigen::Vector2d::Zero();  // load-weighted mean of the feet's yaw
  for (std::size_t i = 0; i < 2; ++i) {
    out.carrying[i] = feet[i].load_N > cfg_.load_min_N;
    const double w = std::max(0.0, feet[i].load_N);
    load += w;
    weighted += w * feet[i].p_G;
  }
  for (std::size_t i = 0; i < 2; ++i) {
    const double w = load > 1e-6 ? std::max(0.0, feet[i].load_N) : 1.0;
    heading += w * Eigen::Vector2d(std::cos(feet[i].yaw_rad), std::sin(feet[i].yaw_rad));
  }
  const double raw_yaw = heading.norm() > 1e-9 ? std::atan2(heading.y(), heading.x()) : 0.0;
  // The walker stands over the load-weighted mean of the feet; with no load, their midpoint.
  const Eigen::Vector2d raw = load > 1e-6 ? Eigen::Vector2d(weighted / load) : 0.5 * (feet[0].p_G + feet[1].p_G);
  if (!started_) {
    started_ = true;
    walker_ = walker_prev_ = raw;
    walker_yaw_ = walker_yaw_prev_ = raw_yaw;
  }
  const double a = dt / (cfg_.walker_filter_s + dt);
  walker_prev_ = walker_;
  walker_ += a * (raw - walker_);
  const Eigen::Vector2d v_walker = (walker_ - walker_prev_) / dt;
  walker_yaw_prev_ = walker_yaw_;
  walker_yaw_ += a * std::remainder(raw_yaw - walker_yaw_, 2.0 * std::numbers::pi);
  const double w_walker = (walker_yaw_ - walker_yaw_prev_) / dt;

  const double frac = std::clamp(load / cfg_.load_full_N, 0.0, 1.0);
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();
  if (stopping_) {
    const double sp = belt_v_.norm();
    if (sp > 0.0) acc = -belt_v_ / sp * std::min(cfg_.accel_max_m_s2, sp / dt);
  } else {
    // The walker's velocity over the ground is v_walker + belt_v: drive it and the offset to zero.
    acc = frac * (cfg_.stiffness_1_s2 * (walker_ - cfg_.centre_G) + cfg_.damping_1_s * (v_walker));
    const double an = acc.norm();
    if (an > cfg_.accel_max_m_s2) acc *= cfg_.accel_max_m_s2 / an;
  }
  belt_v_ += acc * dt;
  const double sp = belt_v_.norm();
  if (sp > cfg_.speed_max_m_s) belt_v_ *= cfg_.speed_max_m_s / sp;

  // The belt's yaw, driven like its translation, with a bounded angular acceleration.
  double dw = 0.0;
  if (stopping_) {
    dw = -std::copysign(std::min(cfg_.yaw_accel_max_rad_s2, std::abs(belt_w_) / dt), belt_w_);
  } else {
    dw = std::clamp(frac * (cfg_.yaw_stiffness_1_s2 * walker_yaw_ + cfg_.yaw_damping_1_s * w_walker),
                    -cfg_.yaw_accel_max_rad_s2, cfg_.yaw_accel_max_rad_s2);
  }
  belt_w_ = std::clamp(belt_w_ + dw * dt, -cfg_.yaw_rate_max_rad_s, cfg_.yaw_rate_max_rad_s);

  bool any = false;
  for (std::size_t i = 0; i < 2; ++i) {
    // A carried platform turns about the walker: -v_belt - w_belt z x (p - walker).
    const Eigen::Vector2d r = feet[i].p_G - walker_;
    const Eigen::Vector2d v_turn(belt_w_ * r.y(), -belt_w_ * r.x());
    out.v_cmd_G[i] = out.carrying[i] ? Eigen::Vector2d(-belt_v_ + v_turn) : Eigen::Vector2d::Zero();
    out.yaw_rate_cmd_rad_s[i] = out.carrying[i] ? -belt_w_ : 0.0;
    any = any || out.carrying[i];
  }
  if (any) {
    // The loaded platforms moved by -v_belt dt and turned by -w_belt dt about the walker c in the
    // lab; the world moves with them: a carried point p -> p' = c + R(-th)(p - c) - v dt, so
    // world_from_lab <- world_from_lab * T(c) R(th) T(v dt - c).
    const Vec3 c(walker_.x(), walker_.y(), 0.0);
    const Vec3 vdt(belt_v_.x() * dt, belt_v_.y() * dt, 0.0);
    world_from_lab_.translate(c);
    world_from_lab_.rotate(Eigen::AngleAxisd(belt_w_ * dt, Vec3::UnitZ()));
    world_from_lab_.translate(vdt - c);
  }
  out.belt_v_G = belt_v_;
  out.belt_yaw_rate_rad_s = belt_w_;
  out.walker_G = walker_;
  out.walker_yaw_rad = walker_yaw_;
  out.world_from_lab = world_from_lab_;
  return out;
}

}  // namespace cdli::haptics
