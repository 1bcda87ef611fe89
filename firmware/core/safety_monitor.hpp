// SPDX-License-Identifier: Apache-2.0
#pragma once
// Limits of one reel, each filtered against glitches (a condition must hold for its debounce
// time) and latched as a fault bit. The first fault and its reason are kept for telemetry.
// Clearing needs every latched cause to be gone.

#include <cstdint>

#include "cdli/protocol/protocol.hpp"

namespace cdli::fw {

struct SafetyParams {
  float tension_min_N{30.0F};    // tau_min (REFERENCE-MACHINE)
  float tension_max_N{2000.0F};  // tau_max
  float tension_low_margin_N{20.0F};
  float tension_high_margin_N{100.0F};
  float max_current_A{16.0F};
  float current_margin_A{1.0F};
  float length_min_m{0.3F};
  float length_max_m{9.0F};
  float max_speed_mps{3.1F};  // 5000 rpm through the gearbox and drum
  float max_accel_mps2{200.0F};
  // A cut cable: the tension falls below cut_fraction of what the cable held a moment ago
  // (a peak that decays with cut_ref_decay_s) and of the command, while the command is at
  // least cut_min_command_N. Comparing with the recent peak, not the command alone, keeps a
  // commanded step up (tension still rising) from looking like a cut.
  float cut_fraction{0.25F};
  float cut_min_command_N{150.0F};
  float cut_ref_decay_s{0.020F};
  float max_temperature_C{85.0F};
  float bus_voltage_min_V{200.0F};
  float bus_voltage_max_V{380.0F};
  // Tension against current: the static relation tau = Kt i G eta / r must hold within this.
  float tension_current_tol_N{400.0F};
  float tension_current_tol_frac{0.5F};
  float torque_constant_NmpA{0.9F};
  float gear_ratio{5.0F};
  float gear_efficiency{0.92F};
  float drum_radius_m{0.030F};
  // Debounce times; converted to control ticks at init.
  float debounce_fast_s{0.001F};     // sensor, current, length, speed, driver pin
  float debounce_cut_s{0.002F};      // cable cut: detection bound = this + one filter lag
  float debounce_tension_s{0.020F};  // tension low / high
  float debounce_slow_s{0.100F};     // temperature, tension/current consistency
  float settle_s{0.200F};            // after arming, before tension-low is supervised
};

struct SafetyInputs {
  bool energised{false};     // the reel drives current (PRETENSION or ACTIVE)
  bool tension_valid{true};  // the signal path's verdict on the raw reading
  float tension_N{0.0F};     // filtered
  float command_N{0.0F};     // the tension the controller is asked to hold
  float current_cmd_A{0.0F};
  float current_meas_A{0.0F};
  float length_m{1.0F};
  bool length_known{true};  // false until homed: a relative encoder's length means nothing before
  float velocity_mps{0.0F};
  float accel_mps2{0.0F};
  float temperature_C{25.0F};
  float bus_voltage_V{320.0F};
  bool driver_fault{false};
  bool encoder_ok{true};
  bool encoder_jump{false};
  bool estop_input{false};
};

// Detail codes of the first fault (ReelTelemetry.fault_reason).
enum class FaultReason : std::uint8_t {
  kNone = 0U,
  kBelowMin,
  kAboveMax,
  kSensorInvalid,
  kCurrent,
  kLength,
  kCollapse,
  kOverSpeed,
  kOverAccel,
  kInconsistent,
  kTemperature,
  kVoltage,
  kDriverPin,
  kEncoderBroken,
  kEncoderJump,
  kEStopInput,
  kEStopBroadcast,
  kSetpointTimeout,
  kPeriodRun,
  kOverrun,
  kSelfTest,
  kConfig,
};

class SafetyMonitor {
 public:
  SafetyMonitor() = default;
  // Sets limits and converts debounce times with the board's control period.
  void configure(const SafetyParams& p, float control_period_s);

  // Evaluates every limit once (one control tick); returns the bits that latched this tick.
  std::uint16_t update(const SafetyInputs& in);
  // Faults detected elsewhere (watchdogs, self-test, config, the CAN e-stop).
  void latch(std::uint16_t bit, FaultReason reason);

  [[nodiscard]] std::uint16_t active() const { return active_; }
  [[nodiscard]] std::uint16_t first_fault() const { return first_fault_; }
  [[nodiscard]] FaultReason first_reason() const { return first_reason_; }
  // The raw conditions of the last update (no debounce): what a clear must find gone.
  [[nodiscard]] std::uint16_t conditions() const { return conditions_; }
  // Clears every latched bit, but only when none of their causes persists (`external_causes`:
  // bits the caller knows still hold, e.g. an invalid config). Returns whether it cleared.
  bool clear(std::uint16_t external_causes);

 private:
  struct Debounce {
    std::uint16_t need{1U};
    std::uint16_t count{0U};
    // Counts consecutive ticks of `cond`; true once it held `need` ticks.
    bool step(bool cond) {
      count = cond ? static_cast<std::uint16_t>((count < 0xFFFFU) ? (count + 1U) : count) : 0U;
      return count >= need;
    }
  };
  void trip(std::uint16_t bit, FaultReason reason);

  SafetyParams p_{};
  std::uint16_t settle_ticks_{0U};
  float ref_decay_{0.99F};  // per tick
  float taut_ref_N_{0.0F};  // the decaying recent peak of the measured tension
  std::uint16_t energised_ticks_{0U};
  Debounce low_{}, high_{}, sensor_{}, current_{}, length_{}, cut_{}, speed_{}, accel_{}, consistency_{}, temp_{},
      voltage_{}, driver_{};
  std::uint16_t active_{0U};
  std::uint16_t conditions_{0U};
  std::uint16_t first_fault_{0U};
  FaultReason first_reason_{FaultReason::kNone};
};

}  // namespace cdli::fw
