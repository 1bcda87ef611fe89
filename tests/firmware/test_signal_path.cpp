// SPDX-License-Identifier: Apache-2.0
// Signal path against hand-computed values: ADC -> N, counter unwrap, counts -> length, the
// validity flags, the jump detector and the velocity observer under a jittered period.
#include <cmath>
#include <cstdint>

#include "core/signal_path.hpp"
#include "fwtest.hpp"

namespace {

using cdli::fw::CableLengthSensor;
using cdli::fw::EncoderUnwrap;
using cdli::fw::SignalParams;
using cdli::fw::TensionSignal;
using cdli::fw::VelocityEstimator;

constexpr double kPi = 3.14159265358979;

}  // namespace

FWTEST(SignalPath, AdcCountsToNewtonsByHand) {
  SignalParams p{};
  p.adc_offset_counts = 14.0F;  // a +10.26 N zero error
  p.tension_filter_cutoff_Hz = 100.0F;
  TensionSignal ts(p);
  // (2062 - 14) * 3000 / 4095 = 1500.366 N
  TensionSignal::Sample s = ts.update(2062U, 2.0e-4F);
  FW_EXPECT_NEAR(s.raw_N, 1500.366, 1e-2);
  FW_EXPECT_NEAR(s.filtered_N, 1500.366, 1e-2);  // the first sample primes the filter
  FW_EXPECT(s.valid());
  // A step to 14 counts (0 N): after one 1 ms period alpha = 1e-3 / (1/(2 pi 100) + 1e-3) = 0.3858.
  s = ts.update(14U, 1.0e-3F);
  FW_EXPECT_NEAR(s.raw_N, 0.0, 1e-4);
  FW_EXPECT_NEAR(s.filtered_N, 1500.366 * (1.0 - 0.38586), 0.1);
  // The filter uses the measured dt: two half periods equal one full one to first order.
  TensionSignal a(p);
  TensionSignal b(p);
  (void)a.update(1000U, 1e-3F);
  (void)b.update(1000U, 1e-3F);
  const float one = a.update(2000U, 1.0e-4F).filtered_N;
  (void)b.update(2000U, 0.5e-4F);
  const float two = b.update(2000U, 0.5e-4F).filtered_N;
  FW_EXPECT_NEAR(one, two, 0.05 * std::fabs(static_cast<double>(one) - 1000.0 * 3000.0 / 4095.0));
  // Run-time calibration.
  ts.set_calibration(0.0F, 1.0F);
  FW_EXPECT_NEAR(ts.update(1234U, 1e-3F).raw_N, 1234.0, 1e-3);
}

FWTEST(SignalPath, AdcRailStuckAndNotFinite) {
  SignalParams p{};
  p.adc_stuck_samples = 50U;
  TensionSignal ts(p);
  FW_EXPECT((ts.update(0U, 2e-4F).status & TensionSignal::kRailLow) != 0U);
  FW_EXPECT((ts.update(4095U, 2e-4F).status & TensionSignal::kRailHigh) != 0U);
  FW_EXPECT(ts.update(2000U, 2e-4F).valid());
  // Stuck: 49 repeats are fine, the 50th identical sample is flagged; a change clears it.
  ts.reset();
  std::uint32_t first_flag = 0U;
  for (std::uint32_t k = 1U; k <= 60U; ++k) {
    const TensionSignal::Sample s = ts.update(1500U, 2e-4F);
    if ((first_flag == 0U) && ((s.status & TensionSignal::kStuck) != 0U)) {
      first_flag = k;
    }
  }
  FW_EXPECT_EQ(first_flag, 50U);
  FW_EXPECT(ts.update(1501U, 2e-4F).valid());
  // A live noisy signal around one value never trips it.
  for (std::uint32_t k = 0U; k < 1000U; ++k) {
    const auto c = static_cast<std::uint16_t>(1500U + (k * 7U) % 5U);
    FW_EXPECT((ts.update(c, 2e-4F).status & TensionSignal::kStuck) == 0U);
  }
  // A corrupt calibration gives a non-finite value: flagged, and the filter keeps its last value.
  const float held = ts.filtered_N();
  SignalParams bad = p;
  bad.adc_gain_N_per_count = std::nanf("");
  TensionSignal tb(bad);
  FW_EXPECT((tb.update(1000U, 2e-4F).status & TensionSignal::kNotFinite) != 0U);
  ts.set_calibration(0.0F, HUGE_VALF);
  const TensionSignal::Sample s = ts.update(1000U, 2e-4F);
  FW_EXPECT((s.status & TensionSignal::kNotFinite) != 0U);
  FW_EXPECT_EQ(s.filtered_N, held);
  // A NaN or non-positive period holds the filter.
  TensionSignal tp(p);
  (void)tp.update(1000U, 2e-4F);
  const TensionSignal::Sample sn = tp.update(3000U, std::nanf(""));
  FW_EXPECT((sn.status & TensionSignal::kBadPeriod) != 0U);
  FW_EXPECT_NEAR(sn.filtered_N, 1000.0 * 3000.0 / 4095.0, 1e-3);
}

