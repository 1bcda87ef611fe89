// SPDX-License-Identifier: Apache-2.0
#pragma once
// Mem-bus internals that tests observe; not part of the CanPort interface.

#include <cstddef>
#include <string_view>

namespace cdli::can::detail {

// Ports attached to the named bus right now; 0 when no such bus exists (the last port to close
// removes it). Takes the registry lock, so it may be called from any thread.
[[nodiscard]] std::size_t mem_bus_port_count(std::string_view name);

}  // namespace cdli::can::detail
