// SPDX-License-Identifier: Apache-2.0
#pragma once
// Time-domain passivity observer and controller (Hannaford & Ryu 2002), one per DOF. The port
// is the virtual environment plus controller seen from the platform: f is the force (or moment)
// the controller commands on the platform along the DOF, v the platform's velocity. The
// observer integrates the energy the port has absorbed, E = sum(-f v dT), each period's force
// against the trapezoidal displacement it acted over; a passive port keeps
// E >= 0. When E < 0 the controller dissipates exactly the excess:
//   impedance causality (v in, f out): a variable damper, f' = f - alpha v,
//     alpha = -E / (dT v^2), capped at alpha_max, with v^2 floored;
//   admittance causality (f in, v out): a series element, v' = v + beta f_h,
//     beta = -E / (dT f_h^2), capped at beta_max, with f^2 floored,
// where f_h is the user's force on the platform (what the admittance consumes).
// The series element keeps the port passive only where the corrected velocity reaches the port
// within the period. On the platform the admittance's velocity becomes motion through the
// position loop and the cables, a few ms late, and that lag is what makes a stiffening leg
// active (seed Table 1). A series term acts through the same lag and raises the loop gain, so it
// cannot remove that energy. Behind a lagging follower the PC is therefore a variable damper
// inside the admittance model (admittance_damping): alpha = -E / (dT v_model^2) on the model's
// own velocity, integrated implicitly. It lowers the admittance until the loop (leg stiffness k,
// lag T) is stable, k T / (B + alpha) < pi / 2, so the cap alpha_max sets the stiffest leg it can
// hold: k < pi alpha_max / (2 T) (630 kN/m at 2000 N·s/m and 5 ms).
#include <array>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

struct PassivityConfig {
  double alpha_max{2000.0};      // N·s/m: the damping cap (Passivity6: the forces')
  double alpha_max_rot{2000.0};  // N·m·s/rad: Passivity6's cap on the moments
  double beta_max{0.05};         // m/(N·s): the series cap
  double v2_floor{1e-6};         // (m/s)^2: below, no damping is injected (noise)
  double f2_floor{1e-2};         // N^2
};

class PassivityDof {
 public:
  explicit PassivityDof(PassivityConfig cfg = {}) : cfg_(cfg) {}
  // Impedance causality: returns the corrected force.
  double impedance(double f, double v, double dt);
  // Admittance causality: f_h the user's force, v_cmd the admittance's velocity command, v_meas
  // the platform's measured velocity (the energy is observed on what the user really got, so a
  // lag between command and motion is inside the observed port); returns the corrected command.
  double admittance(double f_h, double v_cmd, double v_meas, double dt);
  // Admittance causality behind a lagging follower: the observed port is (f_h, v_meas), the
  // user's force against the motion the user really got (v_meas: the platform's mean velocity
  // over the last period, i.e. its displacement over dT); returns the damping (>= 0, capped at
  // alpha_max) the admittance model adds to its own this period (see Admittance1).
  double admittance_damping(double f_h, double v_model, double v_meas, double dt);
  [[nodiscard]] double energy() const { return energy_; }
  [[nodiscard]] double last_alpha() const { return alpha_; }
  [[nodiscard]] double last_beta() const { return beta_; }
  void reset() {
    energy_ = alpha_ = beta_ = f_prev_ = v_prev_ = 0.0;
    primed_ = false;
  }

 private:
  PassivityConfig cfg_;
  double energy_{0.0};
  double alpha_{0.0};
  double beta_{0.0};
  double f_prev_{0.0};
  double v_prev_{0.0};
  bool primed_{false};
};

// A 1-DOF admittance display, M dv/dt + (B + alpha) v = f, integrated implicitly: a damping of
// any size (the PC's alpha included) only slows the virtual velocity, never reverses it.
struct Admittance1 {
  double mass_kg{2.0};
  double damping_N_s_m{5.0};
  double v_m_s{0.0};
  double step(double f_N, double alpha_N_s_m, double dt_s) {
    v_m_s = (v_m_s + f_N / mass_kg * dt_s) / (1.0 + (damping_N_s_m + alpha_N_s_m) / mass_kg * dt_s);
    return v_m_s;
  }
};

// Six of them for one platform; the causality per DOF follows the control class (admittance
// DOFs use the series element, the others the damper).
class Passivity6 {
 public:
  explicit Passivity6(PassivityConfig cfg = {});
  // Impedance DOFs: corrects the commanded wrench h_o against the platform twist.
  Wrench impedance(const Wrench& h_o, const Vec6& twist, const std::array<bool, 6>& active, double dt);
  [[nodiscard]] const PassivityDof& dof(int i) const { return d_[static_cast<std::size_t>(i)]; }
  void reset();

 private:
  std::array<PassivityDof, 6> d_;
};

}  // namespace cdli::haptics
