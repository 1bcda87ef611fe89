// SPDX-License-Identifier: Apache-2.0
#include "tension_control.hpp"

#include <cmath>
#include <cstdint>

namespace cdli::fw {

namespace {

constexpr float kTwoPi = 6.28318530718F;

float clampf(float x, float lo, float hi) {
  return (x < lo) ? lo : ((x > hi) ? hi : x);
}

bool finite_nonneg(float x) {
  return std::isfinite(x) && (x >= 0.0F);
}

}  // namespace

// Default gains, from the physics of the reference reel (no fitting to a test):
//   m   = (J_drum + G^2 J_rotor) / r^2 = (2e-3 + 25 * 2.5e-4) / 0.03^2 = 9.17 kg at the cable
//   K_F = G eta Kt / r = 5 * 0.92 * 0.9 / 0.03 = 138 N/A
//   k   = EA / L; the design cable is L = kDesignLength_m (1.5 m: anchors on a 6 x 3.5 x 3 m frame
//         reach the central workspace over 1-3 m of cable) -> k = 100 kN/m, wn^2 = k/m = 10.9e3 s^-2
//         (wn = 104 rad/s, 17 Hz, open-loop damping ratio 0.01).
// With the static feed-forward T_sp and a fixed far end, the tension obeys
//   T'' + wn^2 Kd T' + wn^2 (1 + Kp) T = wn^2 (1 + Kp) T_sp      (Kp [N/N], Kd [s], force domain)
// so a closed loop at wc with damping zeta needs Kp = (wc/wn)^2 - 1 and Kd = 2 zeta wc / wn^2.
// Proportional action alone only stiffens the lightly damped reel-mass/cable-spring resonance; the
// derivative term is what damps it. A 200 N step in 5 ms (10-90 %) needs wc >= ~2.2/5 ms = 440 rad/s
// (70 Hz). The loop delay limits wc: the zero-order hold's half period, the sample's age (up to
// half a period: the sensors are read at the tick's start, and behind a simulator a sample is as
// old as its plant step), and the 2 kHz current loop (80 us). The output is written in the tick
// that sampled it (drive_outputs), so there is no whole period of computation delay; budgeting
// one (1.5 periods, before) capped the 1 kHz Linux board at 35 Hz, and its reels let a cable that
// the platform reels in at 1 m/s go slack within the walk's first steps
// (SilLoop.TheWalkHoldsWithTheLinuxBoardsOneKilohertzReels). The phase lost at the closed-loop
// frequency of the stiffest cable (0.5 m, 1.7x wc) must stay below ~40 deg, so wc <= 0.35 /
// t_delay. At 5 kHz (t_delay 0.28 ms) and 2 kHz (0.58 ms) the 70 Hz target fits; at 1 kHz
// (1.08 ms) wc is capped at 324 rad/s (52 Hz).
// Against a MOVING far end (the platform) the reel must also be a passive port: the energy the
// attachment point puts in over a cycle must be >= 0 at every frequency, or eight reels pump a
// platform's oscillation however its own loop is tuned. The tension deviation for a far-end motion
// d is m s^2 d / (1 + Kp + Kd s + Ki / s + m s^2 / k) (force domain): the integral term turns its
// mass-like response into negative damping (m s^3 / Ki, phase -90 deg) below Ki / Kp, so the
// integral zero sits at wc / 160 (about 0.4 Hz): it still removes the static error the
// proportional gain leaves (friction / (1 + Kp), under 1 N) within a second.
// ReelOnPlant.AgainstASwayingFarEndTheTrackingReelIsPassiveAtEveryFrequency checks it on the plant.
namespace {
constexpr float kDesignLength_m = 1.5F;
constexpr float kDesignEA_N = 150.0e3F;
constexpr float kDesignBandwidth_Hz = 70.0F;
constexpr float kDesignZeta = 0.7F;
constexpr float kDelayPhaseBudget_rad = 0.35F;
constexpr float kCurrentLoopDelay_s = 1.0F / (kTwoPi * 2000.0F);
constexpr float kLoopDelay_periods = 1.0F;  // hold (1/2) + sample age (up to 1/2), see above
constexpr float kIntegralRatio = 160.0F;    // see above: passivity against a moving far end
}  // namespace

float tension_bandwidth_rad_s(float loop_rate_Hz) {
  const float rate_Hz = (std::isfinite(loop_rate_Hz) && (loop_rate_Hz > 100.0F)) ? loop_rate_Hz : 5000.0F;
  const float delay_s = kLoopDelay_periods / rate_Hz + kCurrentLoopDelay_s;
  float wc = kTwoPi * kDesignBandwidth_Hz;
  if (wc > kDelayPhaseBudget_rad / delay_s) {
    wc = kDelayPhaseBudget_rad / delay_s;
  }
  return wc;
}

ControlParams default_control_params(float loop_rate_Hz, float cable_length_m) {
  ControlParams p{};
  const float r = p.drum_radius_m;
  const float mass_kg = p.reel_inertia_kgm2 / (r * r);
  const float n_per_A = p.gear_ratio * p.gear_efficiency * p.torque_constant_NmPerA / r;
  const float length_m = (std::isfinite(cable_length_m) && (cable_length_m > 0.1F)) ? cable_length_m : kDesignLength_m;
  const float wn2 = (kDesignEA_N / length_m) / mass_kg;
  const float wc = tension_bandwidth_rad_s(loop_rate_Hz);
  float kp = wc * wc / wn2 - 1.0F;
  if (kp < 0.0F) {
    kp = 0.0F;
  }
  const float kd_s = 2.0F * kDesignZeta * wc / wn2;
  const float ki_per_s = (1.0F + kp) * wc / kIntegralRatio;
  p.kp_A_per_N = kp / n_per_A;
  p.kd_As_per_N = kd_s / n_per_A;
  p.ki_A_per_Ns = ki_per_s / n_per_A;
  return p;
}

TensionController::TensionController(const ControlParams& params) : p_(params) {
  set_params(params);
}

void TensionController::set_params(const ControlParams& params) {
  p_ = params;
  n_per_A_ = p_.gear_ratio * p_.gear_efficiency * p_.torque_constant_NmPerA / p_.drum_radius_m;
  params_ok_ = finite_nonneg(p_.kp_A_per_N) && finite_nonneg(p_.ki_A_per_Ns) && finite_nonneg(p_.kd_As_per_N) &&
               std::isfinite(p_.d_filter_cutoff_Hz) && (p_.d_filter_cutoff_Hz > 0.0F) &&
               std::isfinite(p_.d_setpoint_weight) && std::isfinite(p_.ff_static_gain) &&
               std::isfinite(p_.ff_inertia_gain) && std::isfinite(p_.ff_friction_gain) &&
               finite_nonneg(p_.max_current_A) && std::isfinite(n_per_A_) && (n_per_A_ > 0.0F) &&
               std::isfinite(p_.reel_inertia_kgm2) && std::isfinite(p_.coulomb_friction_Nm) &&
               std::isfinite(p_.viscous_friction_NmsPerRad) && std::isfinite(p_.stick_speed_band_mps) &&
               (p_.stick_speed_band_mps > 0.0F) && std::isfinite(p_.slack_threshold_N) &&
               finite_nonneg(p_.slack_takeup_speed_mps) && finite_nonneg(p_.slack_damping_Nspm) &&
               finite_nonneg(p_.slack_force_limit_N) && std::isfinite(p_.max_dt_s) && (p_.max_dt_s > 0.0F);
  reset();
}

void TensionController::set_gains(float kp_A_per_N, float ki_A_per_Ns, float kd_As_per_N) {
  if (!finite_nonneg(kp_A_per_N) || !finite_nonneg(ki_A_per_Ns) || !finite_nonneg(kd_As_per_N)) {
    return;  // keep the gains in force: a bad schedule must not disable the loop
  }
  p_.kp_A_per_N = kp_A_per_N;
  p_.ki_A_per_Ns = ki_A_per_Ns;
  p_.kd_As_per_N = kd_As_per_N;
}

void TensionController::reset() {
  integ_A_ = 0.0F;
  d_A_ = 0.0F;
  last_error_N_ = 0.0F;
  primed_ = false;
  ff_A_ = 0.0F;
  status_ = kOk;
}

float TensionController::max_current() const {
  // A NaN limit already failed params_ok_; this only guards the clamp's own arithmetic.
  return std::isfinite(p_.max_current_A) ? std::fabs(p_.max_current_A) : 0.0F;
}

float TensionController::update(float setpoint_N, float measured_N, float velocity_mps, float accel_mps2, float dt_s) {
  status_ = kOk;
  if (!params_ok_) {
    status_ = kBadParams;
    return 0.0F;
  }
  if (!std::isfinite(setpoint_N) || !std::isfinite(measured_N) || !std::isfinite(velocity_mps) ||
      !std::isfinite(accel_mps2) || !std::isfinite(dt_s)) {
    status_ = kNotFinite;
    return 0.0F;
  }
  const float i_max = max_current();
  const bool dt_ok = dt_s > 0.0F;
  if (!dt_ok) {
    status_ |= kBadPeriod;
  }
  const float h_s = dt_ok ? ((dt_s > p_.max_dt_s) ? p_.max_dt_s : dt_s) : 0.0F;

  // Feed-forward, as a reel-in force at the cable.
  const float r = p_.drum_radius_m;
  const float g_over_r = p_.gear_ratio / r;
  const float mass_kg = p_.reel_inertia_kgm2 / (r * r);
  const float ramp = clampf(velocity_mps / p_.stick_speed_band_mps, -1.0F, 1.0F);
  const float motor_radps = velocity_mps * g_over_r;
  const float friction_N = g_over_r * (p_.coulomb_friction_Nm * ramp + p_.viscous_friction_NmsPerRad * motor_radps);
  const float ff_N =
      p_.ff_static_gain * setpoint_N - p_.ff_inertia_gain * mass_kg * accel_mps2 - p_.ff_friction_gain * friction_N;
  ff_A_ = ff_N / n_per_A_;

  // Feedback.
  const float error_N = setpoint_N - measured_N;
  const float d_error_N = p_.d_setpoint_weight * setpoint_N - measured_N;
  if (!primed_) {
    last_error_N_ = d_error_N;
    primed_ = true;
  }
  if (dt_ok) {
    // Filtered derivative kd s / (1 + s tau), backward Euler with the measured period.
    const float tau_s = 1.0F / (kTwoPi * p_.d_filter_cutoff_Hz);
    d_A_ = (tau_s * d_A_ + p_.kd_As_per_N * (d_error_N - last_error_N_)) / (tau_s + h_s);
    last_error_N_ = d_error_N;
  }
  // A slack cable (measured tension below slack_threshold_N) opens the tension loop: no spring
  // between the reel and the far end, so the feedback would only accelerate the reel (9 kg at the
  // cable) until it snaps the cable taut at speed. Instead the integrator is frozen and the
  // feedback is replaced by a bounded speed servo that takes the slack up at a fixed reel-in speed,
  // which also bounds the re-tensioning spike to about v_takeup * sqrt(k m).
  const bool slack = measured_N < p_.slack_threshold_N;
  float fb_A = 0.0F;
  if (slack) {
    const float takeup_N = clampf(p_.slack_damping_Nspm * (velocity_mps + p_.slack_takeup_speed_mps),
                                  -p_.slack_force_limit_N, p_.slack_force_limit_N);
    fb_A = takeup_N / n_per_A_;
    status_ |= kSlack;
  } else {
    fb_A = p_.kp_A_per_N * error_N + integ_A_ + d_A_;
  }
  const float unclamped_A = ff_A_ + fb_A;
  float out_A = unclamped_A;
  if (!std::isfinite(out_A)) {
    // Overflowed intermediate terms (huge but finite inputs): drop the history, command nothing.
    reset();
    status_ = kNotFinite;
    return 0.0F;
  }
  if (out_A > i_max) {
    out_A = i_max;
    status_ |= kSaturated;
  } else if (out_A < -i_max) {
    out_A = -i_max;
    status_ |= kSaturated;
  }
  if (dt_ok) {
    // Anti-windup by conditional integration (clamping): while the output is clamped, the error
    // does not integrate in the clamped direction. Back-calculation was rejected: a 200 N step
    // drives the proportional and derivative terms far into the clamp for a few periods, and
    // tracking that excess winds the integrator the other way, leaving a slow tail after the step.
    const bool pushing_clamp = ((out_A >= i_max) && (error_N > 0.0F)) || ((out_A <= -i_max) && (error_N < 0.0F));
    if (!pushing_clamp && !slack) {
      const float next = integ_A_ + h_s * p_.ki_A_per_Ns * error_N;
      integ_A_ = std::isfinite(next) ? clampf(next, -i_max, i_max) : 0.0F;
    }
  }
  if (!std::isfinite(d_A_)) {
    d_A_ = 0.0F;
  }
  return out_A;
}

}  // namespace cdli::fw
