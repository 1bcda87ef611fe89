// SPDX-License-Identifier: Apache-2.0
#include "core/safety_monitor.hpp"

#include <cmath>

namespace cdli::fw {

namespace {
using namespace cdli::protocol;

std::uint16_t ticks(float seconds, float period_s) {
  // The small bias keeps 0.001 s / 0.0002 s at 5 ticks despite float rounding.
  const float n = std::ceil((seconds / period_s) - 0.001F);
  if (!(n >= 1.0F)) {
    return 1U;
  }
  return (n > 65535.0F) ? static_cast<std::uint16_t>(65535U) : static_cast<std::uint16_t>(n);
}

float fabs_f(float x) {
  return (x < 0.0F) ? -x : x;
}
}  // namespace

void SafetyMonitor::configure(const SafetyParams& p, float control_period_s) {
  p_ = p;
  const std::uint16_t fast = ticks(p.debounce_fast_s, control_period_s);
  sensor_.need = fast;
  current_.need = fast;
  length_.need = fast;
  speed_.need = fast;
  accel_.need = fast;
  driver_.need = fast;
  voltage_.need = ticks(0.010F, control_period_s);
  cut_.need = ticks(p.debounce_cut_s, control_period_s);
  low_.need = ticks(p.debounce_tension_s, control_period_s);
  high_.need = ticks(p.debounce_tension_s, control_period_s);
  temp_.need = ticks(p.debounce_slow_s, control_period_s);
  consistency_.need = ticks(p.debounce_slow_s, control_period_s);
  settle_ticks_ = ticks(p.settle_s, control_period_s);
  ref_decay_ = (p.cut_ref_decay_s > 0.0F) ? std::exp(-control_period_s / p.cut_ref_decay_s) : 0.0F;
}

void SafetyMonitor::trip(std::uint16_t bit, FaultReason reason) {
  if ((active_ & bit) != 0U) {
    return;
  }
  if (active_ == 0U) {
    first_fault_ = bit;
    first_reason_ = reason;
  }
  active_ = static_cast<std::uint16_t>(active_ | bit);
}

void SafetyMonitor::latch(std::uint16_t bit, FaultReason reason) {
  trip(bit, reason);
}

std::uint16_t SafetyMonitor::update(const SafetyInputs& in) {
  const std::uint16_t before = active_;
  energised_ticks_ =
      in.energised ? static_cast<std::uint16_t>((energised_ticks_ < 0xFFFFU) ? energised_ticks_ + 1U : energised_ticks_)
                   : 0U;
  const bool settled = energised_ticks_ >= settle_ticks_;
  const bool finite = std::isfinite(in.tension_N) && std::isfinite(in.length_m) && std::isfinite(in.velocity_mps) &&
                      std::isfinite(in.accel_mps2) && std::isfinite(in.current_meas_A);
  const bool sensor_bad = !in.tension_valid || !finite;
  const bool low = in.energised && settled && (in.tension_N < (p_.tension_min_N - p_.tension_low_margin_N));
  const bool high = in.tension_N > (p_.tension_max_N + p_.tension_high_margin_N);
  const bool current = fabs_f(in.current_meas_A) > (p_.max_current_A + p_.current_margin_A);
  const bool length = in.length_known && ((in.length_m < p_.length_min_m) || (in.length_m > p_.length_max_m));
  // A cut cable: the tension collapses below a fraction of what the cable held a moment ago
  // while a real tension is commanded (no settle wait: a cut just after arming is as
  // dangerous), or the drum runs away.
  if (std::isfinite(in.tension_N)) {
    const float decayed = taut_ref_N_ * ref_decay_;
    taut_ref_N_ = (in.tension_N > decayed) ? in.tension_N : decayed;
  }
  const float held_N = (taut_ref_N_ < in.command_N) ? taut_ref_N_ : in.command_N;
  const bool collapse = in.energised && (in.command_N >= p_.cut_min_command_N) && (held_N >= p_.cut_min_command_N) &&
                        (in.tension_N < (p_.cut_fraction * held_N));
  const bool speed = fabs_f(in.velocity_mps) > p_.max_speed_mps;
  const bool accel = fabs_f(in.accel_mps2) > p_.max_accel_mps2;
  const float tension_from_current_N =
      in.current_meas_A * p_.torque_constant_NmpA * p_.gear_ratio * p_.gear_efficiency / p_.drum_radius_m;
  const float tol_N = p_.tension_current_tol_N + (p_.tension_current_tol_frac * fabs_f(in.tension_N));
  const bool inconsistent = in.energised && settled && (fabs_f(in.tension_N - tension_from_current_N) > tol_N);
  const bool temp = in.temperature_C > p_.max_temperature_C;
  const bool voltage = (in.bus_voltage_V < p_.bus_voltage_min_V) || (in.bus_voltage_V > p_.bus_voltage_max_V);

  conditions_ = 0U;
  const auto cond = [this](bool c, std::uint16_t bit) {
    if (c) {
      conditions_ = static_cast<std::uint16_t>(conditions_ | bit);
    }
  };
  cond(low, kFaultTensionLow);
  cond(high, kFaultTensionHigh);
  cond(sensor_bad, kFaultTensionSensor);
  cond(current, kFaultOverCurrent);
  cond(length, kFaultLengthRange);
  cond(collapse || speed || accel, kFaultCableCut);
  cond(inconsistent, kFaultTensionCurrent);
  cond(temp, kFaultOverTemperature);
  cond(voltage, kFaultBusVoltage);
  cond(in.driver_fault, kFaultDriver);
  cond(!in.encoder_ok || in.encoder_jump, kFaultEncoder);
  cond(in.estop_input, kFaultEStop);

  // The sensor verdict first: a broken reading must not also be reported as a cut or a limit.
  if (sensor_.step(sensor_bad)) trip(kFaultTensionSensor, FaultReason::kSensorInvalid);
  if (in.estop_input) trip(kFaultEStop, FaultReason::kEStopInput);
  if (!in.encoder_ok) trip(kFaultEncoder, FaultReason::kEncoderBroken);
  if (in.encoder_jump) trip(kFaultEncoder, FaultReason::kEncoderJump);
  if (driver_.step(in.driver_fault)) trip(kFaultDriver, FaultReason::kDriverPin);
  if (!sensor_bad) {
    if (cut_.step(collapse)) trip(kFaultCableCut, FaultReason::kCollapse);
    if (low_.step(low)) trip(kFaultTensionLow, FaultReason::kBelowMin);
    if (high_.step(high)) trip(kFaultTensionHigh, FaultReason::kAboveMax);
    if (consistency_.step(inconsistent)) trip(kFaultTensionCurrent, FaultReason::kInconsistent);
  }
  if (speed_.step(speed)) trip(kFaultCableCut, FaultReason::kOverSpeed);
  if (accel_.step(accel)) trip(kFaultCableCut, FaultReason::kOverAccel);
  if (current_.step(current)) trip(kFaultOverCurrent, FaultReason::kCurrent);
  if (length_.step(length)) trip(kFaultLengthRange, FaultReason::kLength);
  if (temp_.step(temp)) trip(kFaultOverTemperature, FaultReason::kTemperature);
  if (voltage_.step(voltage)) trip(kFaultBusVoltage, FaultReason::kVoltage);
  return static_cast<std::uint16_t>(active_ & ~before);
}

bool SafetyMonitor::clear(std::uint16_t external_causes) {
  const auto persisting = static_cast<std::uint16_t>(active_ & (conditions_ | external_causes));
  if (persisting != 0U) {
    return false;
  }
  active_ = 0U;
  first_fault_ = 0U;
  first_reason_ = FaultReason::kNone;
  return true;
}

}  // namespace cdli::fw
