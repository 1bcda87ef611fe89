// SPDX-License-Identifier: Apache-2.0
#pragma once
// The built-in self-test a reel runs at boot (and on command, in IDLE). Checks 0..4 are
// fatal (the reel goes to FAULT); check 5 (the config) loads defaults and refuses arming
// instead, so that a corrected config can still be written from IDLE; check 6 reports a
// watchdog reset without failing (the operator sees it in SelfTestResult and telemetry).

#include <cstdint>

#include "hal/hal.hpp"

namespace cdli::fw {

enum SelfTestCheck : std::uint8_t {
  kCheckTensionSensor = 0U,  // a conversion completes, off the rails, near zero with the brake on
  kCheckEncoder = 1U,        // the encoder reports healthy
  kCheckDriver = 2U,         // the driver's fault pin is clear
  kCheckSupply = 3U,         // bus voltage and temperature plausible
  kCheckCanLoopback = 4U,    // only where the board supports it
  kCheckConfig = 5U,         // parameter CRC and version
  kCheckResetCause = 6U,     // failed = the last reset was the watchdog's (report only)
  kCheckCount = 7U,
};

struct SelfTestLimits {
  float zero_min_N{-60.0F};  // sensor offset (+-10 N) plus the cable's own sag load
  float zero_max_N{400.0F};  // a platform hanging on its cables at rest
  std::uint16_t adc_rail_low{2U};
  std::uint16_t adc_rail_high{4093U};
  float bus_voltage_min_V{200.0F};
  float bus_voltage_max_V{380.0F};
  float temperature_min_C{-20.0F};
  float temperature_max_C{80.0F};
};

struct SelfTestReport {
  std::uint32_t passed_mask{0U};
  std::uint32_t failed_mask{0U};
  std::uint8_t first_failure{0U};
  std::int16_t detail{0};
  [[nodiscard]] bool fatal() const {
    constexpr std::uint32_t kFatal = (1U << kCheckTensionSensor) | (1U << kCheckEncoder) | (1U << kCheckDriver) |
                                     (1U << kCheckSupply) | (1U << kCheckCanLoopback);
    return (failed_mask & kFatal) != 0U;
  }
  [[nodiscard]] bool config_ok() const { return (failed_mask & (1U << kCheckConfig)) == 0U; }
  [[nodiscard]] bool all_passed() const { return failed_mask == 0U; }
};

// One tension reading taken by the caller through its calibrated signal path.
struct SensorSample {
  bool converted{false};
  std::uint16_t counts{0U};
  float tension_N{0.0F};
};

// `config_ok` is the parameter store's verdict. Bounded time: one read of each input.
[[nodiscard]] SelfTestReport run_self_test(hal::Hal& hal, const SelfTestLimits& lim, bool config_ok,
                                           const SensorSample& sensor);

}  // namespace cdli::fw
