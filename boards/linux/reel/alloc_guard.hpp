// SPDX-License-Identifier: Apache-2.0
#pragma once
// Replaces the global operator new/delete (every variant) and, through the linker's --wrap,
// malloc, calloc, realloc and free for the program it is linked into. Before arm() allocation
// is free; after it every allocation is counted, and in kAbort mode the process aborts with a
// message: the firmware core must not allocate after init, and the Linux build proves it.

#include <cstdint>

namespace cdli::board::alloc_guard {

enum class Mode : std::uint8_t { kCount, kAbort };

void arm(Mode mode);
void disarm();
[[nodiscard]] std::uint64_t allocations_after_arm();

}  // namespace cdli::board::alloc_guard
