// SPDX-License-Identifier: Apache-2.0
#include "cdli/plant/reel_plant.hpp"

#include <cmath>
#include <cstdint>

namespace cdli::plant {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr std::uint32_t kMaxSubsteps = 200000U;  // bounds step(): 1 s at 5 us

double sign_of(double x) {
  return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0);
}

}  // namespace

ReelPlant::ReelPlant(const ReelPlantParams& params)
    : p_(params),
      mass_kg_((params.drum_inertia_kgm2 + params.gear_ratio * params.gear_ratio * params.rotor_inertia_kgm2) /
               (params.drum_radius_m * params.drum_radius_m)),
      force_per_A_(params.gear_ratio * params.gear_efficiency * params.torque_constant_NmPerA / params.drum_radius_m),
      force_per_Nm_(params.gear_ratio / params.drum_radius_m),
      motor_radps_per_mps_(params.gear_ratio / params.drum_radius_m),
      temperature_C_(params.ambient_temperature_C),
      bus_voltage_V_(params.bus_voltage_V),
      rng_((params.noise_seed == 0U) ? 0x2545F4914F6CDD1DULL : params.noise_seed) {
  reset(1.0, 0.0);
}

void ReelPlant::reset(double far_end_m, double tension_N) {
  const double t_N = (tension_N > 0.0) ? tension_N : 0.0;
  far_end_m_ = far_end_m;
  far_end_rate_mps_ = 0.0;
  // T = EA (d - x) / x  =>  x = EA d / (EA + T).
  x_m_ = p_.cable_EA_N * far_end_m / (p_.cable_EA_N + t_N);
  v_mps_ = 0.0;
  home_m_ = x_m_;
  current_cmd_A_ = t_N / force_per_A_;
  current_A_ = current_cmd_A_;
  tension_N_ = cable_tension(x_m_, 0.0, far_end_m_, 0.0);
  stuck_ = true;
  cut_ = false;
  adc_frozen_ = false;
  rail_ = AdcRail::kNone;
  encoder_jump_counts_ = 0;
  temperature_C_ = p_.ambient_temperature_C;
  bus_voltage_V_ = p_.bus_voltage_V;
}

void ReelPlant::set_current_command_A(double current_A) {
  // The driver limits its own reference; a non-finite command is refused (held at zero).
  if (!std::isfinite(current_A)) {
    current_cmd_A_ = 0.0;
    return;
  }
  const double lim = p_.peak_current_A;
  current_cmd_A_ = (current_A > lim) ? lim : ((current_A < -lim) ? -lim : current_A);
}

void ReelPlant::set_far_end(double distance_m, double rate_mps) {
  if (std::isfinite(distance_m) && std::isfinite(rate_mps)) {
    far_end_m_ = distance_m;
    far_end_rate_mps_ = rate_mps;
  }
}

double ReelPlant::cable_tension(double x_m, double v_mps, double d_m, double d_rate_mps) const {
  if (cut_) {
    return 0.0;
  }
  const double stretch_m = d_m - x_m;
  if (stretch_m <= 0.0) {
    return 0.0;
  }
  const double free_m = (x_m > p_.min_free_length_m) ? x_m : p_.min_free_length_m;
  const double k_Npm = p_.cable_EA_N / free_m;
  const double t_N = k_Npm * stretch_m + p_.cable_damping_s * k_Npm * (d_rate_mps - v_mps);
  return (t_N > 0.0) ? t_N : 0.0;
}

// Integrator choice. The reel reduced to the cable is a mass m = 9.17 kg (the rotor, reflected
// by G^2 = 25, dominates the drum) on a spring k = EA/x. At the stiffest cable of the reference
// machine, k = 150e3 / 0.5 m = 300 kN/m, omega = sqrt(k/m) = 181 rad/s (29 Hz); even at the
// 0.05 m floor of min_free_length_m, omega = 572 rad/s. The Kelvin-Voigt damping adds
// c/m = 2e-4 omega^2 <= 65 1/s and the reflected viscous friction 0.6 1/s: both tiny next to
// omega. Semi-implicit (symplectic) Euler is stable for omega h < 2, i.e. h < 3.5 ms at 572 rad/s,
// and it does not drift in energy (the energy error stays bounded, ~omega h / 2 relative). The
// step is set far below that, 10 us, for accuracy rather than stability: phase error
// (omega h)^2 / 24 < 2e-6 per radian, the stick/slip switching of the Karnopp friction is
// resolved to 10 us, and the far-end motion is sampled finely. The current loop (first order,
// tau = 80 us) is integrated exactly (zero-order hold of the command), so it sets no limit.
bool ReelPlant::step(double dt_s, double* mean_tension_N) {
  if (!std::isfinite(dt_s) || (dt_s <= 0.0) || (dt_s > 1.0)) {
    return false;
  }
  double n_d = std::ceil(dt_s / p_.max_substep_s);
  if (n_d < 1.0) {
    n_d = 1.0;
  }
  if (n_d > static_cast<double>(kMaxSubsteps)) {
    n_d = static_cast<double>(kMaxSubsteps);
  }
  const auto n = static_cast<std::uint32_t>(n_d);
  const double h_s = dt_s / n_d;
  if (h_s != cached_h_s_) {
    cached_h_s_ = h_s;
    cached_alpha_ = 1.0 - std::exp(-kTwoPi * p_.current_loop_bandwidth_Hz * h_s);
  }
  double sum_N = 0.0;
  for (std::uint32_t k = 0U; k < n; ++k) {
    // From the second substep on, the tension at its start is the one the last one ended with
    // (same state, same far end): it is not computed twice.
    substep(h_s, cached_alpha_, k > 0U);
    sum_N += tension_N_;
  }
  if (mean_tension_N != nullptr) {
    *mean_tension_N = sum_N / n_d;
  }
  if (dt_s != cached_dt_s_) {
    cached_dt_s_ = dt_s;
    cached_thermal_ = 1.0 - std::exp(-dt_s / p_.thermal_time_constant_s);
  }
  const double target_C = p_.ambient_temperature_C + p_.thermal_rise_CPerA2 * current_A_ * current_A_;
  temperature_C_ += (target_C - temperature_C_) * cached_thermal_;
  return true;
}

