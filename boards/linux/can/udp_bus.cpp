// SPDX-License-Identifier: Apache-2.0
// SocketCAN frame semantics over loopback UDP multicast, for machines whose kernel has no
// CAN (containers, CI). Every node of a bus joins one multicast group on 127.0.0.1; every
// node sees every frame except its own, as on a SocketCAN bus without recv_own_msgs.
//
// Wire format: each datagram is exactly one Linux struct canfd_frame (72 bytes) in host
// byte order (the datagrams never leave the host, see TTL 0 below):
//   can_id  11-bit identifier; EFF/RTR/ERR bits must be clear
//   len     payload length: 0..8 classic, a valid FD length for FD frames
//   flags   0x04 CANFD_FDF = FD frame (absent = classic), 0x01 CANFD_BRS, 0x02 CANFD_ESI;
//           no other bit may be set
//   data    len bytes of payload; the sender zeroes the rest, the receiver ignores it
//   __res0, __res1 and padding: sent as zero, ignored on receive
// FD-ness is carried by CANFD_FDF (the kernel's own value, defined here when the headers
// predate it) rather than by the datagram size, so one fixed size serves both formats.
// Anything else (wrong size, unknown bits, invalid length/flags) is counted in rx_invalid.
//
// Threading: one port is used by one thread at a time; different ports of the same bus are
// independent sockets and may live in different threads.
// Allocation: only in open_udp_bus(). send() is one syscall. receive() takes up to 16
// datagrams per syscall (recvmmsg) into the port's own buffer and hands them out one per call,
// dropping its own, invalid and filtered ones (at most kMaxSkippedPerReceive per call): a
// node that drains 4-8 frames a cycle from a bus that also loops its own frames back made
// 10-20 syscalls a cycle, the better part of the bridge's compute time.

#include <arpa/inet.h>
#include <linux/can.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "can/can_backends.hpp"
#include "can/rx_batch.hpp"
#include "can/udp_socket.hpp"

