// SPDX-License-Identifier: Apache-2.0
// The 170 MHz clock tree, in the order RM0440 6.1.5 ("Range 1 boost mode") prescribes for a
// switch above 150 MHz: AHB /2 first, R1MODE cleared, wait states raised, PLL selected, 1 us at
// the halved clock, then AHB /1. Every wait is bounded.
#include "clock_tree.hpp"

#include "board.hpp"

namespace cdli::board::stm32g474 {

namespace {

// Before the PLL runs the core is on HSI16: 16 cycles per microsecond.
constexpr std::uint32_t kHsiCyclesPerMs = 16000U;
constexpr std::uint32_t kHseStartupMs = 100U;  // a crystal starts in a few ms; 100 ms is generous
constexpr std::uint32_t kPllLockMs = 2U;       // RM0440: PLL lock time tens of us

// Spins for about `n` loop iterations; used only before the cycle counter is trusted.
bool spin_until(bool (*done)(), std::uint32_t n) {
  for (std::uint32_t i = 0U; i < n; ++i) {
    if (done()) {
      return true;
    }
  }
  return done();
}

}  // namespace

void init_cycle_counter() {
  reg::word(reg::kDemcr) |= reg::kDemcrTrcena;
  auto& dwt = reg::at<reg::Dwt>(reg::kDwt);
  dwt.CYCCNT = 0U;
  dwt.CTRL |= reg::kDwtCtrlCyccntena;
}

bool init_clock_tree() {
  auto& rcc = reg::at<reg::Rcc>(reg::kRcc);
  auto& pwr = reg::at<reg::Pwr>(reg::kPwr);
  auto& flash = reg::at<reg::Flash>(reg::kFlash);

  rcc.APB1ENR1 |= reg::kApb1Pwr;
  (void)rcc.APB1ENR1;  // read back: the enable takes effect before the first PWR access

  // Voltage scaling range 1 (the reset value) and wait for the regulator.
  pwr.CR1 = (pwr.CR1 & ~reg::kPwrCr1VosMask) | reg::kPwrCr1VosRange1;
  if (!spin_until([] { return (reg::at<reg::Pwr>(reg::kPwr).SR2 & reg::kPwrSr2Vosf) == 0U; }, kHsiCyclesPerMs)) {
    return false;
  }

  rcc.CR |= reg::kRccCrHseon;
  if (!spin_until([] { return (reg::at<reg::Rcc>(reg::kRcc).CR & reg::kRccCrHserdy) != 0U; },
                  kHseStartupMs * kHsiCyclesPerMs)) {
    return false;
  }

  // PLL off while it is configured: VCO = HSE / M * N = 340 MHz, R = /2 -> 170 MHz.
  rcc.CR &= ~reg::kRccCrPllon;
  if (!spin_until([] { return (reg::at<reg::Rcc>(reg::kRcc).CR & reg::kRccCrPllrdy) == 0U; }, kHsiCyclesPerMs)) {
    return false;
  }
  static_assert(kPllR == 2U, "PLLR code 00 is /2");
  rcc.PLLCFGR = reg::kPllSrcHse | ((kPllM - 1U) << reg::kPllmShift) | (kPllN << reg::kPllnShift) | reg::kPllRen |
                (0U << reg::kPllRShift);
  rcc.CR |= reg::kRccCrPllon;
  if (!spin_until([] { return (reg::at<reg::Rcc>(reg::kRcc).CR & reg::kRccCrPllrdy) != 0U; },
                  kPllLockMs * kHsiCyclesPerMs)) {
    return false;
  }

  // RM0440 6.1.5 step 1: AHB /2 so that the switch does not step the current consumption.
  rcc.CFGR = (rcc.CFGR & ~reg::kRccCfgrHpreMask) | reg::kRccCfgrHpreDiv2;
  // Step 2: range 1 boost (R1MODE = 0), required above 150 MHz.
  pwr.CR5 &= ~reg::kPwrCr5R1mode;
  // Step 3: 4 wait states (RM0440 table 9, range 1 boost: up to 170 MHz), prefetch, I/D caches.
  flash.ACR = (flash.ACR & ~reg::kAcrLatencyMask) | kFlashWaitStates | reg::kAcrPrften | reg::kAcrIcen | reg::kAcrDcen;
  if ((flash.ACR & reg::kAcrLatencyMask) != kFlashWaitStates) {
    return false;  // RM0440 5.3.3: read LATENCY back before raising the clock
  }
  // Step 4: switch to the PLL, APB1 and APB2 undivided.
  rcc.CFGR = (rcc.CFGR & ~(reg::kRccCfgrSwMask | reg::kRccCfgrPpre1Mask | reg::kRccCfgrPpre2Mask)) | reg::kRccCfgrSwPll;
  if (!spin_until([] { return (reg::at<reg::Rcc>(reg::kRcc).CFGR & reg::kRccCfgrSwsMask) == reg::kRccCfgrSwsPll; },
                  kHsiCyclesPerMs)) {
    return false;
  }
  // Step 5: at least 1 us at HCLK = 85 MHz, then AHB /1.
  init_cycle_counter();
  const std::uint32_t t0 = cycles();
  for (std::uint32_t i = 0U; (i < 1000U) && (static_cast<std::uint32_t>(cycles() - t0) < 2U * (kSysclkHz / 1000000U));
       ++i) {
  }
  rcc.CFGR &= ~reg::kRccCfgrHpreMask;
  return true;
}

}  // namespace cdli::board::stm32g474