void ReelPlant::substep(double h_s, double current_alpha, bool tension_current) {
  current_A_ += (current_cmd_A_ - current_A_) * current_alpha;

  const double t_N = tension_current ? tension_N_ : cable_tension(x_m_, v_mps_, far_end_m_, far_end_rate_mps_);
  const double omega_m = v_mps_ * motor_radps_per_mps_;
  // Everything but the Coulomb/static part, as a force on the cable (paid out positive).
  const double applied_N = t_N - force_per_A_ * current_A_ - force_per_Nm_ * p_.viscous_friction_NmsPerRad * omega_m;
  const double coulomb_N = force_per_Nm_ * p_.coulomb_friction_Nm;
  const double static_N = force_per_Nm_ * p_.static_friction_Nm;

  double v_next = 0.0;
  if (brake_engaged_) {
    // The spring brake holds the drum: no motion, whatever the current and the tension.
    stuck_ = true;
  } else if (stuck_) {
    // Karnopp: the shaft stays stuck while the applied force is inside the static band; at
    // breakaway the friction drops to the Coulomb level (static > Coulomb gives the slip).
    if (std::fabs(applied_N) > static_N) {
      stuck_ = false;
      v_next = h_s * (applied_N - coulomb_N * sign_of(applied_N)) / mass_kg_;
    }
  } else {
    const double dir = (v_mps_ != 0.0) ? sign_of(v_mps_) : sign_of(applied_N);
    v_next = v_mps_ + h_s * (applied_N - coulomb_N * dir) / mass_kg_;
    const bool reversed = (v_next * v_mps_) <= 0.0;
    const bool slow = std::fabs(v_next * motor_radps_per_mps_) < p_.stick_speed_radps;
    if ((reversed || slow) && (std::fabs(applied_N) <= static_N)) {
      v_next = 0.0;
      stuck_ = true;
    } else if (reversed && (coulomb_N > 0.0) && (std::fabs(applied_N) <= coulomb_N)) {
      v_next = 0.0;  // friction alone cannot reverse the motion
    }
  }
  v_mps_ = v_next;
  x_m_ += h_s * v_mps_;
  far_end_m_ += h_s * far_end_rate_mps_;
  tension_N_ = cable_tension(x_m_, v_mps_, far_end_m_, far_end_rate_mps_);
}

double ReelPlant::mechanical_energy_J() const {
  double e_J = 0.5 * mass_kg_ * v_mps_ * v_mps_;
  const double d = far_end_m_;
  if (!cut_ && (x_m_ > 0.0) && (x_m_ < d)) {
    // V(x) with dV/dx = -T = -EA (d - x) / x, zero at x = d.
    e_J += p_.cable_EA_N * ((x_m_ - d) - d * std::log(x_m_ / d));
  }
  return e_J;
}

void ReelPlant::freeze_adc(bool on) {
  if (on && !adc_frozen_) {
    last_adc_ = adc_counts();
  }
  adc_frozen_ = on;
}

std::uint16_t ReelPlant::adc_counts() {
  if (rail_ == AdcRail::kLow) {
    return 0U;
  }
  if (rail_ == AdcRail::kHigh) {
    return p_.adc_max_counts;
  }
  if (adc_frozen_) {
    return last_adc_;
  }
  const double max_c = static_cast<double>(p_.adc_max_counts);
  const double gain_N = p_.adc_full_scale_N / max_c;
  const double reading_N = tension_N_ + p_.adc_offset_N + p_.adc_noise_rms_N * gaussian();
  double c = std::floor(reading_N / gain_N + 0.5);
  c = (c < 0.0) ? 0.0 : ((c > max_c) ? max_c : c);
  last_adc_ = static_cast<std::uint16_t>(c);
  return last_adc_;
}

std::uint32_t ReelPlant::encoder_count() const {
  const double counts_per_m =
      p_.gear_ratio * static_cast<double>(p_.encoder_counts_per_rev) / (kTwoPi * p_.drum_radius_m);
  const auto moved = static_cast<std::int64_t>(std::floor((x_m_ - home_m_) * counts_per_m + 0.5));
  const std::int64_t total = static_cast<std::int64_t>(p_.encoder_sign) * moved +
                             static_cast<std::int64_t>(p_.encoder_initial_count) + encoder_jump_counts_;
  const std::uint64_t mask =
      (p_.encoder_counter_bits >= 32U) ? 0xFFFFFFFFULL : ((1ULL << p_.encoder_counter_bits) - 1ULL);
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(total) & mask);
}

std::uint64_t ReelPlant::next_random() {
  // xorshift64* (Vigna): deterministic per seed, no global state.
  rng_ ^= rng_ >> 12U;
  rng_ ^= rng_ << 25U;
  rng_ ^= rng_ >> 27U;
  return rng_ * 2685821657736338717ULL;
}

double ReelPlant::gaussian() {
  // Box-Muller on two 53-bit uniforms in (0, 1].
  const double u1 = (static_cast<double>(next_random() >> 11U) + 1.0) * (1.0 / 9007199254740992.0);
  const double u2 = static_cast<double>(next_random() >> 11U) * (1.0 / 9007199254740992.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
}

}  // namespace cdli::plant