namespace cdli::can {
namespace {

// CANFD_FDF came into <linux/can.h> together with CAN XL (Debian 12's 6.1 headers have it);
// older headers lack it, and the wire format must not depend on which headers built it.
#ifdef CANFD_FDF
static_assert(CANFD_FDF == 0x04, "the wire format uses the kernel's CANFD_FDF value");
constexpr std::uint8_t kWireFdf = CANFD_FDF;
#else
constexpr std::uint8_t kWireFdf = 0x04U;  // the kernel's CANFD_FDF value
#endif
constexpr std::uint8_t kWireBrs = CANFD_BRS;
constexpr std::uint8_t kWireEsi = CANFD_ESI;
constexpr std::uint8_t kWireKnownFlags = kWireFdf | kWireBrs | kWireEsi;
constexpr canid_t kIdFlagBits = CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG;

static_assert(sizeof(canfd_frame) == 72U, "one datagram is one 72-byte struct canfd_frame");

// Bounds the datagrams one receive() may drop (own, foreign, malformed, filtered) before it
// returns kWouldBlock, so a flood cannot stretch a control cycle; same policy as SocketCAN.
constexpr int kMaxSkippedPerReceive = 32;

// How long a receiver may stall without loss depends on the granted receive buffer (read back
// in open, see detail::udp_rcvbuf_bytes()): each datagram costs about 830 bytes of it (measured:
// the skb, not just the 72 bytes), so the 8 MiB accounted for the full kUdpRcvBufRequest hold
// about 10000 datagrams, a second of a 9-frames-per-ms bus. Without CAP_NET_ADMIN the request
// is capped at net.core.rmem_max: Debian's default 212992 (accounted 425984) holds about 500
// datagrams, some 55 ms. Raise rmem_max (sysctl) where longer stalls must be survived.

constexpr std::uint32_t kLoopbackHost = INADDR_LOOPBACK;  // 127.0.0.1, host order

void close_fd(int fd) {
  if (fd >= 0) {
    if (::close(fd) != 0) {
      // Linux releases the descriptor even when close() reports an error; nothing to undo.
    }
  }
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { close_fd(fd_); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&&) = delete;
  Fd& operator=(Fd&&) = delete;
  [[nodiscard]] int get() const { return fd_; }
  [[nodiscard]] bool ok() const { return fd_ >= 0; }
  [[nodiscard]] int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

void encode(const Frame& f, canfd_frame& cf) {
  std::memset(&cf, 0, sizeof(cf));
  cf.can_id = f.id;
  cf.len = f.len;
  std::uint8_t flags = 0U;
  if (f.is_fd()) {
    flags = static_cast<std::uint8_t>(flags | kWireFdf);
  }
  if ((f.flags & kFlagBrs) != 0U) {
    flags = static_cast<std::uint8_t>(flags | kWireBrs);
  }
  if ((f.flags & kFlagEsi) != 0U) {
    flags = static_cast<std::uint8_t>(flags | kWireEsi);
  }
  cf.flags = flags;
  std::memcpy(cf.data, f.data, f.len);
}

[[nodiscard]] bool decode(const canfd_frame& cf, Frame& f) {
  if ((cf.can_id & kIdFlagBits) != 0U) {
    return false;  // extended, remote and error frames are not part of this bus
  }
  if ((cf.flags & static_cast<std::uint8_t>(~kWireKnownFlags)) != 0U) {
    return false;
  }
  if (cf.len > kMaxFdLen) {
    return false;
  }
  f.id = cf.can_id;
  f.len = cf.len;
  std::uint8_t flags = kFlagNone;
  if ((cf.flags & kWireFdf) != 0U) {
    flags = static_cast<std::uint8_t>(flags | kFlagFd);
  }
  if ((cf.flags & kWireBrs) != 0U) {
    flags = static_cast<std::uint8_t>(flags | kFlagBrs);
  }
  if ((cf.flags & kWireEsi) != 0U) {
    flags = static_cast<std::uint8_t>(flags | kFlagEsi);
  }
  f.flags = flags;
  std::memcpy(f.data, cf.data, cf.len);
  std::memset(f.data + cf.len, 0, kMaxFdLen - cf.len);
  return is_valid_frame(f);
}

class UdpPort final : public CanPort {
 public:
  UdpPort(int rx_fd, int tx_fd, const sockaddr_in& group, const sockaddr_in& self, int rcvbuf_bytes,
          std::string port_name)
      : rx_fd_(rx_fd),
        tx_fd_(tx_fd),
        group_(group),
        self_(self),
        rcvbuf_bytes_(rcvbuf_bytes),
        name_(std::move(port_name)) {}

  ~UdpPort() override {
    close_fd(rx_fd_);
    close_fd(tx_fd_);
  }

  UdpPort(const UdpPort&) = delete;
  UdpPort& operator=(const UdpPort&) = delete;
  UdpPort(UdpPort&&) = delete;
  UdpPort& operator=(UdpPort&&) = delete;

  [[nodiscard]] PortStatus send(const Frame& frame) override {
    if (!is_valid_frame(frame)) {
      ++counters_.tx_invalid;
      return PortStatus::kInvalidFrame;
    }
    canfd_frame cf;
    encode(frame, cf);
    for (;;) {
      const ssize_t n = ::sendto(tx_fd_, &cf, sizeof(cf), MSG_DONTWAIT | MSG_NOSIGNAL,
                                 reinterpret_cast<const sockaddr*>(&group_), sizeof(group_));
      if (n == static_cast<ssize_t>(sizeof(cf))) {
        ++counters_.tx_frames;
        return PortStatus::kOk;
      }
      if (n >= 0) {
        ++counters_.io_errors;  // a datagram socket never sends part of a datagram
        return PortStatus::kIoError;
      }
      const int err = errno;
      if (err == EINTR) {
        continue;
      }
      if ((err == EAGAIN) || (err == EWOULDBLOCK) || (err == ENOBUFS)) {
        ++counters_.tx_would_block;
        return PortStatus::kWouldBlock;
      }
      ++counters_.io_errors;
      return PortStatus::kIoError;
    }
  }

  [[nodiscard]] PortStatus receive(Frame& frame) override {
    // Loops only over datagrams it drops (own, invalid, filtered), at most
    // kMaxSkippedPerReceive of them; stops when the socket queue is empty, so it never blocks.
    // Our own frames count as skipped too: a node that sends a burst would otherwise read
    // them all back in one call.
    for (int skipped = 0; skipped < kMaxSkippedPerReceive; ++skipped) {
      if (rx_.empty()) {
        const detail::RxBatch::Fill got = rx_.refill(rx_fd_, MSG_TRUNC, true);
        if (got == detail::RxBatch::Fill::kEmpty) {
          return PortStatus::kWouldBlock;
        }
        if (got == detail::RxBatch::Fill::kError) {
          ++counters_.io_errors;
          return PortStatus::kIoError;
        }
      }
      const unsigned i = rx_.take();
      account_drops(rx_.header(i));
      const sockaddr_in& src = rx_.source(i);
      const socklen_t src_len = rx_.header(i).msg_namelen;
      const bool from_ipv4 = (src_len >= sizeof(src)) && (src.sin_family == AF_INET);
      if (from_ipv4 && (src.sin_addr.s_addr == self_.sin_addr.s_addr) && (src.sin_port == self_.sin_port)) {
        continue;  // our own frame, looped back by the group
      }
      // Only loopback senders belong to this bus (TTL 0); anything else is foreign.
      const bool from_loopback = from_ipv4 && ((ntohl(src.sin_addr.s_addr) >> 24U) == 127U);
      // MSG_TRUNC makes msg_len the real datagram size, so oversized ones are seen.
      if (!from_loopback || (rx_.length(i) != static_cast<unsigned>(sizeof(canfd_frame)))) {
        ++counters_.rx_invalid;
        continue;
      }
      Frame f;
      if (!decode(rx_.frame(i), f)) {
        ++counters_.rx_invalid;
        continue;
      }
      if (!filters_.accepts(f.id)) {
        ++counters_.rx_filtered;
        continue;
      }
      frame = f;
      ++counters_.rx_frames;
      return PortStatus::kOk;
    }
    return PortStatus::kWouldBlock;  // skip budget spent: "nothing more this cycle"
  }

  [[nodiscard]] PortStatus set_filters(const Filter* filters, std::size_t n) override {
    return filters_.assign(filters, n);
  }

  // No arbitration or error confinement over UDP: the bus is always error-active.
  [[nodiscard]] BusState bus_state() const override { return BusState::kErrorActive; }
  [[nodiscard]] const PortCounters& counters() const override { return counters_; }
  [[nodiscard]] const char* name() const override { return name_.c_str(); }

  [[nodiscard]] int rcvbuf_bytes() const { return rcvbuf_bytes_; }

 private:
  // SO_RXQ_OVFL attaches the socket's cumulative drop count (datagrams the kernel
  // discarded because the receive queue was full) to each datagram; the increase since the
  // last one is what this port lost to overflow.
  // Drops become visible with the next datagram that is queued after them.
  void account_drops(msghdr& msg) {
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if ((c->cmsg_level == SOL_SOCKET) && (c->cmsg_type == SO_RXQ_OVFL) &&
          (c->cmsg_len >= CMSG_LEN(sizeof(std::uint32_t)))) {
        std::uint32_t drops = 0U;
        std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
        counters_.rx_overflow += static_cast<std::uint32_t>(drops - last_drops_);  // wraps like the kernel's
        last_drops_ = drops;
      }
    }
  }

  int rx_fd_;
  int tx_fd_;
  sockaddr_in group_;
  sockaddr_in self_;  // the send socket's local address: source of our own datagrams
  int rcvbuf_bytes_;  // SO_RCVBUF as granted (read back), see detail::udp_rcvbuf_bytes()
  std::string name_;
  FilterSet filters_{};
  std::uint32_t last_drops_{0U};
  PortCounters counters_{};
  detail::RxBatch rx_{};
};

OpenResult fail(const std::string& where, std::string_view what) {
  OpenResult r;
  r.error = where;
  r.error += ": ";
  r.error.append(what);
  return r;
}

// "what: strerror(err) (hint)", the form every set-up failure is reported in.
std::string errno_message(std::string_view what, int err, std::string_view hint = {}) {
  std::string text(what);
  text += ": ";
  text += std::strerror(err);
  if (!hint.empty()) {
    text += " (";
    text.append(hint);
    text += ")";
  }
  return text;
}

template <typename T>
[[nodiscard]] bool set_opt(int fd, int level, int name, const T& value) {
  return ::setsockopt(fd, level, name, &value, sizeof(value)) == 0;
}

std::string dotted(const in_addr& addr) {
  char text[INET_ADDRSTRLEN] = {};
  if (::inet_ntop(AF_INET, &addr, text, sizeof(text)) == nullptr) {
    return "?";  // cannot happen for AF_INET with a large enough buffer; keeps messages usable
  }
  return text;
}

}  // namespace

namespace detail {

int open_udp_rx_socket(const sockaddr_in& group, int* rcvbuf_bytes, std::string* error) {
  const std::string group_text = dotted(group.sin_addr) + ":" + std::to_string(ntohs(group.sin_port));
  // Every node binds the same group:port, so SO_REUSEPORT is what lets them coexist;
  // multicast datagrams are delivered to each of them, not load-balanced.
  Fd rx(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!rx.ok()) {
    const int err = errno;
    *error = errno_message("socket (receive)", err);
    return -1;
  }
  const int one = 1;
  if (!set_opt(rx.get(), SOL_SOCKET, SO_REUSEADDR, one)) {
    const int err = errno;
    *error = errno_message("setsockopt SO_REUSEADDR", err);
    return -1;
  }
  if (!set_opt(rx.get(), SOL_SOCKET, SO_REUSEPORT, one)) {
    const int err = errno;
    *error = errno_message("setsockopt SO_REUSEPORT", err);
    return -1;
  }
  // SO_RCVBUFFORCE ignores net.core.rmem_max but needs CAP_NET_ADMIN; without it the plain
  // option is capped at rmem_max, and failing both leaves the default size. None of that is
  // an error (a smaller buffer only tolerates shorter stalls), but the outcome is read back so
  // nobody has to guess how long a stall this port survives.
  if (!set_opt(rx.get(), SOL_SOCKET, SO_RCVBUFFORCE, kUdpRcvBufRequest)) {
    if (!set_opt(rx.get(), SOL_SOCKET, SO_RCVBUF, kUdpRcvBufRequest)) {
      // Keeps the default; the read-back below reports it.
    }
  }
  int granted = 0;
  socklen_t granted_len = sizeof(granted);
  if (::getsockopt(rx.get(), SOL_SOCKET, SO_RCVBUF, &granted, &granted_len) != 0) {
    const int err = errno;
    *error = errno_message("getsockopt SO_RCVBUF", err);
    return -1;
  }
  if (!set_opt(rx.get(), SOL_SOCKET, SO_RXQ_OVFL, one)) {
    const int err = errno;
    *error = errno_message("setsockopt SO_RXQ_OVFL (needed to count receive overflow)", err);
    return -1;
  }
  // Binding the group address (not INADDR_ANY) keeps out unicast and other groups' traffic
  // sent to the same port.
  if (::bind(rx.get(), reinterpret_cast<const sockaddr*>(&group), sizeof(group)) != 0) {
    const int err = errno;
    *error = errno_message("bind receive socket to " + group_text, err,
                           err == EADDRINUSE ? "another program holds the port without SO_REUSEPORT" : "");
    return -1;
  }
  ip_mreq mreq{};
  mreq.imr_multiaddr = group.sin_addr;
  mreq.imr_interface.s_addr = htonl(kLoopbackHost);
  if (!set_opt(rx.get(), IPPROTO_IP, IP_ADD_MEMBERSHIP, mreq)) {
    const int err = errno;
    *error = errno_message("join group " + dotted(group.sin_addr) + " on 127.0.0.1 (IP_ADD_MEMBERSHIP)", err,
                           "is the loopback interface up?");
    return -1;
  }
  *rcvbuf_bytes = granted;
  return rx.release();
}

int open_udp_tx_socket(sockaddr_in* self, std::string* error) {
  // Separate from the receive socket, so its ephemeral source port identifies our own
  // datagrams when the group loops them back to us.
  Fd tx(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!tx.ok()) {
    const int err = errno;
    *error = errno_message("socket (send)", err);
    return -1;
  }
  in_addr loopback{};
  loopback.s_addr = htonl(kLoopbackHost);
  if (!set_opt(tx.get(), IPPROTO_IP, IP_MULTICAST_IF, loopback)) {
    const int err = errno;
    *error = errno_message("setsockopt IP_MULTICAST_IF 127.0.0.1", err);
    return -1;
  }
  // TTL 0: the datagram is looped back locally and never transmitted, so no frame of a
  // simulated bus can leave the host whatever the routing table says.
  const int ttl = 0;
  if (!set_opt(tx.get(), IPPROTO_IP, IP_MULTICAST_TTL, ttl)) {
    const int err = errno;
    *error = errno_message("setsockopt IP_MULTICAST_TTL 0", err);
    return -1;
  }
  // Loopback is the only delivery path there is: without it no other node would see a frame.
  const int one = 1;
  if (!set_opt(tx.get(), IPPROTO_IP, IP_MULTICAST_LOOP, one)) {
    const int err = errno;
    *error = errno_message("setsockopt IP_MULTICAST_LOOP 1", err);
    return -1;
  }
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_addr = loopback;
  local.sin_port = 0U;
  if (::bind(tx.get(), reinterpret_cast<const sockaddr*>(&local), sizeof(local)) != 0) {
    const int err = errno;
    *error = errno_message("bind send socket to 127.0.0.1", err);
    return -1;
  }
  socklen_t local_len = sizeof(local);
  if (::getsockname(tx.get(), reinterpret_cast<sockaddr*>(&local), &local_len) != 0) {
    const int err = errno;
    *error = errno_message("getsockname (send socket)", err);
    return -1;
  }
  if ((local_len != sizeof(local)) || (local.sin_family != AF_INET) || (local.sin_port == 0U)) {
    *error = "send socket has no IPv4 source address after bind";
    return -1;
  }
  *self = local;
  return tx.release();
}

int udp_rcvbuf_bytes(const CanPort& port) {
  const auto* const udp = dynamic_cast<const UdpPort*>(&port);
  return (udp == nullptr) ? -1 : udp->rcvbuf_bytes();
}

}  // namespace detail

OpenResult open_udp_bus(std::string_view group, std::uint16_t port) {
  std::string where = "udp bus ";
  where.append(group);
  where += ":";
  where += std::to_string(port);

  const std::string group_text(group);
  in_addr group_addr{};
  if (::inet_pton(AF_INET, group_text.c_str(), &group_addr) != 1) {
    return fail(where, "group \"" + group_text +
                           "\" is not an IPv4 address (use a multicast group in 224.0.0.0/4, e.g. 239.255.0.1)");
  }
  if (!IN_MULTICAST(ntohl(group_addr.s_addr))) {
    return fail(where,
                "group " + group_text +
                    " is not an IPv4 multicast address (use a multicast group in 224.0.0.0/4, e.g. 239.255.0.1)");
  }
  if (port == 0U) {
    return fail(where, "port 0 is not a bus port (use a fixed port in 1..65535, e.g. 47000)");
  }

  sockaddr_in group_sa{};
  group_sa.sin_family = AF_INET;
  group_sa.sin_addr = group_addr;
  group_sa.sin_port = htons(port);

  std::string error;
  int rcvbuf_bytes = 0;
  Fd rx(detail::open_udp_rx_socket(group_sa, &rcvbuf_bytes, &error));
  if (!rx.ok()) {
    return fail(where, error);
  }
  sockaddr_in self{};
  Fd tx(detail::open_udp_tx_socket(&self, &error));
  if (!tx.ok()) {
    return fail(where, error);
  }

  std::string port_name = "udp:";
  port_name.append(group);
  port_name += ":";
  port_name += std::to_string(port);

  OpenResult result;
  result.port = std::make_unique<UdpPort>(rx.get(), tx.get(), group_sa, self, rcvbuf_bytes, std::move(port_name));
  // Ownership of both descriptors moved into the port.
  static_cast<void>(rx.release());
  static_cast<void>(tx.release());
  return result;
}

}  // namespace cdli::can
