// SPDX-License-Identifier: Apache-2.0
#pragma once
// ARM semihosting (the "Semihosting for AArch32 and AArch64" spec, v2): output to the host's
// stdout and an exit status that reaches the shell. QEMU runs with
// -semihosting-config enable=on,target=native. Only SYS_WRITE0 and SYS_EXIT_EXTENDED are used:
// plain SYS_EXIT on AArch32 passes a reason code only, so every exit would read 0 or 1.

#include <cstdint>

namespace cdli::board::qemu_m4 {

void write(const char* s);
void write_u32(std::uint32_t v);
void write_i64(std::int64_t v);
// A double with `digits` significant digits in %g style, without printf (no heap, no stdio).
void write_double(double v, int digits = 6);
// Host time since the program started, in centiseconds (SYS_CLOCK): for the runner's timings.
[[nodiscard]] std::uint32_t clock_cs();
[[noreturn]] void exit(std::uint32_t status);

}  // namespace cdli::board::qemu_m4
