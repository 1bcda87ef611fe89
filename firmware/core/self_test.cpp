// SPDX-License-Identifier: Apache-2.0
#include "core/self_test.hpp"

#include <cmath>

namespace cdli::fw {

namespace {
void mark(SelfTestReport& r, std::uint8_t check, bool ok, std::int16_t detail) {
  const std::uint32_t bit = 1U << check;
  if (ok) {
    r.passed_mask |= bit;
    return;
  }
  if (r.failed_mask == 0U) {
    r.first_failure = check;
    r.detail = detail;
  }
  r.failed_mask |= bit;
}

std::int16_t clamp16(float x) {
  if (!std::isfinite(x)) return 0;
  if (x > 32767.0F) return 32767;
  if (x < -32768.0F) return -32768;
  return static_cast<std::int16_t>(x);
}
}  // namespace

SelfTestReport run_self_test(hal::Hal& hal, const SelfTestLimits& lim, bool config_ok, const SensorSample& sensor) {
  SelfTestReport r{};
  const bool sensor_ok = sensor.converted && (sensor.counts >= lim.adc_rail_low) &&
                         (sensor.counts <= lim.adc_rail_high) && std::isfinite(sensor.tension_N) &&
                         (sensor.tension_N >= lim.zero_min_N) && (sensor.tension_N <= lim.zero_max_N);
  mark(r, kCheckTensionSensor, sensor_ok,
       sensor.converted ? static_cast<std::int16_t>(sensor.counts) : static_cast<std::int16_t>(-1));
  mark(r, kCheckEncoder, hal.encoder.healthy(), 0);
  mark(r, kCheckDriver, !hal.motor.fault(), 0);
  const float v = hal.motor.bus_voltage_V();
  const float t = hal.motor.temperature_C();
  const bool supply_ok = std::isfinite(v) && std::isfinite(t) && (v >= lim.bus_voltage_min_V) &&
                         (v <= lim.bus_voltage_max_V) && (t >= lim.temperature_min_C) && (t <= lim.temperature_max_C);
  mark(r, kCheckSupply, supply_ok, clamp16(supply_ok ? 0.0F : ((v < lim.bus_voltage_min_V) ? v : t)));
  if (hal.facts.can_loopback) {
    // A board with an internal loopback mode runs it in its CanPort before the core starts and
    // reports it through the bus state; the core checks that the port came up error-active.
    mark(r, kCheckCanLoopback, hal.can.bus_state() == can::BusState::kErrorActive, 0);
  }
  mark(r, kCheckConfig, config_ok, 0);
  mark(r, kCheckResetCause, hal.reset.cause() != hal::ResetCause::kWatchdog, 0);
  return r;
}

}  // namespace cdli::fw
