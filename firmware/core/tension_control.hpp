// SPDX-License-Identifier: Apache-2.0
#pragma once
// Cable tension control of one reel: PI(D) feedback on the tension error plus feed-forward of the
// static torque, the reel inertia and the friction; the output is the motor current command,
// always finite and within +/- max_current_A. Sign convention as the plant's: positive current
// reels cable in (raises the tension); velocity and acceleration are of the paid-out length.
//
// Control law, written as a reel-in force at the cable F and sent as i = F / K_F with
// K_F = G eta Kt / r (138 N/A on the reference machine):
//   F = T_sp                                   static torque of the setpoint
//     - m_hat a                                reel inertia (m = J / r^2) times cable accel
//     - F_fric(v)                              Coulomb (ramped near v = 0) + viscous
//     + K_F (kp e + ki \int e + kd de/dt)      feedback, e = T_sp - T_meas
// Anti-windup: conditional integration (clamping). While the output is clamped the error does not
// integrate in the clamped direction, and the integrator is itself bounded to +/- max_current_A.

#include <cstdint>

namespace cdli::fw {

struct ControlParams {
  // Feedback (current per newton of tension error). Defaults: see the derivation in
  // tension_control.cpp (kDesign*): closed-loop 70 Hz, zeta 0.7, on a 1.5 m cable.
  float kp_A_per_N{0.12125F};
  float ki_A_per_Ns{0.35322F};
  float kd_As_per_N{4.0901e-4F};  // damping of the reel-mass / cable-spring resonance
  float d_filter_cutoff_Hz{300.0F};
  float d_setpoint_weight{1.0F};  // 1: derivative of the error; 0: of the measurement only
  // Feed-forward gains (0 = off, 1 = full model). The friction and inertia terms act on the
  // encoder's speed and acceleration estimates, which lag (a 30 Hz triple pole): compensating the
  // reel's own friction and mass with a lagging estimate makes the reel feed energy into the
  // platform at 5-25 Hz (measured on the plant: -51 N s/m of equivalent damping with both at 1).
  // Off, the friction damps the platform; a quarter of the inertia keeps the reel passive
  // (+5 N s/m worst, 2-40 Hz) while halving the tension dip when the platform accelerates.
  float ff_static_gain{1.0F};
  float ff_inertia_gain{0.25F};
  float ff_friction_gain{0.0F};
  float max_current_A{16.0F};
  // Model used by the feed-forward (REFERENCE-MACHINE.md).
  float drum_radius_m{0.030F};
  float gear_ratio{5.0F};
  float gear_efficiency{0.92F};
  float torque_constant_NmPerA{0.9F};
  float reel_inertia_kgm2{2.0e-3F + 25.0F * 2.5e-4F};  // drum + G^2 rotor, at the drum
  float coulomb_friction_Nm{0.08F};                    // at the motor
  float viscous_friction_NmsPerRad{2.0e-4F};           // at the motor
  // Below this cable speed the Coulomb compensation ramps linearly to zero: the sign of a
  // near-zero speed estimate is noise, and full compensation there would drive a stick-slip
  // limit cycle. The breakaway (static) excess is left to the integrator.
  float stick_speed_band_mps{0.01F};
  // Slack cable: below this measured tension the tension loop is open (see update()); the reel
  // then takes the slack up at slack_takeup_speed_mps through a speed servo of this damping
  // (m * 50 rad/s) and force limit.
  float slack_threshold_N{5.0F};
  float slack_takeup_speed_mps{1.0F};
  float slack_damping_Nspm{460.0F};
  float slack_force_limit_N{300.0F};
  // A period longer than this (a stall) is integrated as this long.
  float max_dt_s{5.0e-3F};
};

// Gains derived from the plant physics for a loop rate (tension_control.cpp); the member
// defaults above are this at 5 kHz.
// The gains for a loop rate and a cable length (the cable's stiffness EA/L sets the reel-cable
// resonance the design is built around; 1.5 m is the design cable).
[[nodiscard]] ControlParams default_control_params(float loop_rate_Hz = 5000.0F, float cable_length_m = 1.5F);
// The tension loop's crossover (rad/s) those gains are designed for: 70 Hz where the loop's delay
// allows it, else the delay's phase budget (440 rad/s at 5 kHz and 2 kHz, 324 rad/s at 1 kHz).
// The host matches its fastest loops to it (control::match_reel_bandwidth).
[[nodiscard]] float tension_bandwidth_rad_s(float loop_rate_Hz);

class TensionController {
 public:
  static constexpr std::uint8_t kOk = 0U;
  static constexpr std::uint8_t kNotFinite = 1U << 0U;  // an input was not finite: output 0 A
  static constexpr std::uint8_t kSaturated = 1U << 1U;  // the output was clamped
  static constexpr std::uint8_t kBadPeriod = 1U << 2U;  // dt <= 0: no integration this call
  static constexpr std::uint8_t kBadParams = 1U << 3U;  // non-finite or negative params: output 0 A
  static constexpr std::uint8_t kSlack = 1U << 4U;      // measured tension below the slack threshold

  explicit TensionController(const ControlParams& params);
  // Returns the current command [A]: finite, within +/- max_current_A.
  [[nodiscard]] float update(float setpoint_N, float measured_N, float velocity_mps, float accel_mps2, float dt_s);
  // Clears the integrator and the derivative history (on arming).
  void reset();
  void set_params(const ControlParams& params);
  // New feedback gains without disturbing the loop's state (gain scheduling while running).
  void set_gains(float kp_A_per_N, float ki_A_per_Ns, float kd_As_per_N);
  [[nodiscard]] const ControlParams& params() const { return p_; }
  [[nodiscard]] std::uint8_t status() const { return status_; }
  [[nodiscard]] float integrator_A() const { return integ_A_; }
  [[nodiscard]] float feedforward_A() const { return ff_A_; }

 private:
  [[nodiscard]] float max_current() const;
  ControlParams p_;
  bool params_ok_{false};
  float n_per_A_{1.0F};
  float integ_A_{0.0F};
  float d_A_{0.0F};
  float last_error_N_{0.0F};
  bool primed_{false};
  float ff_A_{0.0F};
  std::uint8_t status_{kOk};
};

}  // namespace cdli::fw
