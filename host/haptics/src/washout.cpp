// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/washout.hpp"

#include <algorithm>

namespace cdli::haptics {

void Washout::reset() {
  started_ = false;
  stopping_ = false;
  belt_v_.setZero();
  walker_.setZero();
  walker_prev_.setZero();
  world_from_lab_.setIdentity();
}

WashoutOutput Washout::step(const std::array<WashoutFoot, 2>& feet, double dt) {
  WashoutOutput out;
  double load = 0.0;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < 2; ++i) {
    out.carrying[i] = feet[i].load_N > cfg_.load_min_N;
    const double w = std::max(0.0, feet[i].load_N);
    load += w;
    weighted += w * feet[i].p_G;
  }
  // The walker stands over the load-weighted mean of the feet; with no load, their midpoint.
  const Eigen::Vector2d raw = load > 1e-6 ? Eigen::Vector2d(weighted / load) : 0.5 * (feet[0].p_G + feet[1].p_G);
  if (!started_) {
    started_ = true;
    walker_ = walker_prev_ = raw;
  }
  const double a = dt / (cfg_.walker_filter_s + dt);
  walker_prev_ = walker_;
  walker_ += a * (raw - walker_);
  const Eigen::Vector2d v_walker = (walker_ - walker_prev_) / dt;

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

  bool any = false;
  for (std::size_t i = 0; i < 2; ++i) {
    out.v_cmd_G[i] = out.carrying[i] ? Eigen::Vector2d(-belt_v_) : Eigen::Vector2d::Zero();
    any = any || out.carrying[i];
  }
  // The loaded platforms moved back by belt_v dt in the lab; the world moves with them.
  if (any) world_from_lab_.translate(Vec3(belt_v_.x() * dt, belt_v_.y() * dt, 0.0));
  out.belt_v_G = belt_v_;
  out.walker_G = walker_;
  out.world_from_lab = world_from_lab_;
  return out;
}

}  // namespace cdli::haptics
