// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/passivity.hpp"

#include <algorithm>

namespace cdli::haptics {

double PassivityDof::impedance(double f, double v, double dt) {
  // The force of the last period acted while the velocity went from v_prev to v: the energy it
  // put in is f_prev times the trapezoidal displacement. Sampling f and v at the same instant
  // instead misses the zero-order hold's own energy (Colgate's K T / 2), which is exactly what
  // makes a stiff sampled wall active.
  if (primed_) energy_ += -f_prev_ * 0.5 * (v + v_prev_) * dt;
  alpha_ = 0.0;
  const double v2 = v * v;
  if (energy_ < 0.0 && v2 > cfg_.v2_floor) {
    // Dissipate the deficit over the coming period; the observer measures it next cycle.
    alpha_ = std::min(-energy_ / (dt * v2), cfg_.alpha_max);
    f -= alpha_ * v;
  }
  primed_ = true;
  f_prev_ = f;
  v_prev_ = v;
  return f;
}

double PassivityDof::admittance(double f_h, double v_cmd, double v_meas, double dt) {
  // Energy the admittance absorbs from the user over the last period.
  if (primed_) energy_ += 0.5 * (f_h + f_prev_) * 0.5 * (v_meas + v_prev_) * dt;
  double v = v_cmd;
  beta_ = 0.0;
  const double f2 = f_h * f_h;
  if (energy_ < 0.0 && f2 > cfg_.f2_floor) {
    beta_ = std::min(-energy_ / (dt * f2), cfg_.beta_max);
    v += beta_ * f_h;
  }
  primed_ = true;
  f_prev_ = f_h;
  v_prev_ = v_meas;
  return v;
}

double PassivityDof::admittance_damping(double f_h, double v_model, double v_meas, double dt) {
  // The energy the port (model, position loop, lag) absorbed over the last period: v_meas is the
  // platform's mean velocity over it (the pose difference over dT, as the DKP delivers it), and
  // the user's force is continuous, hence its trapezoid.
  if (primed_) energy_ += 0.5 * (f_h + f_prev_) * v_meas * dt;
  alpha_ = 0.0;
  const double v2 = v_model * v_model;
  if (energy_ < 0.0) alpha_ = std::min(-energy_ / (dt * std::max(v2, cfg_.v2_floor)), cfg_.alpha_max);
  primed_ = true;
  f_prev_ = f_h;
  v_prev_ = v_meas;
  return alpha_;
}

namespace {
PassivityConfig rotational(PassivityConfig c) {
  c.alpha_max = c.alpha_max_rot;
  return c;
}
}  // namespace

Passivity6::Passivity6(PassivityConfig cfg)
    : d_{PassivityDof(cfg),
         PassivityDof(cfg),
         PassivityDof(cfg),
         PassivityDof(rotational(cfg)),
         PassivityDof(rotational(cfg)),
         PassivityDof(rotational(cfg))} {}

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
