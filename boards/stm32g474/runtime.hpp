// SPDX-License-Identifier: Apache-2.0
#pragma once
// The bare-metal C++ runtime of a Cortex-M4F target, shared by this board and boards/qemu-m4 so
// that the QEMU tests start exactly as the reel does: FPU on, .data copied and .bss zeroed
// through volatile pointers (so the compiler cannot turn the loops into memcpy/memset calls,
// which would run before the memory they rely on exists), the stack painted for the high-water
// mark, then the static constructors. The linker scripts define the symbols.

#include <cstdint>

#include "regs.hpp"

extern "C" {
extern std::uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[];  // NOLINT
extern std::uint32_t _siccmtext[], _sccmtext[], _eccmtext[];           // NOLINT
extern std::uint32_t _sstack[], _estack[];                             // NOLINT
using InitFn = void (*)();
extern InitFn __preinit_array_start[], __preinit_array_end[];  // NOLINT
extern InitFn __init_array_start[], __init_array_end[];        // NOLINT
// The board's last resort: safe outputs, then a reset (hardware) or an exit status (QEMU).
[[noreturn]] void cdli_board_fatal(std::uint32_t code);
}

namespace cdli::board::cortex_m4 {

inline constexpr std::uint32_t kStackPaint = 0xA5A5A5A5U;

// CP10/CP11 full access (CPACR bits 23:20); the barriers make the next instruction see it.
inline void enable_fpu() {
  stm32g474::reg::word(stm32g474::reg::kCpacr) |= (0xFU << 20U);
  __asm volatile("dsb\n isb" ::: "memory");
}

inline void copy_words(const std::uint32_t* src_begin, std::uint32_t* dst_begin, const std::uint32_t* dst_end) {
  const volatile std::uint32_t* src = src_begin;
  volatile std::uint32_t* dst = dst_begin;
  const auto end = reinterpret_cast<std::uintptr_t>(dst_end);
  while (reinterpret_cast<std::uintptr_t>(dst) < end) {
    *dst = *src;
    ++dst;
    ++src;
  }
}

inline void fill_words(std::uint32_t* begin, const std::uint32_t* end_ptr, std::uint32_t value) {
  volatile std::uint32_t* p = begin;
  const auto end = reinterpret_cast<std::uintptr_t>(end_ptr);
  while (reinterpret_cast<std::uintptr_t>(p) < end) {
    *p = value;
    ++p;
  }
}

// Paints from the bottom of the stack up to a little below the caller's frame.
inline void paint_stack() {
  std::uint32_t* sp = nullptr;
  __asm volatile("mov %0, sp" : "=r"(sp));
  fill_words(_sstack, sp - 16, kStackPaint);
}

// Bytes of stack ever used: from the top down to the lowest word that lost its paint.
[[nodiscard]] inline std::uint32_t stack_high_water() {
  const volatile std::uint32_t* p = _sstack;
  const auto top = reinterpret_cast<std::uintptr_t>(_estack);
  while ((reinterpret_cast<std::uintptr_t>(p) < top) && (*p == kStackPaint)) {
    ++p;
  }
  return static_cast<std::uint32_t>(top - reinterpret_cast<std::uintptr_t>(p));
}

[[nodiscard]] inline std::uint32_t stack_size() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(_estack) -
                                    reinterpret_cast<std::uintptr_t>(_sstack));
}

inline void run_array(InitFn* begin, InitFn* end) {
  const auto n = static_cast<std::uint32_t>(end - begin);
  for (std::uint32_t i = 0U; i < n; ++i) {
    begin[i]();
  }
}

// Everything between the reset vector and main().
inline void init_runtime() {
  enable_fpu();
  copy_words(_sidata, _sdata, _edata);
  fill_words(_sbss, _ebss, 0U);
  copy_words(_siccmtext, _sccmtext, _eccmtext);
  paint_stack();
  run_array(__preinit_array_start, __preinit_array_end);
  run_array(__init_array_start, __init_array_end);
}

}  // namespace cdli::board::cortex_m4
