// SPDX-License-Identifier: Apache-2.0
#pragma once
// The clock tree, the DWT cycle counter and the bounded busy-wait every driver uses.

#include <cstdint>

#include "regs.hpp"

namespace cdli::board::stm32g474 {

// HSE 24 MHz -> PLL (M 6, N 85, R 2) -> 170 MHz SYSCLK, AHB/APB1/APB2 /1, range 1 boost, 4 flash
// wait states with prefetch and caches. false if an oscillator, the PLL or the switch did not
// come up within its bound: the board then stays on HSI16 and must not run the loop.
[[nodiscard]] bool init_clock_tree();

// DWT->CYCCNT at SYSCLK: the loop's cycle-accurate timing (wraps every 25 s at 170 MHz).
void init_cycle_counter();
[[nodiscard]] inline std::uint32_t cycles() {
  return reg::at<reg::Dwt>(reg::kDwt).CYCCNT;
}

// Spins until `done()` or `max_cycles` SYSCLK cycles have passed (by the cycle counter, so the
// bound holds whatever the loop body costs). Returns done().
template <typename Done>
[[nodiscard]] bool wait_cycles(Done&& done, std::uint32_t max_cycles) {
  const std::uint32_t start = cycles();
  while (!done()) {
    if (static_cast<std::uint32_t>(cycles() - start) > max_cycles) {
      return done();
    }
  }
  return true;
}

}  // namespace cdli::board::stm32g474