FWTEST(SignalPath, Unwrap16BitForwardAndBackward) {
  EncoderUnwrap u;
  u.reset(16U);
  FW_EXPECT_EQ(u.update(65530U), 0);
  FW_EXPECT_EQ(u.update(5U), 11);  // forward through the wrap
  FW_EXPECT_EQ(u.counts(), 11);
  FW_EXPECT_EQ(u.update(65535U), -6);  // backward through it
  FW_EXPECT_EQ(u.counts(), 5);
  // Many turns forward then back, in steps of 20000 counts (< half a wrap).
  std::uint32_t raw = 65535U;
  for (std::uint32_t k = 0U; k < 100U; ++k) {
    raw = (raw + 20000U) & 0xFFFFU;
    (void)u.update(raw);
  }
  FW_EXPECT_EQ(u.counts(), 5 + 2000000);
  for (std::uint32_t k = 0U; k < 150U; ++k) {
    raw = (raw - 20000U) & 0xFFFFU;
    (void)u.update(raw | 0xABCD0000U);  // bits above the width are ignored
  }
  FW_EXPECT_EQ(u.counts(), 5 + 2000000 - 3000000);
  // 32-bit counter through its wrap, both ways.
  EncoderUnwrap w;
  w.reset(32U);
  (void)w.update(0xFFFFFFF0U);
  FW_EXPECT_EQ(w.update(0x10U), 32);
  FW_EXPECT_EQ(w.update(0xFFFFFFFFU), -17);
  FW_EXPECT_EQ(w.counts(), 15);
}

FWTEST(SignalPath, CountsToLengthAndJump) {
  SignalParams p{};
  p.length_offset_m = 1.25F;
  p.encoder_sign = -1;
  CableLengthSensor ls(p);
  ls.reset(16U);
  // One drum revolution = 5 * 16384 counts = 2 pi 0.03 m = 0.188496 m.
  FW_EXPECT_NEAR(ls.metres_per_count(), 2.0 * kPi * 0.03 / (16384.0 * 5.0), 1e-12);
  FW_EXPECT_NEAR(ls.length_from_counts(-81920), 1.25 + 0.188496, 1e-5);
  CableLengthSensor::Sample s = ls.update(100U, 2e-4F);
  FW_EXPECT_NEAR(s.length_m, 1.25, 1e-6);
  // 3 m/s for 0.2 ms is 261 counts: motion, not a jump.
  s = ls.update(100U - 261U, 2e-4F);
  FW_EXPECT_EQ(s.status, CableLengthSensor::kOk);
  FW_EXPECT_NEAR(s.length_m, 1.25 + 261.0 * 2.0 * kPi * 0.03 / 81920.0, 1e-5);
  // Bound at 5 m/s: 434.6 + 64 counts per 0.2 ms. 600 counts in one sample is a jump.
  s = ls.update(static_cast<std::uint32_t>(100 - 261 + 600) & 0xFFFFU, 2e-4F);
  FW_EXPECT((s.status & CableLengthSensor::kJump) != 0U);
  FW_EXPECT_EQ(s.delta_counts, 600);
  s = ls.update(static_cast<std::uint32_t>(100 - 261 + 600 + 400) & 0xFFFFU, 2e-4F);
  FW_EXPECT_EQ(s.status, CableLengthSensor::kOk);
  ls.reset(12U);
  FW_EXPECT((ls.update(0U, 2e-4F).status & CableLengthSensor::kBadBits) != 0U);
}

