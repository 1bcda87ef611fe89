// SPDX-License-Identifier: Apache-2.0
// Reset and vector table for QEMU's mps2-an386 (Cortex-M4F, ARM AN386): 16 system entries and
// the 32 CMSDK interrupts, all unused. The reset path is the reel board's own
// (boards/stm32g474/runtime.hpp), so the tests start exactly as the firmware does.
#include <cstdint>

#include "runtime.hpp"
#include "semihosting.hpp"

extern "C" {
int main();
[[noreturn]] void Reset_Handler();
void Default_Handler();
}

namespace {

using Handler = void (*)();
constexpr std::uint32_t kSystemVectors = 16U;
constexpr std::uint32_t kIrqVectors = 32U;

struct VectorTable {
  std::uint32_t* initial_sp;
  Handler vectors[kSystemVectors - 1U + kIrqVectors];
};

constexpr VectorTable make_table() {
  VectorTable t{_estack, {}};
  t.vectors[0] = Reset_Handler;
  for (std::uint32_t i = 1U; i < (kSystemVectors - 1U + kIrqVectors); ++i) {
    // 7..10 and 13 are reserved in ARMv7-M; a fault there is still a fault.
    t.vectors[i] = Default_Handler;
  }
  return t;
}

}  // namespace

extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable g_vector_table = make_table();

extern "C" void Reset_Handler() {
  cdli::board::cortex_m4::init_runtime();
  const int rc = main();
  cdli::board::qemu_m4::exit(static_cast<std::uint32_t>(rc));
}

extern "C" void Default_Handler() {
  std::uint32_t ipsr = 0U;
  __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
  cdli_board_fatal(0x1000U + (ipsr & 0x1FFU));
}

extern "C" void cdli_board_fatal(std::uint32_t code) {
  cdli::board::qemu_m4::write("\nFATAL: code ");
  cdli::board::qemu_m4::write_u32(code);
  cdli::board::qemu_m4::write("\n");
  cdli::board::qemu_m4::exit(125U);
}
