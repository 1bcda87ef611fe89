// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one table of the reel board's facts: clocks, pins, memory, bit timing and limits. Drivers,
// the linker script (by the same numbers, checked in docs/firmware-target.md) and the core's
// hal::BoardFacts all come from here; nothing else in boards/stm32g474 holds a magic number
// that this table could hold.

#include <cstdint>

#include "hal/hal.hpp"

namespace cdli::board::stm32g474 {

// ---- clocks (RM0440 7.2, 6.1.5, 5.3.3) ----
inline constexpr std::uint32_t kHseHz = 24000000U;  // crystal on the reel board (as the Nucleo-G474RE)
inline constexpr std::uint32_t kPllM = 6U;          // 24 MHz / 6 = 4 MHz PLL input (RM0440: 2.66..8 MHz)
inline constexpr std::uint32_t kPllN = 85U;         // 4 MHz * 85 = 340 MHz VCO (96..344 MHz allowed)
inline constexpr std::uint32_t kPllR = 2U;          // 340 / 2 = 170 MHz SYSCLK
inline constexpr std::uint32_t kSysclkHz = kHseHz / kPllM * kPllN / kPllR;
static_assert(kSysclkHz == 170000000U, "170 MHz");
inline constexpr std::uint32_t kHclkHz = kSysclkHz;   // AHB /1
inline constexpr std::uint32_t kPclk1Hz = kSysclkHz;  // APB1 /1: timers 2/5 and the FDCAN kernel clock
inline constexpr std::uint32_t kPclk2Hz = kSysclkHz;  // APB2 /1: TIM1
// RM0440 table 9 ("Number of wait states according to CPU clock (HCLK) frequency"): range 1
// boost mode allows 0 WS up to 34 MHz, 1 to 68, 2 to 102, 3 to 136, 4 to 170 MHz. Above 150 MHz
// range 1 *boost* (PWR_CR5.R1MODE = 0) is mandatory.
inline constexpr std::uint32_t kFlashWaitStates = 4U;
static_assert(kHclkHz <= 34000000U * (kFlashWaitStates + 1U), "RM0440: 4 WS cover 170 MHz in range 1 boost");

// ---- control timing ----
inline constexpr std::uint32_t kControlPeriodUs = 200U;                  // 5 kHz tension loop
inline constexpr std::uint32_t kUsTimerPrescaler = kPclk1Hz / 1000000U;  // TIM2 at 1 MHz: Clock::now_us

// ---- FDCAN1 bit timing (RM0440 44.3.2), kernel clock = PCLK1 = 170 MHz ----
// Both phases use the same prescaler (1), as CiA 601-3 recommends, so a time quantum is 5.88 ns.
// Nominal 1 Mbit/s: 170 tq = SYNC 1 + TSEG1 135 + TSEG2 34 -> sample point 136/170 = 80.0 %,
//   SJW 34 (= TSEG2: the widest resynchronisation). 80 % is what every other node on the bus uses
//   (README: CiA 601-3 nominal), so arbitration sees one sample point.
// Data 5 Mbit/s: 34 tq = SYNC 1 + TSEG1 22 + TSEG2 11 -> sample point 23/34 = 67.6 %,
//   SJW 11. The transceiver loop delay exceeds a data bit's sample point at 5 Mbit/s (200 ns
//   bit, ~100-150 ns loop), so transmitter delay compensation is on: the secondary sample point
//   sits TDCO = 23 mtq (the data sample point, in kernel clocks with DBRP 1) after the measured
//   delay; TDCF = 0 leaves the filter window off.
inline constexpr std::uint32_t kCanKernelHz = kPclk1Hz;
struct BitTiming {
  std::uint32_t brp, tseg1, tseg2, sjw;
};
inline constexpr BitTiming kNominal{1U, 135U, 34U, 34U};
inline constexpr BitTiming kData{1U, 22U, 11U, 11U};
inline constexpr std::uint32_t kTdcOffset = kData.brp * (1U + kData.tseg1);
inline constexpr std::uint32_t kTdcFilter = 0U;
[[nodiscard]] constexpr std::uint32_t bitrate(const BitTiming& t) {
  return kCanKernelHz / (t.brp * (1U + t.tseg1 + t.tseg2));
}
static_assert(bitrate(kNominal) == 1000000U && bitrate(kData) == 5000000U, "1 / 5 Mbit/s");
static_assert((kNominal.tseg1 <= 256U) && (kNominal.tseg2 <= 128U) && (kNominal.sjw <= 128U), "NBTP field widths");
static_assert((kData.tseg1 <= 32U) && (kData.tseg2 <= 16U) && (kData.sjw <= 16U) && (kData.brp <= 32U),
              "DBTP field widths");
static_assert(kTdcOffset <= 127U, "TDCR.TDCO is 7 bits");
// Bus-off recovery: the controller sets CCCR.INIT itself; the driver waits this long, then clears
// INIT and the controller rejoins after 129 x 11 recessive bits (as SocketCAN's restart-ms 100).
inline constexpr std::uint32_t kBusOffRestartUs = 100000U;

// ---- pins (GPIO port, pin, alternate function) ----
struct Pin {
  std::uintptr_t port;
  std::uint8_t pin;
  std::uint8_t af;  // 0xFF: plain GPIO / analog
};
inline constexpr std::uintptr_t kPortA = 0x48000000U;
inline constexpr std::uintptr_t kPortB = 0x48000400U;
inline constexpr std::uintptr_t kPortC = 0x48000800U;
inline constexpr Pin kPinCanRx{kPortA, 11U, 9U};      // FDCAN1_RX, AF9
inline constexpr Pin kPinCanTx{kPortA, 12U, 9U};      // FDCAN1_TX, AF9
inline constexpr Pin kPinEncA{kPortA, 0U, 2U};        // TIM5_CH1, AF2 (32-bit encoder counter)
inline constexpr Pin kPinEncB{kPortA, 1U, 2U};        // TIM5_CH2, AF2
inline constexpr Pin kPinCurrentPwm{kPortA, 8U, 6U};  // TIM1_CH1, AF6: current command to the drive
inline constexpr Pin kPinTension{kPortC, 0U, 0xFFU};  // ADC12_IN6: tension bridge amplifier
inline constexpr Pin kPinImon{kPortC, 1U, 0xFFU};     // ADC12_IN7: the drive's current monitor
inline constexpr Pin kPinTemp{kPortC, 2U, 0xFFU};     // ADC12_IN8: NTC on the drive heat sink
inline constexpr Pin kPinVbus{kPortC, 3U, 0xFFU};     // ADC12_IN9: DC bus divider
inline constexpr Pin kPinBrake{kPortB, 0U, 0xFFU};    // out, high = brake coil powered = RELEASED
inline constexpr Pin kPinEnable{kPortB, 1U, 0xFFU};   // out, high = drive enabled
inline constexpr Pin kPinFault{kPortB, 2U, 0xFFU};    // in, pull-down, low = drive fault (or a cut wire)
inline constexpr Pin kPinEStop{kPortB, 10U, 0xFFU};   // in, pull-down, low = STO chain open or cut (e-stop)
inline constexpr std::uint8_t kAdcChTension = 6U;
inline constexpr std::uint8_t kAdcChImon = 7U;
inline constexpr std::uint8_t kAdcChTemp = 8U;
inline constexpr std::uint8_t kAdcChVbus = 9U;

// ---- analog scaling (reference machine: 12-bit ADC, 3.3 V reference) ----
inline constexpr float kAdcFullScale = 4095.0F;
inline constexpr float kImonAPerCount = 32.0F / 4095.0F;  // +-16 A around mid-scale
inline constexpr float kImonZeroCounts = 2047.5F;
inline constexpr float kTempCPerCount = 150.0F / 4095.0F;  // linearised NTC front end, 0..150 C
inline constexpr float kVbusVPerCount = 500.0F / 4095.0F;  // 0..500 V divider

// ---- current command: 20 kHz PWM, 50 % = 0 A, 10 % / 90 % = -/+ peak (the drive's input) ----
inline constexpr std::uint32_t kPwmHz = 20000U;
inline constexpr std::uint32_t kPwmArr = kPclk2Hz / kPwmHz - 1U;  // 8499
inline constexpr float kPeakCurrentA = 16.0F;

// ---- IWDG (RM0440 41.3): LSI 32 kHz / 32 = 1 kHz, reload 50 -> 50 ms. Kicked every control
// period by the core's KickGate; 50 ms covers a 2 KB flash page erase (typ. 22 ms) in IDLE. ----
inline constexpr std::uint32_t kIwdgPrescalerCode = 3U;  // PR = 011: /32
inline constexpr std::uint32_t kIwdgReload = 50U;

// ---- memory (RM0440 2.3, 5.3.1); the linker script uses the same numbers ----
inline constexpr std::uint32_t kFlashBase = 0x08000000U;
inline constexpr std::uint32_t kFlashSize = 512U * 1024U;
inline constexpr std::uint32_t kFlashPageSize = 2048U;  // dual-bank mode (DBANK = 1, the default)
inline constexpr std::uint32_t kFlashBank2 = 0x08040000U;
inline constexpr std::uint32_t kSram1Base = 0x20000000U;
inline constexpr std::uint32_t kSram1Size = 80U * 1024U;
inline constexpr std::uint32_t kSram2Base = 0x20014000U;
inline constexpr std::uint32_t kSram2Size = 16U * 1024U;
inline constexpr std::uint32_t kCcmBase = 0x10000000U;
inline constexpr std::uint32_t kCcmSize = 32U * 1024U;
// Parameters: the last two pages of bank 2 (erasing them never stalls code running from bank 1).
inline constexpr std::uint32_t kParamBase = kFlashBase + kFlashSize - 2U * kFlashPageSize;  // 0x0807F000
inline constexpr std::uint32_t kParamSize = 2U * kFlashPageSize;

// ---- budgets this board is held to (scripts/firmware/check-budgets.sh) ----
inline constexpr std::uint32_t kFlashBudget = 64U * 1024U;
inline constexpr std::uint32_t kStaticRamBudget = 16U * 1024U;
inline constexpr std::uint32_t kStackBudget = 2U * 1024U;

// The core's view of this board.
inline constexpr fw::hal::BoardFacts kFacts{
    "stm32g474",       // name
    kControlPeriodUs,  // control_period_us: 5 kHz
    0.05F,             // period_window: +-5 % (the seed's rule)
    5U,                // period_trip_count: 1 ms of consecutive misses
    1000U,             // stall_trip_us: five periods in one
    true,              // can_loopback: FDCAN internal loopback runs before the core starts
    12U,               // adc_bits
    1.0F,              // budget_scale: the MCU the task budgets are written for
};

}  // namespace cdli::board::stm32g474
