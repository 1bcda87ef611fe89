// SPDX-License-Identifier: Apache-2.0
#pragma once
// Closed loop of the firmware signal path and tension controller on the reel plant model, as the
// board runs it: every control period the ADC and the encoder are sampled, converted, the
// controller computes a current and the plant advances one (optionally jittered) period.
// Setpoints arrive as a 1 kHz stream (zero-order hold). Freestanding: no heap, no I/O.

#include <cmath>
#include <cstdint>

#include "cdli/plant/reel_plant.hpp"
#include "core/signal_path.hpp"
#include "core/tension_control.hpp"

namespace cdli::fwtest_loop {

struct FarEnd {
  double d_m;
  double rate_mps;
};

using SetpointFn = double (*)(double t_s);
using FarEndFn = FarEnd (*)(double t_s, double d0_m);

struct LoopConfig {
  double control_rate_Hz{5000.0};
  double setpoint_rate_Hz{1000.0};
  double cable_length_m{1.5};  // the far-end motion is around this distance
  double pretension_N{100.0};
  double duration_s{1.0};
  double record_from_s{0.0};  // error statistics from here on
  double period_jitter{0.0};  // uniform relative jitter of the control period (+/-)
  SetpointFn setpoint{nullptr};
  FarEndFn far_end{nullptr};
  fw::ControlParams control{};
  double adc_offset_N{7.0};
  std::uint64_t seed{1U};
  // Optional trace of the true tension at every control tick (from t = 0).
  float* trace_N{nullptr};
  std::uint32_t trace_len{0U};
};

struct LoopResult {
  double rms_error_N{0.0};  // true tension vs the setpoint the reel holds (the 1 kHz stream)
  double max_error_N{0.0};
  double rms_error_profile_N{0.0};  // true tension vs the continuous profile (adds the ZOH lag)
  double max_abs_current_A{0.0};
  double max_tension_N{0.0};
  bool all_finite{true};
  std::uint32_t ticks{0U};
};

inline std::uint64_t xorshift(std::uint64_t& s) {
  s ^= s >> 12U;
  s ^= s << 25U;
  s ^= s >> 27U;
  return s * 2685821657736338717ULL;
}

inline double uniform_pm1(std::uint64_t& s) {
  return static_cast<double>(xorshift(s) >> 11U) * (2.0 / 9007199254740992.0) - 1.0;
}

inline LoopResult run_loop(const LoopConfig& cfg) {
  LoopResult res{};
  plant::ReelPlantParams pp{};
  pp.adc_offset_N = cfg.adc_offset_N;
  pp.noise_seed = cfg.seed * 0x9E3779B97F4A7C15ULL + 1U;
  pp.encoder_counter_bits = 16U;
  plant::ReelPlant reel(pp);

  // Sensor zero at slack, as the self-test does it: 256 samples averaged.
  const double d0_m = cfg.far_end(0.0, cfg.cable_length_m).d_m;
  reel.reset(d0_m, 0.0);
  double zero_counts = 0.0;
  for (std::uint32_t k = 0U; k < 256U; ++k) {
    zero_counts += static_cast<double>(reel.adc_counts());
  }
  zero_counts /= 256.0;
  reel.reset(d0_m, cfg.pretension_N);

  fw::SignalParams sp{};
  sp.adc_offset_counts = static_cast<float>(zero_counts);
  sp.length_offset_m = static_cast<float>(reel.paid_out_m());
  fw::TensionSignal tension(sp);
  fw::CableLengthSensor length(sp);
  length.reset(pp.encoder_counter_bits);
  fw::VelocityEstimator velocity(sp);
  velocity.reset(sp.length_offset_m);
  fw::TensionController ctrl(cfg.control);

  std::uint64_t rng = cfg.seed | 1U;
  const double nominal_s = 1.0 / cfg.control_rate_Hz;
  const double sp_period_s = 1.0 / cfg.setpoint_rate_Hz;
  double t_s = 0.0;
  double next_sp_s = 0.0;
  double held_sp_N = cfg.pretension_N;
  double dt_meas_s = nominal_s;
  double sum2 = 0.0;
  double sum2_prof = 0.0;
  double n_rec = 0.0;
  const auto max_ticks = static_cast<std::uint32_t>(cfg.duration_s * cfg.control_rate_Hz * 1.2) + 10U;
  for (std::uint32_t tick = 0U; (tick < max_ticks) && (t_s < cfg.duration_s); ++tick) {
    if (t_s + 1e-12 >= next_sp_s) {
      held_sp_N = cfg.setpoint(next_sp_s);
      next_sp_s += sp_period_s;
    }
    const fw::TensionSignal::Sample ts = tension.update(reel.adc_counts(), static_cast<float>(dt_meas_s));
    const fw::CableLengthSensor::Sample ls = length.update(reel.encoder_count(), static_cast<float>(dt_meas_s));
    const fw::VelocityEstimator::Sample vs = velocity.update(ls.length_m, static_cast<float>(dt_meas_s));
    const float i_A = ctrl.update(static_cast<float>(held_sp_N), ts.filtered_N, vs.velocity_mps, vs.accel_mps2,
                                  static_cast<float>(dt_meas_s));
    if (!std::isfinite(i_A)) {
      res.all_finite = false;
    }
    const double abs_i = std::fabs(static_cast<double>(i_A));
    res.max_abs_current_A = (abs_i > res.max_abs_current_A) ? abs_i : res.max_abs_current_A;
    reel.set_current_command_A(static_cast<double>(i_A));

    const double true_N = reel.tension_N();
    if ((cfg.trace_N != nullptr) && (tick < cfg.trace_len)) {
      cfg.trace_N[tick] = static_cast<float>(true_N);
    }
    res.max_tension_N = (true_N > res.max_tension_N) ? true_N : res.max_tension_N;
    if (t_s >= cfg.record_from_s) {
      const double e = true_N - held_sp_N;
      const double e_prof = true_N - cfg.setpoint(t_s);
      sum2 += e * e;
      sum2_prof += e_prof * e_prof;
      n_rec += 1.0;
      const double ae = std::fabs(e);
      res.max_error_N = (ae > res.max_error_N) ? ae : res.max_error_N;
    }

    dt_meas_s = nominal_s * (1.0 + cfg.period_jitter * uniform_pm1(rng));
    const FarEnd fe = cfg.far_end(t_s, cfg.cable_length_m);
    reel.set_far_end(fe.d_m, fe.rate_mps);
    (void)reel.step(dt_meas_s);
    t_s += dt_meas_s;
    ++res.ticks;
  }
  if (n_rec > 0.0) {
    res.rms_error_N = std::sqrt(sum2 / n_rec);
    res.rms_error_profile_N = std::sqrt(sum2_prof / n_rec);
  }
  return res;
}

}  // namespace cdli::fwtest_loop
