// SPDX-License-Identifier: Apache-2.0
#include "signal_path.hpp"

#include <cmath>
#include <cstdint>

namespace cdli::fw {

namespace {

constexpr float kTwoPi = 6.28318530718F;

bool good_period(float dt_s) {
  return std::isfinite(dt_s) && (dt_s > 0.0F) && (dt_s <= 1.0F);
}

}  // namespace

void TensionSignal::reset() {
  filtered_N_ = 0.0F;
  primed_ = false;
  last_counts_ = 0U;
  same_count_ = 0U;
}

void TensionSignal::set_calibration(float offset_counts, float gain_N_per_count) {
  p_.adc_offset_counts = offset_counts;
  p_.adc_gain_N_per_count = gain_N_per_count;
}

TensionSignal::Sample TensionSignal::update(std::uint16_t counts, float dt_s) {
  Sample s{0.0F, filtered_N_, kOk};
  if (counts <= p_.adc_rail_margin_counts) {
    s.status |= kRailLow;
  }
  const std::uint16_t high = (p_.adc_max_counts > p_.adc_rail_margin_counts)
                                 ? static_cast<std::uint16_t>(p_.adc_max_counts - p_.adc_rail_margin_counts)
                                 : 0U;
  if (counts >= high) {
    s.status |= kRailHigh;
  }
  // Stuck: the noise of a live bridge (~2 counts RMS) makes a long run of one value impossible.
  if (primed_ && (counts == last_counts_)) {
    if (same_count_ < 0xFFFFU) {
      ++same_count_;
    }
  } else {
    same_count_ = 1U;
  }
  last_counts_ = counts;
  if ((p_.adc_stuck_samples > 0U) && (same_count_ >= p_.adc_stuck_samples)) {
    s.status |= kStuck;
  }

  s.raw_N = (static_cast<float>(counts) - p_.adc_offset_counts) * p_.adc_gain_N_per_count;
  if (!std::isfinite(s.raw_N)) {
    s.status |= kNotFinite;
    return s;  // the filter keeps its last finite value
  }
  if (!primed_) {
    filtered_N_ = s.raw_N;
    primed_ = true;
  } else if (!good_period(dt_s)) {
    s.status |= kBadPeriod;
  } else {
    // Backward-Euler first order: alpha = dt / (tau + dt) is in (0, 1) for any dt > 0, so a long
    // or short period never makes the filter overshoot.
    const float tau_s = 1.0F / (kTwoPi * p_.tension_filter_cutoff_Hz);
    const float alpha = dt_s / (tau_s + dt_s);
    const float next = filtered_N_ + alpha * (s.raw_N - filtered_N_);
    if (std::isfinite(next)) {
      filtered_N_ = next;
    } else {
      s.status |= kNotFinite;
    }
  }
  s.filtered_N = filtered_N_;
  return s;
}

void EncoderUnwrap::reset(std::uint8_t counter_bits) {
  // Widths outside 2..32 would make the masks below undefined; treat them as 32.
  bits_ = ((counter_bits < 2U) || (counter_bits > 32U)) ? static_cast<std::uint8_t>(32U) : counter_bits;
  total_ = 0;
  last_ = 0U;
  primed_ = false;
}

std::int64_t EncoderUnwrap::update(std::uint32_t raw) {
  if (bits_ >= 32U) {
    if (!primed_) {
      last_ = raw;
      primed_ = true;
      return 0;
    }
    // The modular difference, read as two's complement: correct for any step below 2^31.
    const auto delta = static_cast<std::int32_t>(raw - last_);
    last_ = raw;
    total_ += delta;
    return delta;
  }
  const std::uint32_t mask = (1U << bits_) - 1U;
  const std::uint32_t value = raw & mask;
  if (!primed_) {
    last_ = value;
    primed_ = true;
    return 0;
  }
  const std::uint32_t diff = (value - last_) & mask;
  const std::uint32_t half = 1U << (bits_ - 1U);
  // Sign-extend from the counter width: steps of less than half a wrap in either direction.
  const std::int64_t delta = (diff >= half) ? (static_cast<std::int64_t>(diff) - static_cast<std::int64_t>(mask) - 1)
                                            : static_cast<std::int64_t>(diff);
  last_ = value;
  total_ += delta;
  return delta;
}

CableLengthSensor::CableLengthSensor(const SignalParams& params)
    : p_(params),
      m_per_count_(kTwoPi * params.drum_radius_m /
                   (static_cast<float>(params.encoder_counts_per_rev) * params.gear_ratio)) {
  reset(16U);
}

void CableLengthSensor::reset(std::uint8_t counter_bits) {
  bits_ok_ = (counter_bits == 16U) || (counter_bits == 32U);
  unwrap_.reset(bits_ok_ ? counter_bits : 16U);
}

float CableLengthSensor::length_from_counts(std::int64_t counts) const {
  // int64 -> float loses nothing that matters: 2^24 counts is 38 m of cable.
  const float sign = (p_.encoder_sign < 0) ? -1.0F : 1.0F;
  return p_.length_offset_m + sign * static_cast<float>(counts) * m_per_count_;
}

CableLengthSensor::Sample CableLengthSensor::update(std::uint32_t raw, float dt_s) {
  Sample s{0.0F, 0, 0, bits_ok_ ? kOk : kBadBits};
  s.delta_counts = unwrap_.update(raw);
  s.counts = unwrap_.counts();
  s.length_m = length_from_counts(s.counts);
  // The physical bound per sample: the fastest cable motion over this period, plus a margin for
  // quantization and a late sample. A bad dt falls back to the margin alone.
  const float dt_eff_s = good_period(dt_s) ? dt_s : 0.0F;
  const float bound_counts =
      p_.max_cable_speed_mps * dt_eff_s / m_per_count_ + static_cast<float>(p_.jump_margin_counts);
  const std::int64_t mag = (s.delta_counts < 0) ? -s.delta_counts : s.delta_counts;
  if (static_cast<float>(mag) > bound_counts) {
    s.status |= kJump;
  }
  return s;
}

VelocityEstimator::VelocityEstimator(const SignalParams& params) : omega_(kTwoPi * params.velocity_bandwidth_Hz) {}

void VelocityEstimator::reset(float length_m) {
  last_m_ = length_m;
  e_ = 0.0F;
  h_last_s_ = 0.0F;
  v_ = 0.0F;
  a_ = 0.0F;
  primed_ = true;
}

VelocityEstimator::Sample VelocityEstimator::update(float length_m, float dt_s) {
  Sample s{v_, a_, kOk};
  if (!std::isfinite(length_m)) {
    s.status |= kNotFinite;
    return s;
  }
  if (!primed_) {
    reset(length_m);
    return Sample{v_, a_, kOk};
  }
  if (!good_period(dt_s)) {
    s.status |= kBadPeriod;
    return s;
  }
  // Forward Euler of  x' = v + 3w r,  v' = a + 3w^2 r,  a' = w^3 r,  r = length - x.
  // Stable and accurate while w h stays below ~0.3; a longer period (a stall) is split into at
  // most 16 equal substeps. At 30 Hz, w h = 0.19 at 1 kHz. Longer still
  // and the estimate restarts from the finite difference. The state is kept as the error
  // e = x_hat - last length, small next to metres, so float resolves micrometres at any length:
  // (last - length) of two nearby floats is exact.
  const float h_max_s = 0.3F / omega_;
  float e = e_ + (last_m_ - length_m);
  if (dt_s > 16.0F * h_max_s) {
    v_ = -e / dt_s;
    a_ = 0.0F;
    e_ = 0.0F;
    h_last_s_ = 0.0F;
    last_m_ = length_m;
    return Sample{v_, a_, kOk};
  }
  std::uint32_t n = 1U;
  while ((n < 16U) && (dt_s > static_cast<float>(n) * h_max_s)) {
    ++n;
  }
  const float h_s = dt_s / static_cast<float>(n);
  // Over the substeps of a long period the measurement is interpolated linearly (constant speed
  // is the best guess in between), not held: a held jump would read as a velocity transient.
  const float dy = (length_m - last_m_) / static_cast<float>(n);
  const float w = omega_;
  float v = v_;
  float a = a_;
  // In steady motion this scheme leads the last measurement by v h (one substep of motion):
  // re-express that lead for the new substep so that a change of period is not a transient.
  e = e_ + v * (h_s - h_last_s_);
  for (std::uint32_t k = 0U; k < n; ++k) {
    e -= dy;
    const float r = -e;
    e += h_s * (v + 3.0F * w * r);
    v += h_s * (a + 3.0F * w * w * r);
    a += h_s * (w * w * w * r);
  }
  if (std::isfinite(e) && std::isfinite(v) && std::isfinite(a)) {
    e_ = e;
    v_ = v;
    a_ = a;
    last_m_ = length_m;
    h_last_s_ = h_s;
  } else {
    s.status |= kNotFinite;
    reset(length_m);
  }
  s.velocity_mps = v_;
  s.accel_mps2 = a_;
  return s;
}

}  // namespace cdli::fw
