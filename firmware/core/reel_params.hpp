// SPDX-License-Identifier: Apache-2.0
#pragma once
// Every parameter of one reel, stored as one versioned block (ParamStore), and the table that
// exposes the tunable ones over CAN (ParamRequest / ParamResponse).

#include <cstddef>
#include <cstdint>

#include "core/safety_monitor.hpp"
#include "core/self_test.hpp"
#include "core/signal_path.hpp"
#include "core/tension_control.hpp"

namespace cdli::fw {

enum class SafePolicy : std::uint8_t {
  kHoldThenBrake = 0U,  // hold tau_min at limited current for safe_hold_time_s, then brake
  kBrakeAtOnce = 1U,
};

struct ReelParams {
  SignalParams signal{};
  ControlParams control{default_control_params()};
  SafetyParams safety{};
  SelfTestLimits self_test{};
  float setpoint_timeout_s{0.005F};
  float pretension_N{30.0F};  // held in PRETENSION and by the safe action (tau_min)
  float safe_policy{0.0F};    // SafePolicy as a number, so it travels as a parameter
  float safe_hold_current_A{6.0F};
  float safe_hold_time_s{2.0F};
  // The safe action ramps the tension down to tau_min at this rate: a step would overshoot
  // into a slack cable (the loop's step response overshoots by a third at 1 kHz).
  float safe_ramp_N_per_s{2000.0F};
  // 1: once homed, the feedback gains follow the cable length (its stiffness EA/L sets the
  // resonance the design rests on: fixed 1.5 m gains let a 3 m cable slack and snap at 1 kHz);
  // 0: the stored control.kp/ki/kd are used as they are.
  float gain_schedule{1.0F};
};

// Bump when ReelParams' layout changes: a stored block of another version is not loaded.
inline constexpr std::uint16_t kReelParamsVersion = 3U;

struct ParamDesc {
  std::uint16_t id;
  const char* name;
  const char* unit;
  float min;
  float max;
  float& (*ref)(ReelParams&);
};

// clang-format off
inline constexpr ParamDesc kParamTable[] = {
    {1U, "control.kp", "A/N", 0.0F, 1.0F, [](ReelParams& p) -> float& { return p.control.kp_A_per_N; }},
    {2U, "control.ki", "A/(N.s)", 0.0F, 100.0F, [](ReelParams& p) -> float& { return p.control.ki_A_per_Ns; }},
    {3U, "control.kd", "A.s/N", 0.0F, 0.1F, [](ReelParams& p) -> float& { return p.control.kd_As_per_N; }},
    {4U, "control.ff_static_gain", "", 0.0F, 1.5F, [](ReelParams& p) -> float& { return p.control.ff_static_gain; }},
    {5U, "control.ff_inertia_gain", "", 0.0F, 1.5F, [](ReelParams& p) -> float& { return p.control.ff_inertia_gain; }},
    {6U, "control.ff_friction_gain", "", 0.0F, 1.5F, [](ReelParams& p) -> float& { return p.control.ff_friction_gain; }},
    {7U, "control.max_current", "A", 0.0F, 16.0F, [](ReelParams& p) -> float& { return p.control.max_current_A; }},
    {10U, "safety.tension_min", "N", 0.0F, 500.0F, [](ReelParams& p) -> float& { return p.safety.tension_min_N; }},
    {11U, "safety.tension_max", "N", 100.0F, 2500.0F, [](ReelParams& p) -> float& { return p.safety.tension_max_N; }},
    {12U, "safety.max_current", "A", 0.0F, 16.0F, [](ReelParams& p) -> float& { return p.safety.max_current_A; }},
    {13U, "safety.length_min", "m", 0.0F, 20.0F, [](ReelParams& p) -> float& { return p.safety.length_min_m; }},
    {14U, "safety.length_max", "m", 0.0F, 20.0F, [](ReelParams& p) -> float& { return p.safety.length_max_m; }},
    {15U, "safety.max_speed", "m/s", 0.0F, 5.0F, [](ReelParams& p) -> float& { return p.safety.max_speed_mps; }},
    {16U, "safety.max_temperature", "degC", 0.0F, 120.0F, [](ReelParams& p) -> float& { return p.safety.max_temperature_C; }},
    {20U, "signal.adc_offset", "counts", -500.0F, 500.0F, [](ReelParams& p) -> float& { return p.signal.adc_offset_counts; }},
    {21U, "signal.adc_gain", "N/count", 0.1F, 2.0F, [](ReelParams& p) -> float& { return p.signal.adc_gain_N_per_count; }},
    {22U, "signal.tension_filter_cutoff", "Hz", 10.0F, 2000.0F, [](ReelParams& p) -> float& { return p.signal.tension_filter_cutoff_Hz; }},
    {30U, "watchdog.setpoint_timeout", "s", 0.002F, 0.1F, [](ReelParams& p) -> float& { return p.setpoint_timeout_s; }},
    {31U, "reel.pretension", "N", 0.0F, 200.0F, [](ReelParams& p) -> float& { return p.pretension_N; }},
    {32U, "safe.policy", "", 0.0F, 1.0F, [](ReelParams& p) -> float& { return p.safe_policy; }},
    {33U, "safe.hold_current", "A", 0.0F, 16.0F, [](ReelParams& p) -> float& { return p.safe_hold_current_A; }},
    {34U, "safe.hold_time", "s", 0.0F, 30.0F, [](ReelParams& p) -> float& { return p.safe_hold_time_s; }},
    {35U, "safe.ramp", "N/s", 100.0F, 100000.0F, [](ReelParams& p) -> float& { return p.safe_ramp_N_per_s; }},
    {36U, "control.gain_schedule", "", 0.0F, 1.0F, [](ReelParams& p) -> float& { return p.gain_schedule; }},
};
// clang-format on
inline constexpr std::size_t kParamCount = sizeof(kParamTable) / sizeof(kParamTable[0]);

[[nodiscard]] inline const ParamDesc* find_param(std::uint16_t id) {
  for (const auto& d : kParamTable) {
    if (d.id == id) {
      return &d;
    }
  }
  return nullptr;
}

}  // namespace cdli::fw
