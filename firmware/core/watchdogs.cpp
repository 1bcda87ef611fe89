// SPDX-License-Identifier: Apache-2.0
#include "core/watchdogs.hpp"

namespace cdli::fw {

std::uint32_t PeriodMonitor::on_tick(std::uint32_t now_us) {
  if (!started_) {
    started_ = true;
    last_us_ = now_us;
    return 0U;
  }
  const auto period = static_cast<std::uint32_t>(now_us - last_us_);
  last_us_ = now_us;
  last_period_us_ = period;
  if (period > max_period_us_) {
    max_period_us_ = period;
  }
  // |period - nominal| > window * nominal, in integer-safe float arithmetic.
  const float dev = static_cast<float>(period) - static_cast<float>(nominal_us_);
  const float lim = window_ * static_cast<float>(nominal_us_);
  const bool miss = (dev > lim) || (dev < -lim);
  if (miss) {
    ++misses_;
    if (run_ < 0xFFFFU) {
      ++run_;
    }
    if ((run_ >= trip_count_) || (period > stall_trip_us_)) {
      tripped_ = true;
    }
  } else {
    run_ = 0U;
  }
  return period;
}

}  // namespace cdli::fw
