// SPDX-License-Identifier: Apache-2.0
#pragma once
// Sensor signal path of one reel: tension ADC counts -> newtons (calibrated, low-passed,
// validated), the wrapping encoder counter -> cable length (paid out positive), and cable
// velocity/acceleration. Every step takes the MEASURED period (the caller's clock difference),
// returns values and status bits, and allocates nothing.

#include <cstdint>

namespace cdli::fw {

struct SignalParams {
  // Tension: N = (counts - adc_offset_counts) * adc_gain_N_per_count.
  float adc_offset_counts{0.0F};
  float adc_gain_N_per_count{3000.0F / 4095.0F};
  std::uint16_t adc_max_counts{4095U};
  std::uint16_t adc_rail_margin_counts{0U};  // counts <= margin or >= max - margin: at a rail
  std::uint16_t adc_stuck_samples{100U};     // identical counts this many times in a row: stuck
  float tension_filter_cutoff_Hz{500.0F};
  // Length: m = length_offset_m + sign * counts * 2 pi r / (counts_per_rev * gear).
  float drum_radius_m{0.030F};
  float gear_ratio{5.0F};
  std::uint32_t encoder_counts_per_rev{16384U};
  std::int8_t encoder_sign{1};  // +1 when the counter counts up while paying out
  float length_offset_m{0.0F};  // the length at the homing position
  // A count step per sample above max_cable_speed_mps * dt + jump_margin_counts is not motion.
  float max_cable_speed_mps{5.0F};
  std::uint32_t jump_margin_counts{64U};
  // Velocity/acceleration observer: triple real pole at this bandwidth.
  float velocity_bandwidth_Hz{30.0F};
};

// ADC counts -> tension. Status bits (ORed) describe the sample just converted.
class TensionSignal {
 public:
  static constexpr std::uint8_t kOk = 0U;
  static constexpr std::uint8_t kRailLow = 1U << 0U;
  static constexpr std::uint8_t kRailHigh = 1U << 1U;
  static constexpr std::uint8_t kStuck = 1U << 2U;
  static constexpr std::uint8_t kNotFinite = 1U << 3U;
  static constexpr std::uint8_t kBadPeriod = 1U << 4U;  // dt not finite or <= 0: filter held

  struct Sample {
    float raw_N;       // calibrated, unfiltered
    float filtered_N;  // first-order low-pass with the measured dt
    std::uint8_t status;
    [[nodiscard]] bool valid() const { return status == kOk; }
  };

  explicit TensionSignal(const SignalParams& params) : p_(params) {}
  void reset();
  [[nodiscard]] Sample update(std::uint16_t counts, float dt_s);
  [[nodiscard]] float filtered_N() const { return filtered_N_; }
  // Calibration (offset, gain) at run time, e.g. after the sensor-zero self-test.
  void set_calibration(float offset_counts, float gain_N_per_count);

 private:
  SignalParams p_;
  float filtered_N_{0.0F};
  bool primed_{false};
  std::uint16_t last_counts_{0U};
  std::uint16_t same_count_{0U};
};

// Wrap-safe accumulation of a 16- or 32-bit hardware counter into int64 counts.
class EncoderUnwrap {
 public:
  // The first update() after reset() latches the counter as the origin (zero).
  void reset(std::uint8_t counter_bits);
  // Returns the signed count step since the previous call (0 on the first one).
  [[nodiscard]] std::int64_t update(std::uint32_t raw);
  [[nodiscard]] std::int64_t counts() const { return total_; }
  [[nodiscard]] std::uint8_t counter_bits() const { return bits_; }

 private:
  std::int64_t total_{0};
  std::uint32_t last_{0U};
  std::uint8_t bits_{16U};
  bool primed_{false};
};

// Encoder counter -> cable length, with the jump detector.
class CableLengthSensor {
 public:
  static constexpr std::uint8_t kOk = 0U;
  static constexpr std::uint8_t kJump = 1U << 0U;
  static constexpr std::uint8_t kBadBits = 1U << 1U;  // counter width not 16 or 32

  struct Sample {
    float length_m;
    std::int64_t counts;
    std::int64_t delta_counts;
    std::uint8_t status;
  };

  explicit CableLengthSensor(const SignalParams& params);
  void reset(std::uint8_t counter_bits);
  [[nodiscard]] Sample update(std::uint32_t raw, float dt_s);
  [[nodiscard]] float length_from_counts(std::int64_t counts) const;
  [[nodiscard]] float metres_per_count() const { return m_per_count_; }

 private:
  SignalParams p_;
  EncoderUnwrap unwrap_{};
  float m_per_count_;
  bool bits_ok_{true};
};

// Cable velocity and acceleration from the length. A third-order tracking observer (triple pole
// at velocity_bandwidth_Hz) integrated with the measured dt: a jittery period changes nothing but
// the integration step, and a period from a wrapped 32-bit us clock is fine because the caller
// takes the difference in uint32_t (dt_from_clock_s). A long stall is integrated in bounded
// substeps so that the observer stays stable.
class VelocityEstimator {
 public:
  static constexpr std::uint8_t kOk = 0U;
  static constexpr std::uint8_t kBadPeriod = 1U << 0U;  // dt not finite, <= 0 or > 1 s: ignored
  static constexpr std::uint8_t kNotFinite = 1U << 1U;  // the length was not finite: ignored

  struct Sample {
    float velocity_mps;  // paid out positive
    float accel_mps2;
    std::uint8_t status;
  };

  explicit VelocityEstimator(const SignalParams& params);
  void reset(float length_m);
  [[nodiscard]] Sample update(float length_m, float dt_s);
  [[nodiscard]] float velocity_mps() const { return v_; }
  [[nodiscard]] float accel_mps2() const { return a_; }

  // Seconds between two readings of a wrapping 32-bit microsecond clock.
  [[nodiscard]] static float dt_from_clock_s(std::uint32_t now_us, std::uint32_t prev_us) {
    return static_cast<float>(now_us - prev_us) * 1.0e-6F;
  }

 private:
  float omega_;
  float last_m_{0.0F};
  float e_{0.0F};
  float h_last_s_{0.0F};
  float v_{0.0F};
  float a_{0.0F};
  bool primed_{false};
};

}  // namespace cdli::fw
