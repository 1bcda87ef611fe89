// SPDX-License-Identifier: Apache-2.0
// The reel firmware on the STM32G474: every object is static, the core is the ReelController the
// board wires to its drivers, and the loop polls it forever. No interrupt is enabled: the loop
// is the only thread, so the HAL needs no locking and the stack is the loop's plus a fault frame.
#include <cstdint>

#include "board.hpp"
#include "clock_tree.hpp"
#include "core/reel_controller.hpp"
#include "drivers.hpp"
#include "fdcan.hpp"
#include "runtime.hpp"

// Not in .bss, so the startup code never clears it: survives a reset (see boot_epoch).
extern "C" {
__attribute__((section(".noinit"))) volatile std::uint32_t g_boot_count;
}

namespace {

namespace b = cdli::board::stm32g474;

constexpr std::uintptr_t kUidBase = 0x1FFF7590U;

b::UsClock g_clock;
b::FdcanPort g_can{g_clock};
b::AnalogFrontEnd g_analog;
b::QuadEncoder g_encoder;
b::MotorDrive g_motor{g_analog};
b::IndependentWatchdog g_watchdog;
b::FlashStorage g_storage{g_clock};
b::ResetCauseInfo g_reset;
b::EStopPin g_estop;
cdli::fw::hal::Hal g_hal{g_clock,    g_can,     g_analog, g_encoder, g_motor,
                         g_watchdog, g_storage, g_reset,  g_estop,   b::kFacts};

// The node's identity comes from the board's strapping in production; until the strap pins are
// assigned it is fixed at build time (CDLI_NODE, CDLI_PLATFORM).
#ifndef CDLI_NODE
#define CDLI_NODE 0
#endif
#ifndef CDLI_PLATFORM
#define CDLI_PLATFORM 0
#endif

// The epoch must differ at every boot (old frames then fail the E2E CRC and the host sees the
// restart). It is drawn during static construction, before any clock is up, from a boot counter
// that the startup code never clears (random at power-on, incremented at every reset), mixed with
// the chip's 96-bit unique ID (RM0440 48.1, 0x1FFF7590) so that two boards never share one.
std::uint16_t boot_epoch() {
  const std::uint32_t n = g_boot_count + 1U;
  g_boot_count = n;
  std::uint32_t h = n * 0x9E3779B1U;
  for (std::uint32_t i = 0U; i < 3U; ++i) {
    h = (h ^ b::reg::word(kUidBase + 4U * i)) * 0x85EBCA6BU;
  }
  const auto e = static_cast<std::uint16_t>((h ^ (h >> 16U)) & 0xFFFFU);
  return (e == 0U) ? static_cast<std::uint16_t>(1U) : e;
}

// The core, statically instantiated: its constructor (a static constructor run by the startup
// code) only stores references and computes default gains; main() configures the hardware first
// and then calls init().
cdli::fw::ReelController g_reel{g_hal, cdli::fw::ReelIdentity{static_cast<std::uint8_t>(CDLI_NODE),
                                                              static_cast<std::uint8_t>(CDLI_PLATFORM), boot_epoch()}};

}  // namespace

// Loop statistics for a debugger (and the HIL bench): cycles of the longest poll pass and the
// painted stack's high-water mark.
extern "C" {
volatile std::uint32_t g_max_pass_cycles = 0U;
volatile std::uint32_t g_stack_high_water = 0U;
volatile std::uint32_t g_last_fatal = 0U;  // the code of the fault that stopped the board
}

int main() {
  // Safe outputs first: brake coil off, drive disabled, 0 A.
  g_motor.init();
  if (!b::init_clock_tree()) {
    cdli_board_fatal(0xC10CU);
  }
  g_clock.init();
  g_reset.capture();
  g_estop.init();
  g_encoder.init();
  // A failed ADC leaves the cache at zero: the core's self-test then fails its sensor and supply
  // checks and the reel stays in FAULT, reporting why over CAN.
  (void)g_analog.init(g_clock);
  // A failed loopback reads as bus-off; the core's self-test reports it.
  (void)g_can.init();
  if (!g_watchdog.start()) {
    cdli_board_fatal(0x1D06U);
  }
  g_reel.init();
  for (std::uint32_t pass = 0U;; ++pass) {
    const std::uint32_t t0 = b::cycles();
    g_reel.poll();
    const auto took = static_cast<std::uint32_t>(b::cycles() - t0);
    if (took > g_max_pass_cycles) {
      g_max_pass_cycles = took;
    }
    if ((pass & 0xFFFU) == 0U) {
      g_stack_high_water = cdli::board::cortex_m4::stack_high_water();  // a scan: not every pass
    }
  }
}

extern "C" void cdli_board_fatal(std::uint32_t code) {
  // Whatever broke, the reel is made safe with nothing but GPIO writes, then the IWDG (if it was
  // started) resets the MCU; if it was not, the reel stays braked forever.
  b::force_safe_outputs();
  g_last_fatal = code;
  for (;;) {
    __asm volatile("nop");
  }
}
