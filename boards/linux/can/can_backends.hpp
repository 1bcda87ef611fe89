// SPDX-License-Identifier: Apache-2.0
#pragma once
// CanPort backends for Linux, chosen by a spec string:
//   socketcan:<ifname>          AF_CAN raw socket, CAN FD frames, error frames (e.g. socketcan:vcan0)
//   udp:<group>:<port>          SocketCAN frame semantics over loopback UDP multicast (TTL 0)
//   mem:<name>                  in-process bus for deterministic lockstep tests (single thread)
// Opening allocates; send/receive never do.

#include <memory>
#include <string>
#include <string_view>

#include "cdli/can/can_port.hpp"

namespace cdli::can {

struct OpenResult {
  std::unique_ptr<CanPort> port;  // null on failure
  std::string error;              // names the interface and the fix when port is null
};

[[nodiscard]] OpenResult open_port(std::string_view spec);

// The backends, also usable directly.
[[nodiscard]] OpenResult open_socketcan(std::string_view ifname);
[[nodiscard]] OpenResult open_udp_bus(std::string_view group, std::uint16_t port);
[[nodiscard]] OpenResult open_mem_bus(std::string_view name);

}  // namespace cdli::can
