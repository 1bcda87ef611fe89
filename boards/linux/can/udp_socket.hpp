// SPDX-License-Identifier: Apache-2.0
#pragma once
// The UDP bus's socket set-up, separate from the port so tests can check the safety-relevant
// socket options with getsockopt() on exactly the sockets the port uses. Not part of the
// CanPort interface.

#include <netinet/in.h>

#include <string>

#include "cdli/can/can_port.hpp"

namespace cdli::can::detail {

// What the receive socket asks for. The kernel accounts twice the request (bookkeeping
// overhead) and grants it in full only with CAP_NET_ADMIN (SO_RCVBUFFORCE); otherwise the
// request is capped at net.core.rmem_max (Debian's default 212992), so the granted size is read
// back rather than assumed.
inline constexpr int kUdpRcvBufRequest = 4 * 1024 * 1024;

// Receive socket of a bus node: bound to group:port with SO_REUSEADDR/SO_REUSEPORT, member of
// the group on 127.0.0.1, SO_RXQ_OVFL on, non-blocking, close-on-exec. On success returns the
// descriptor and stores the granted SO_RCVBUF (as getsockopt reports it, bookkeeping included)
// in *rcvbuf_bytes; on failure returns -1 and describes the failed step and its fix in *error.
[[nodiscard]] int open_udp_rx_socket(const sockaddr_in& group, int* rcvbuf_bytes, std::string* error);

// Send socket of a bus node: IP_MULTICAST_IF 127.0.0.1, IP_MULTICAST_TTL 0 (no datagram can
// leave the host), IP_MULTICAST_LOOP 1 (the other nodes are on this host), bound to an
// ephemeral port on 127.0.0.1, non-blocking, close-on-exec. On success returns the descriptor
// and stores its local address (the source of our own datagrams) in *self; on failure -1 and
// *error as above.
[[nodiscard]] int open_udp_tx_socket(sockaddr_in* self, std::string* error);

// The SO_RCVBUF granted to a port opened by open_udp_bus() (bookkeeping included, so about
// twice the payload it holds); -1 when `port` is not a UDP bus port.
[[nodiscard]] int udp_rcvbuf_bytes(const CanPort& port);

}  // namespace cdli::can::detail