// A cable moving at 1.5 m/s peak (0.3 m sine at 0.8 Hz), sampled at 5 kHz with a +/-5 % jittered
// period through a wrapping 32-bit us clock and a 16-bit encoder: the estimate follows the truth.
FWTEST(SignalPath, VelocityWithJitteredPeriod) {
  SignalParams p{};
  CableLengthSensor ls(p);
  ls.reset(16U);
  VelocityEstimator ve(p);
  const double amp_m = 0.3;
  const double w = 1.5 / amp_m;  // rad/s: 1.5 m/s peak
  const double m_per_count = static_cast<double>(ls.metres_per_count());
  std::uint64_t rng = 0x1234567U;
  std::uint32_t clock_us = 0xFFFFFFFFU - 1500000U;  // wraps 1.5 s in
  std::uint32_t prev_us = clock_us;
  double t_s = 0.0;
  double worst_v = 0.0;
  double sum2_v = 0.0;
  double worst_a = 0.0;
  double n = 0.0;
  bool primed = false;
  for (std::uint32_t k = 0U; k < 20000U; ++k) {  // ~4 s
    rng ^= rng >> 12U;
    rng ^= rng << 25U;
    rng ^= rng >> 27U;
    const double u = static_cast<double>((rng * 2685821657736338717ULL) >> 11U) / 9007199254740992.0;
    const auto step_us = static_cast<std::uint32_t>(200.0 * (0.95 + 0.1 * u) + 0.5);
    clock_us += step_us;
    t_s += static_cast<double>(step_us) * 1e-6;
    const double x = amp_m * std::sin(w * t_s);
    const double counts = std::floor(x / m_per_count + 0.5);
    const auto raw = static_cast<std::uint32_t>(static_cast<std::int64_t>(counts) & 0xFFFF);
    const float dt_s = VelocityEstimator::dt_from_clock_s(clock_us, prev_us);
    prev_us = clock_us;
    const CableLengthSensor::Sample ls_s = ls.update(raw, dt_s);
    FW_EXPECT_EQ(ls_s.status, CableLengthSensor::kOk);
    if (!primed) {
      ve.reset(ls_s.length_m);
      primed = true;
      continue;
    }
    const VelocityEstimator::Sample vs = ve.update(ls_s.length_m, dt_s);
    FW_EXPECT_EQ(vs.status, VelocityEstimator::kOk);
    FW_EXPECT(dt_s > 1.8e-4F && dt_s < 2.2e-4F);  // also across the clock wrap
    if (t_s > 0.5) {
      const double ev = static_cast<double>(vs.velocity_mps) - amp_m * w * std::cos(w * t_s);
      const double ea = static_cast<double>(vs.accel_mps2) + amp_m * w * w * std::sin(w * t_s);
      worst_v = (std::fabs(ev) > worst_v) ? std::fabs(ev) : worst_v;
      worst_a = (std::fabs(ea) > worst_a) ? std::fabs(ea) : worst_a;
      sum2_v += ev * ev;
      n += 1.0;
    }
  }
  FW_NOTE("velocity_jitter5pct_max_error_mps", worst_v);
  FW_NOTE("velocity_jitter5pct_rms_error_mps", std::sqrt(sum2_v / n));
  FW_NOTE("accel_jitter5pct_max_error_mps2", worst_a);
  FW_EXPECT_LE(worst_v, 0.03);  // 2 % of the 1.5 m/s peak
  FW_EXPECT_LE(worst_a, 0.75);  // 10 % of the 7.5 m/s^2 peak
}

FWTEST(SignalPath, VelocityBadInputsAndStall) {
  const SignalParams p{};
  VelocityEstimator ve(p);
  ve.reset(1.0F);
  for (std::uint32_t k = 1U; k <= 1000U; ++k) {
    (void)ve.update(1.0F + 0.5F * static_cast<float>(k) * 2e-4F, 2e-4F);  // 0.5 m/s
  }
  FW_EXPECT_NEAR(ve.velocity_mps(), 0.5, 1e-3);
  FW_EXPECT((ve.update(std::nanf(""), 2e-4F).status & VelocityEstimator::kNotFinite) != 0U);
  FW_EXPECT((ve.update(1.1F, 0.0F).status & VelocityEstimator::kBadPeriod) != 0U);
  FW_EXPECT((ve.update(1.1F, -1e-3F).status & VelocityEstimator::kBadPeriod) != 0U);
  FW_EXPECT_NEAR(ve.velocity_mps(), 0.5, 1e-3);
  // A 4.6 ms stall (the Linux floor) and a 50 ms one: bounded, finite, still the right speed.
  float x = 1.1F;
  x += 0.5F * 4.6e-3F;
  VelocityEstimator::Sample s = ve.update(x, 4.6e-3F);
  FW_EXPECT(std::isfinite(s.velocity_mps));
  FW_EXPECT_NEAR(s.velocity_mps, 0.5, 0.05);
  x += 0.5F * 50e-3F;
  s = ve.update(x, 50e-3F);
  FW_EXPECT_NEAR(s.velocity_mps, 0.5, 0.05);
}
