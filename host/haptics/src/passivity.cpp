// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/passivity.hpp"

#include <algorithm>

namespace cdli::haptics {

double PassivityDof::impedance(double f, double v, double dt) {
  energy_ += -f * v * dt;
  alpha_ = 0.0;
  const double v2 = v * v;
  if (energy_ < 0.0 && v2 > cfg_.v2_floor) {
    alpha_ = std::min(-energy_ / (dt * v2), cfg_.alpha_max);
    f -= alpha_ * v;
    energy_ += alpha_ * v2 * dt;
  }
  return f;
}

double PassivityDof::admittance(double f_h, double v, double dt) {
  // Energy the admittance absorbs from the user.
  energy_ += f_h * v * dt;
  beta_ = 0.0;
  const double f2 = f_h * f_h;
  if (energy_ < 0.0 && f2 > cfg_.f2_floor) {
    beta_ = std::min(-energy_ / (dt * f2), cfg_.beta_max);
    v += beta_ * f_h;
    energy_ += beta_ * f2 * dt;
  }
  return v;
}

Passivity6::Passivity6(PassivityConfig cfg)
    : d_{PassivityDof(cfg), PassivityDof(cfg), PassivityDof(cfg),
         PassivityDof(cfg), PassivityDof(cfg), PassivityDof(cfg)} {}

Wrench Passivity6::impedance(const Wrench& h_o, const Vec6& twist, const std::array<bool, 6>& active, double dt) {
  Wrench out = h_o;
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (active[k]) out(i) = d_[k].impedance(h_o(i), twist(i), dt);
  }
  return out;
}

void Passivity6::reset() {
  for (auto& d : d_) d.reset();
}

}  // namespace cdli::haptics
