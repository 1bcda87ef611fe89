// SPDX-License-Identifier: Apache-2.0
#pragma once
// The Linux board's facts. The loop runs at 1 kHz (not the MCU's 5 kHz) so that 16 reel
// processes fit on a 2-core machine without a real-time kernel. The timing window comes from
// this machine's measured scheduling floor (cyclictest -m -t1 -i1000 -l30000, Debian 12,
// 2 vCPU): mean wake-up latency 85 us, 128 of 30000 wake-ups later than 0.5 ms, 11 later than
// 3 ms, the worst 8.2 ms. So: +-50 % (a miss is a wake-up more than 0.5 ms off), 10 misses in
// a row trip (the loop has lost time for good), and one period over 25 ms trips at once (5x the
// setpoint timeout: the reel was frozen). The MCU keeps the seed's +-5 %.

#include "hal/hal.hpp"

namespace cdli::board::linux_board {

inline constexpr fw::hal::BoardFacts kFacts{
    "linux",  // name
    1000U,    // control_period_us
    0.50F,    // period_window
    10U,      // period_trip_count
    25000U,   // stall_trip_us
    false,    // can_loopback
    12U,      // adc_bits
    20.0F,    // budget_scale: a hosted, preemptible process
};

// The control periods a Linux board accepts (`cdli-reel --period-us`): the simulator's plant step
// is 100 us, and 10 ms is 100 Hz.
inline constexpr std::uint32_t kMinControlPeriodUs = 200U;
inline constexpr std::uint32_t kMaxControlPeriodUs = 10000U;

}  // namespace cdli::board::linux_board
