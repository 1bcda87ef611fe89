// SPDX-License-Identifier: Apache-2.0
#pragma once
// The three independent watchdogs of a reel: the setpoint timeout, the loop-period monitor and
// the gate that kicks the hardware watchdog only when every vital task has run.

#include <cstdint>

namespace cdli::fw {

// Expires when no valid, new (sequence-advanced) setpoint for this reel arrived within the
// timeout. Only feed() resets it: queries, duplicates and stale frames never reach feed().
class SetpointWatchdog {
 public:
  explicit SetpointWatchdog(std::uint32_t timeout_us = 5000U) : timeout_us_{timeout_us} {}
  void set_timeout_us(std::uint32_t t) { timeout_us_ = t; }
  [[nodiscard]] std::uint32_t timeout_us() const { return timeout_us_; }
  void feed(std::uint32_t now_us) {
    last_us_ = now_us;
    fed_ = true;
  }
  // Starts supervising from now (on arming) without accepting anything as a setpoint.
  void start(std::uint32_t now_us) {
    last_us_ = now_us;
    fed_ = false;
    running_ = true;
  }
  void stop() { running_ = false; }
  [[nodiscard]] bool running() const { return running_; }
  [[nodiscard]] bool fed_since_start() const { return fed_; }
  // Wrap-safe: the difference of two uint32_t microsecond stamps, read as signed. A start or
  // feed stamped after `now_us` (a command handled later in the same tick, on a clock that moved
  // on) is age 0, not a 71-minute-old setpoint: the reel armed by a command must not time out in
  // the tick that armed it.
  [[nodiscard]] bool expired(std::uint32_t now_us) const {
    const auto age = static_cast<std::int32_t>(now_us - last_us_);
    return running_ && (age > 0) && (static_cast<std::uint32_t>(age) > timeout_us_);
  }
  [[nodiscard]] std::uint32_t age_us(std::uint32_t now_us) const {
    return static_cast<std::uint32_t>(now_us - last_us_);
  }

 private:
  std::uint32_t timeout_us_;
  std::uint32_t last_us_{0U};
  bool fed_{false};
  bool running_{false};
};

// Checks each control period against nominal +- window (the seed's +-5 % rule): a period
// outside it is a counted miss, `trip_count` consecutive misses trip, and one period longer
// than `stall_trip_us` trips at once (a stall is never averaged away by a wide window).
class PeriodMonitor {
 public:
  PeriodMonitor(std::uint32_t nominal_us, float window, std::uint16_t trip_count, std::uint32_t stall_trip_us)
      : nominal_us_{nominal_us}, window_{window}, trip_count_{trip_count}, stall_trip_us_{stall_trip_us} {}

  // Call at the start of every control run with its timestamp; returns the measured period
  // (0 on the first call).
  std::uint32_t on_tick(std::uint32_t now_us);
  [[nodiscard]] bool tripped() const { return tripped_; }
  void clear_trip() {
    tripped_ = false;
    run_ = 0U;
  }
  [[nodiscard]] std::uint32_t misses() const { return misses_; }
  [[nodiscard]] std::uint32_t max_period_us() const { return max_period_us_; }
  [[nodiscard]] std::uint32_t last_period_us() const { return last_period_us_; }
  [[nodiscard]] std::uint32_t nominal_us() const { return nominal_us_; }

 private:
  std::uint32_t nominal_us_;
  float window_;
  std::uint16_t trip_count_;
  std::uint32_t stall_trip_us_;
  bool started_{false};
  bool tripped_{false};
  std::uint32_t last_us_{0U};
  std::uint32_t last_period_us_{0U};
  std::uint32_t max_period_us_{0U};
  std::uint32_t misses_{0U};
  std::uint16_t run_{0U};
};

// The hardware watchdog is kicked only when the control task, the CAN receive path and the
// safety monitor have all run since the last kick. The receive path counts as run even when no
// frame arrived, so a dead host never starves the watchdog in the middle of the safe action.
class KickGate {
 public:
  enum Vital : std::uint8_t { kControl = 1U << 0U, kCanRx = 1U << 1U, kSafety = 1U << 2U };
  static constexpr std::uint8_t kAll = kControl | kCanRx | kSafety;
  void ran(Vital v) { seen_ = static_cast<std::uint8_t>(seen_ | v); }
  // True (and resets) when every vital task ran: the caller kicks the hardware watchdog.
  [[nodiscard]] bool take() {
    if (seen_ != kAll) {
      ++withheld_;
      return false;
    }
    seen_ = 0U;
    return true;
  }
  [[nodiscard]] std::uint32_t withheld() const { return withheld_; }

 private:
  std::uint8_t seen_{0U};
  std::uint32_t withheld_{0U};
};

}  // namespace cdli::fw
