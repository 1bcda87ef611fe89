// SPDX-License-Identifier: Apache-2.0
// The loopback UDP multicast bus, including the 10-node 1 kHz load test.
//
// ctest runs each test in its own process, possibly in parallel with the release and the
// ASan build of the same test, so every process uses its own multicast group (derived from
// all 22 bits of the pid) and every test its own port: no test can see another's frames.

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/can.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "can/can_backends.hpp"
#include "can/udp_socket.hpp"

namespace cdli::can {
namespace {

constexpr std::uint8_t kFdLens[] = {0U, 1U, 2U, 3U, 4U, 5U, 6U, 7U, 8U, 12U, 16U, 20U, 24U, 32U, 48U, 64U};

// 239.0.0.0/8 is administratively scoped; the bus's TTL 0 keeps it on the host anyway. The low
// 24 bits of the pid go into the last three octets: pid_max is at most 2^22 (4194304), so two
// live processes never share a group. Multicast addresses have no network or broadcast
// address, so octets of 0 or 255 (e.g. 239.0.1.255) are ordinary groups.
std::string test_group() {
  const auto pid = static_cast<std::uint32_t>(::getpid());
  return "239." + std::to_string((pid >> 16U) & 0xFFU) + "." + std::to_string((pid >> 8U) & 0xFFU) + "." +
         std::to_string(pid & 0xFFU);
}

// Sum over CPUs of /proc/net/softnet_stat's second column: packets the kernel dropped because a
// CPU's input backlog (netdev_max_backlog) was full. Loopback datagrams pass through that
// backlog before any socket sees them, so such drops are invisible to SO_RXQ_OVFL. Host-wide,
// so a delta is an upper bound on what this test lost there. 0 when the file is unreadable.
std::uint64_t softnet_dropped() {
  std::ifstream in("/proc/net/softnet_stat");
  std::uint64_t total = 0U;
  std::string processed;
  std::string dropped;
  std::string rest;
  while (in >> processed >> dropped && std::getline(in, rest)) {
    total += std::stoull(dropped, nullptr, 16);
  }
  return total;
}

// One port per test so tests run back to back in one process never share a bus.
enum TestPort : std::uint16_t {
  kPortRoundTripFd = 47701U,
  kPortRoundTripClassic,
  kPortOwn,
  kPortFilters,
  kPortInvalidTx,
  kPortMalformed,
  kPortEmpty,
  kPortName,
  kPortFactory,
  kPortOverflow,
  kPortLoad,
  kPortSkipCap,
  kPortRcvBuf,
  kPortBurst,
};

std::unique_ptr<CanPort> open_udp(TestPort port) {
  OpenResult r = open_udp_bus(test_group(), port);
  EXPECT_NE(r.port, nullptr) << r.error;
  return std::move(r.port);
}

Frame make_frame(std::uint32_t id, std::uint8_t len, std::uint8_t flags, std::uint8_t seed = 0U) {
  Frame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::uint8_t i = 0U; i < len; ++i) {
    f.data[i] = static_cast<std::uint8_t>((i * 7U) + seed + 1U);
  }
  return f;
}

void expect_same_frame(const Frame& sent, const Frame& got) {
  EXPECT_EQ(got.id, sent.id);
  EXPECT_EQ(got.len, sent.len);
  EXPECT_EQ(got.flags, sent.flags);
  for (std::size_t i = 0U; i < kMaxFdLen; ++i) {
    const std::uint8_t want = (i < sent.len) ? sent.data[i] : 0U;
    EXPECT_EQ(got.data[i], want) << "byte " << i << " of a " << int{sent.len} << "-byte frame";
  }
}

// Loopback delivery is normally done before sendto() returns, but softirq work may be
// deferred on a loaded machine, so a single-frame receive polls briefly.
PortStatus receive_within(CanPort& port, Frame& f, std::chrono::milliseconds limit = std::chrono::milliseconds(2000)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  for (;;) {
    const PortStatus s = port.receive(f);
    if ((s != PortStatus::kWouldBlock) || (std::chrono::steady_clock::now() >= deadline)) {
      return s;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

// Gives in-flight datagrams time to land before asserting that nothing arrived.
void settle() {
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
}

TEST(UdpBus, RoundTripsEveryFdLengthWithEveryFlagCombination) {
  auto a = open_udp(kPortRoundTripFd);
  auto b = open_udp(kPortRoundTripFd);
  ASSERT_TRUE(a && b);
  const std::uint8_t flag_sets[] = {kFlagFd, kFlagFd | kFlagBrs, kFlagFd | kFlagEsi, kFlagFd | kFlagBrs | kFlagEsi};
  std::uint64_t n = 0U;
  for (const std::uint8_t flags : flag_sets) {
    for (const std::uint8_t len : kFdLens) {
      const Frame sent = make_frame(0x123U, len, flags, len);
      ASSERT_EQ(a->send(sent), PortStatus::kOk);
      Frame got;
      ASSERT_EQ(receive_within(*b, got), PortStatus::kOk);
      expect_same_frame(sent, got);
      ++n;
    }
  }
  EXPECT_EQ(a->counters().tx_frames, n);
  EXPECT_EQ(b->counters().rx_frames, n);
  EXPECT_EQ(b->counters().rx_invalid, 0U);
}

TEST(UdpBus, RoundTripsClassicLengths0To8) {
  auto a = open_udp(kPortRoundTripClassic);
  auto b = open_udp(kPortRoundTripClassic);
  ASSERT_TRUE(a && b);
  for (std::uint8_t len = 0U; len <= kMaxClassicLen; ++len) {
    const Frame sent = make_frame(0x7FFU, len, kFlagNone, len);
    ASSERT_EQ(a->send(sent), PortStatus::kOk);
    Frame got;
    ASSERT_EQ(receive_within(*b, got), PortStatus::kOk);
    expect_same_frame(sent, got);
    EXPECT_FALSE(got.is_fd());
  }
}

TEST(UdpBus, EveryOtherNodeReceivesButNeverTheSender) {
  auto a = open_udp(kPortOwn);
  auto b = open_udp(kPortOwn);
  auto c = open_udp(kPortOwn);
  ASSERT_TRUE(a && b && c);
  for (std::uint8_t i = 0U; i < 5U; ++i) {
    ASSERT_EQ(a->send(make_frame(0x10U, 1U, kFlagNone, i)), PortStatus::kOk);
  }
  ASSERT_EQ(b->send(make_frame(0x20U, 1U, kFlagNone)), PortStatus::kOk);
  Frame f;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(receive_within(*b, f), PortStatus::kOk);
    EXPECT_EQ(f.id, 0x10U);
  }
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(receive_within(*c, f), PortStatus::kOk);
  }
  // a's socket got its own five frames too; they must be skipped, leaving only b's.
  ASSERT_EQ(receive_within(*a, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x20U);
  settle();
  EXPECT_EQ(a->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(c->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->counters().rx_frames, 1U);
  EXPECT_EQ(b->counters().rx_frames, 5U);
  EXPECT_EQ(c->counters().rx_frames, 6U);
  EXPECT_EQ(a->counters().rx_invalid, 0U);
}

TEST(UdpBus, ABurstLongerThanTheReceiveBatchArrivesWholeInOrderBetweenTheSendersOwnEchoes) {
  // GIVEN two nodes, each sending 40 frames interleaved (the receiver's own frames loop back
  // to it and are skipped); WHEN the receiver drains its port; THEN it gets the other node's 40
  // frames, in order and intact, although receive() takes up to 16 datagrams per syscall.
  auto a = open_udp(kPortBurst);
  auto b = open_udp(kPortBurst);
  ASSERT_TRUE(a && b);
  for (std::uint8_t i = 0U; i < 40U; ++i) {
    ASSERT_EQ(a->send(make_frame(0x100U + i, 8U, kFlagNone, i)), PortStatus::kOk);
    ASSERT_EQ(b->send(make_frame(0x300U + i, 8U, kFlagNone, i)), PortStatus::kOk);
  }
  Frame f;
  for (std::uint8_t i = 0U; i < 40U; ++i) {
    ASSERT_EQ(receive_within(*b, f), PortStatus::kOk) << "frame " << int{i};
    expect_same_frame(make_frame(0x100U + i, 8U, kFlagNone, i), f);
  }
  settle();
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(b->counters().rx_frames, 40U);
  EXPECT_EQ(b->counters().rx_invalid, 0U);
}

TEST(UdpBus, FiltersPassMatchingIdsAndCountTheRest) {
  auto a = open_udp(kPortFilters);
  auto b = open_udp(kPortFilters);
  ASSERT_TRUE(a && b);
  const Filter filters[] = {{0x100U, 0x7F0U}, {0x321U, 0x7FFU}};
  ASSERT_EQ(b->set_filters(filters, 2U), PortStatus::kOk);
  for (std::uint32_t id = 0x0F0U; id < 0x120U; ++id) {
    ASSERT_EQ(a->send(make_frame(id, 1U, kFlagNone)), PortStatus::kOk);
  }
  ASSERT_EQ(a->send(make_frame(0x321U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x320U, 1U, kFlagNone)), PortStatus::kOk);
  std::vector<std::uint32_t> passed;
  Frame f;
  for (int i = 0; i < 17; ++i) {
    ASSERT_EQ(receive_within(*b, f), PortStatus::kOk) << "after " << passed.size() << " frames";
    passed.push_back(f.id);
  }
  settle();
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  for (std::size_t i = 0U; i < 16U; ++i) {
    EXPECT_EQ(passed[i], 0x100U + i);
  }
  EXPECT_EQ(passed[16], 0x321U);
  EXPECT_EQ(b->counters().rx_filtered, (0x30U - 16U) + 1U);
  EXPECT_EQ(b->counters().rx_frames, 17U);

  // Refused changes leave the previous set in force: 0x200 stays filtered, 0x321 passes.
  Filter too_many[kMaxFilters + 1U]{};  // {0, 0} would accept everything, had it been installed
  EXPECT_EQ(b->set_filters(too_many, kMaxFilters + 1U), PortStatus::kTooManyFilters);
  EXPECT_EQ(b->set_filters(nullptr, 2U), PortStatus::kInvalidFrame);
  ASSERT_EQ(a->send(make_frame(0x200U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x321U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(receive_within(*b, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x321U);
  EXPECT_EQ(b->counters().rx_filtered, (0x30U - 16U) + 2U);
  ASSERT_EQ(b->set_filters(nullptr, 0U), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x555U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(receive_within(*b, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x555U);
}

TEST(UdpBus, InvalidFramesAreRefusedAndCounted) {
  auto a = open_udp(kPortInvalidTx);
  auto b = open_udp(kPortInvalidTx);
  ASSERT_TRUE(a && b);
  const Frame bad[] = {
      make_frame(0x100U, 9U, kFlagFd),    // 9 is not an FD length
      make_frame(0x100U, 63U, kFlagFd),   // nor is 63
      make_frame(0x800U, 8U, kFlagNone),  // beyond 11 bits
      make_frame(0x100U, 8U, kFlagBrs),   // BRS needs FD
      make_frame(0x100U, 8U, kFlagEsi),   // ESI needs FD
      make_frame(0x100U, 9U, kFlagNone),  // classic carries at most 8
  };
  for (const Frame& f : bad) {
    EXPECT_EQ(a->send(f), PortStatus::kInvalidFrame) << "id " << f.id << " len " << int{f.len};
  }
  EXPECT_EQ(a->counters().tx_invalid, std::size(bad));
  EXPECT_EQ(a->counters().tx_frames, 0U);
  settle();
  Frame got;
  EXPECT_EQ(b->receive(got), PortStatus::kWouldBlock);
}

// A foreign sender on the group: datagrams that are not one valid canfd_frame are dropped
// and counted, and do not hide the valid frame behind them.
TEST(UdpBus, MalformedDatagramsAreDroppedAndCounted) {
  auto rx = open_udp(kPortMalformed);
  ASSERT_TRUE(rx);
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  in_addr lo{};
  lo.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof(lo)), 0) << std::strerror(errno);
  const int ttl = 0;
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)), 0) << std::strerror(errno);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(kPortMalformed);
  ASSERT_EQ(::inet_pton(AF_INET, test_group().c_str(), &dst.sin_addr), 1);

  auto send_raw = [&](const void* p, std::size_t n) {
    const ssize_t sent = ::sendto(fd, p, n, 0, reinterpret_cast<const sockaddr*>(&dst), sizeof(dst));
    EXPECT_EQ(sent, static_cast<ssize_t>(n)) << std::strerror(errno);
  };
  auto good = [] {
    canfd_frame cf{};
    cf.can_id = 0x123U;
    cf.len = 12U;
    cf.flags = CANFD_BRS | 0x04U;  // 0x04 = CANFD_FDF, the wire format's FD marker
    for (std::uint8_t i = 0U; i < 12U; ++i) {
      cf.data[i] = static_cast<std::uint8_t>(0xA0U + i);
    }
    return cf;
  };

  std::uint8_t bytes[sizeof(canfd_frame) + 1U]{};
  send_raw(bytes, 16U);                       // a classic struct can_frame: wrong size
  send_raw(bytes, sizeof(canfd_frame) + 1U);  // one byte too many
  send_raw(bytes, 0U);                        // empty
  canfd_frame cf = good();
  cf.len = 9U;  // not an FD length
  send_raw(&cf, sizeof(cf));
  cf = good();
  cf.can_id = 0x800U;  // beyond 11 bits
  send_raw(&cf, sizeof(cf));
  cf = good();
  cf.can_id = 0x123U | CAN_EFF_FLAG;  // extended frame
  send_raw(&cf, sizeof(cf));
  cf = good();
  cf.len = 8U;
  cf.flags = CANFD_BRS;  // classic (no FDF) with BRS
  send_raw(&cf, sizeof(cf));
  cf = good();
  cf.flags = static_cast<std::uint8_t>(cf.flags | 0x80U);  // unknown flag bit
  send_raw(&cf, sizeof(cf));
  cf = good();
  cf.len = 65U;  // longer than any frame
  send_raw(&cf, sizeof(cf));
  cf = good();
  send_raw(&cf, sizeof(cf));
  ASSERT_EQ(::close(fd), 0);

  Frame f;
  ASSERT_EQ(receive_within(*rx, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_EQ(f.len, 12U);
  EXPECT_EQ(f.flags, kFlagFd | kFlagBrs);
  EXPECT_EQ(f.data[11], 0xABU);
  EXPECT_EQ(f.data[12], 0U);
  EXPECT_EQ(rx->counters().rx_invalid, 9U);
  EXPECT_EQ(rx->counters().rx_frames, 1U);
}

// The kernel drops datagrams when a receiver's socket queue is full; SO_RXQ_OVFL makes
// the loss visible in rx_overflow, so received + overflow accounts for every frame sent, except
// what the softnet backlog dropped before any socket saw it (counted in /proc/net/softnet_stat).
TEST(UdpBus, FullSocketQueueCountsOverflow) {
  auto a = open_udp(kPortOverflow);
  auto b = open_udp(kPortOverflow);
  ASSERT_TRUE(a && b);
  const int rcvbuf = detail::udp_rcvbuf_bytes(*b);
  ASSERT_GT(rcvbuf, 0);
  // A datagram costs more than 512 bytes of the buffer (the sk_buff and its shared info alone
  // do), so 3 * rcvbuf / 512 is at least three times what fits, whatever size was granted.
  const std::uint32_t to_send = 3U * (static_cast<std::uint32_t>(rcvbuf) / 512U);
  // Short pauses let deferred softirq work run, so the loopback device's backlog rarely fills;
  // b's socket queue does.
  const std::uint64_t softnet_before = softnet_dropped();
  std::uint32_t sent = 0U;
  while (sent < to_send) {
    const PortStatus s = a->send(make_frame(0x10U, 8U, kFlagNone));
    if (s == PortStatus::kOk) {
      ++sent;
      if ((sent % 200U) == 0U) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    } else {
      ASSERT_EQ(s, PortStatus::kWouldBlock);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  settle();
  Frame f;
  std::uint64_t held = 0U;
  while (b->receive(f) == PortStatus::kOk) {
    ++held;
  }
  // Drops are reported with the next datagram queued after them: send one more.
  ASSERT_EQ(a->send(make_frame(0x11U, 1U, kFlagNone)), PortStatus::kOk);
  ++sent;
  ASSERT_EQ(receive_within(*b, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x11U);
  const std::uint64_t softnet = softnet_dropped() - softnet_before;
  const PortCounters& c = b->counters();
  const std::uint64_t accounted = c.rx_frames + c.rx_overflow;
  std::printf(
      "[ overflow ] SO_RCVBUF granted %d bytes, held %llu datagrams (~%llu bytes each); sent %u, received "
      "%llu, rx_overflow %llu, softnet backlog drops meanwhile %llu\n",
      rcvbuf, static_cast<unsigned long long>(held),
      static_cast<unsigned long long>((held == 0U) ? 0U : static_cast<std::uint64_t>(rcvbuf) / held), sent,
      static_cast<unsigned long long>(c.rx_frames), static_cast<unsigned long long>(c.rx_overflow),
      static_cast<unsigned long long>(softnet));
  EXPECT_GT(c.rx_overflow, 0U);
  EXPECT_LE(accounted, sent) << "more frames accounted for than were sent";
  // Every frame was received, counted as overflow, or (at most `softnet` of them) dropped in the
  // backlog; with no backlog drops this is exact equality.
  EXPECT_GE(accounted + softnet, sent) << "received " << c.rx_frames << " + overflow " << c.rx_overflow
                                       << " + softnet drops " << softnet << " < sent " << sent;
  EXPECT_EQ(c.rx_invalid, 0U);
}

// receive() drops at most a bounded number of datagrams per call, then says "nothing more this
// cycle" (kWouldBlock) even though more are queued; the next calls continue.
TEST(UdpBus, ReceiveSkipsABoundedNumberOfBadDatagramsPerCall) {
  auto rx = open_udp(kPortSkipCap);
  auto witness = open_udp(kPortSkipCap);
  auto sender = open_udp(kPortSkipCap);
  ASSERT_TRUE(rx && witness && sender);
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0) << std::strerror(errno);
  in_addr lo{};
  lo.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof(lo)), 0) << std::strerror(errno);
  const int ttl = 0;
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)), 0) << std::strerror(errno);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(kPortSkipCap);
  ASSERT_EQ(::inet_pton(AF_INET, test_group().c_str(), &dst.sin_addr), 1);
  constexpr std::uint64_t kBad = 100U;
  const std::uint8_t junk[16] = {};
  for (std::uint64_t i = 0U; i < kBad; ++i) {
    ASSERT_EQ(::sendto(fd, junk, sizeof(junk), 0, reinterpret_cast<const sockaddr*>(&dst), sizeof(dst)),
              static_cast<ssize_t>(sizeof(junk)))
        << std::strerror(errno);
  }
  ASSERT_EQ(::close(fd), 0);
  ASSERT_EQ(sender->send(make_frame(0x77U, 1U, kFlagNone)), PortStatus::kOk);
  // Multicast delivers each datagram to every member in one pass and in order, so once the
  // witness has the good frame (sent last), rx's queue holds all 101.
  Frame f;
  ASSERT_EQ(receive_within(*witness, f), PortStatus::kOk);
  ASSERT_EQ(f.id, 0x77U);
  EXPECT_EQ(witness->counters().rx_invalid, kBad);

  std::uint64_t calls = 0U;
  PortStatus s = PortStatus::kWouldBlock;
  while ((s == PortStatus::kWouldBlock) && (calls < 10U)) {
    const std::uint64_t before = rx->counters().rx_invalid;
    s = rx->receive(f);
    ++calls;
    const std::uint64_t skipped = rx->counters().rx_invalid - before;
    EXPECT_LE(skipped, 32U) << "call " << calls;
    if (s == PortStatus::kWouldBlock) {
      EXPECT_EQ(skipped, 32U) << "call " << calls << " gave up early";
    }
  }
  ASSERT_EQ(s, PortStatus::kOk);
  EXPECT_EQ(f.id, 0x77U);
  EXPECT_EQ(calls, 4U);  // 32 + 32 + 32 skipped, then 4 more and the frame
  EXPECT_EQ(rx->counters().rx_invalid, kBad);
}

// The send socket's options are what keeps a simulated bus on this host: checked on a socket
// made by the very function open_udp_bus() uses.
TEST(UdpBus, SendSocketStaysOnTheHost) {
  sockaddr_in self{};
  std::string error;
  const int fd = detail::open_udp_tx_socket(&self, &error);
  ASSERT_GE(fd, 0) << error;
  int ttl = -1;
  socklen_t len = sizeof(ttl);
  ASSERT_EQ(::getsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, &len), 0) << std::strerror(errno);
  EXPECT_EQ(ttl, 0) << "a multicast TTL above 0 lets frames leave the host";
  in_addr ifaddr{};
  len = sizeof(ifaddr);
  ASSERT_EQ(::getsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &ifaddr, &len), 0) << std::strerror(errno);
  EXPECT_EQ(ntohl(ifaddr.s_addr), INADDR_LOOPBACK);
  int loop = -1;
  len = sizeof(loop);
  ASSERT_EQ(::getsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, &len), 0) << std::strerror(errno);
  EXPECT_EQ(loop, 1) << "without multicast loopback no other node on this host sees a frame";
  EXPECT_EQ(self.sin_family, AF_INET);
  EXPECT_EQ(ntohl(self.sin_addr.s_addr), INADDR_LOOPBACK);
  EXPECT_NE(self.sin_port, 0U);
  const int flags = ::fcntl(fd, F_GETFL);
  EXPECT_NE(flags & O_NONBLOCK, 0);
  const int fd_flags = ::fcntl(fd, F_GETFD);
  EXPECT_NE(fd_flags & FD_CLOEXEC, 0);
  ASSERT_EQ(::close(fd), 0);
}

// The receive buffer is what the kernel granted, read back, not what was asked for.
TEST(UdpBus, ReceiveBufferSizeIsReadBack) {
  sockaddr_in group{};
  group.sin_family = AF_INET;
  group.sin_port = htons(kPortRcvBuf);
  ASSERT_EQ(::inet_pton(AF_INET, test_group().c_str(), &group.sin_addr), 1);
  int granted = 0;
  std::string error;
  const int fd = detail::open_udp_rx_socket(group, &granted, &error);
  ASSERT_GE(fd, 0) << error;
  int now = 0;
  socklen_t len = sizeof(now);
  ASSERT_EQ(::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &now, &len), 0) << std::strerror(errno);
  EXPECT_EQ(granted, now);
  int ovfl = 0;
  len = sizeof(ovfl);
  ASSERT_EQ(::getsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &ovfl, &len), 0) << std::strerror(errno);
  EXPECT_EQ(ovfl, 1);
  ASSERT_EQ(::close(fd), 0);
  std::printf("[ rcvbuf   ] requested %d, granted %d (net.core.rmem_max caps it without CAP_NET_ADMIN)\n",
              detail::kUdpRcvBufRequest, granted);

  auto port = open_udp(kPortRcvBuf);
  ASSERT_TRUE(port);
  EXPECT_EQ(detail::udp_rcvbuf_bytes(*port), granted);
  OpenResult mem = open_mem_bus("not-udp");
  ASSERT_NE(mem.port, nullptr);
  EXPECT_EQ(detail::udp_rcvbuf_bytes(*mem.port), -1);
}

TEST(UdpBus, EmptyBusReturnsWouldBlock) {
  auto a = open_udp(kPortEmpty);
  ASSERT_TRUE(a);
  Frame f;
  EXPECT_EQ(a->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->bus_state(), BusState::kErrorActive);
}

TEST(UdpBus, NameIsTheSpec) {
  auto a = open_udp(kPortName);
  ASSERT_TRUE(a);
  EXPECT_EQ(std::string(a->name()), "udp:" + test_group() + ":" + std::to_string(kPortName));
}

TEST(UdpBus, OpenRejectsGroupsThatAreNotIpv4Multicast) {
  const char* bad[] = {"10.0.0.1", "127.0.0.1", "255.255.255.255", "239.1.2", "239.1.2.3.4", "ff02::1", "bus", ""};
  for (const char* group : bad) {
    const OpenResult r = open_udp_bus(group, 47000U);
    EXPECT_EQ(r.port, nullptr) << group;
    EXPECT_NE(r.error.find(std::string("udp bus ") + group + ":47000"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("multicast"), std::string::npos) << r.error;
  }
  const OpenResult r = open_udp_bus("239.255.0.1", 0U);
  EXPECT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("port 0"), std::string::npos) << r.error;
}

TEST(UdpBus, FactorySpecOpensAWorkingBus) {
  const std::string spec = "udp:" + test_group() + ":" + std::to_string(kPortFactory);
  OpenResult a = open_port(spec);
  OpenResult b = open_port(spec);
  ASSERT_NE(a.port, nullptr) << a.error;
  ASSERT_NE(b.port, nullptr) << b.error;
  ASSERT_EQ(a.port->send(make_frame(0x42U, 3U, kFlagNone)), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(receive_within(*b.port, f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x42U);
}

// --- Load: 10 nodes, 9 frames per 1 ms cycle, 10 s ---------------------------------------
//
// Node 0 is the bridge (setpoint frame), nodes 1..8 the reels (status frames), node 9 only
// listens. Each sender sends one frame per cycle carrying its index and a per-sender
// sequence number, so each receiver detects loss, duplication and reordering per sender.
// Sending and draining happen in this one thread, after each other, paced by absolute
// deadlines: a stalled thread delays the cycles but cannot overrun a socket queue. After a
// stall of more than kMaxCatchUpCycles the schedule restarts from now instead of sending every
// missed cycle back to back (a burst no real node sends); the skipped slots are reported, and
// every frame that was sent must still arrive.

constexpr std::size_t kNodes = 10U;
constexpr std::size_t kSenders = 9U;
constexpr std::uint32_t kCycles = 10000U;
constexpr long kCycleNs = 1000000L;
constexpr long kMaxCatchUpCycles = 3L;

struct SenderProfile {
  std::uint32_t id;
  std::uint8_t len;
  std::uint8_t flags;
};

SenderProfile profile(std::size_t sender) {
  if (sender == 0U) {
    return {0x100U, 64U, static_cast<std::uint8_t>(kFlagFd | kFlagBrs)};  // bridge setpoints
  }
  return {static_cast<std::uint32_t>(0x180U + sender), 16U, static_cast<std::uint8_t>(kFlagFd | kFlagBrs)};
}

std::uint8_t pattern(std::size_t sender, std::uint32_t seq, std::size_t i) {
  return static_cast<std::uint8_t>((static_cast<std::size_t>(seq) * 31U) + (sender * 17U) + i);
}

Frame load_frame(std::size_t sender, std::uint32_t seq) {
  const SenderProfile p = profile(sender);
  Frame f;
  f.id = p.id;
  f.len = p.len;
  f.flags = p.flags;
  f.data[0] = static_cast<std::uint8_t>(sender);
  for (std::size_t b = 0U; b < 4U; ++b) {
    f.data[1U + b] = static_cast<std::uint8_t>(seq >> (8U * b));
  }
  for (std::size_t i = 5U; i < p.len; ++i) {
    f.data[i] = pattern(sender, seq, i);
  }
  return f;
}

struct ReceiverTally {
  std::array<std::uint32_t, kSenders> next_seq{};
  std::uint64_t received{0U};
  std::uint64_t lost{0U};        // sequence jumped ahead
  std::uint64_t duplicated{0U};  // sequence went back (duplicate or reordered)
  std::uint64_t corrupt{0U};     // unknown sender, own frame, wrong id/len/flags/payload
};

void check_frame(std::size_t self, const Frame& f, ReceiverTally& t) {
  ++t.received;
  const std::size_t sender = f.data[0];
  if ((sender >= kSenders) || (sender == self)) {
    ++t.corrupt;
    return;
  }
  const SenderProfile p = profile(sender);
  std::uint32_t seq = 0U;
  for (std::size_t b = 0U; b < 4U; ++b) {
    seq |= static_cast<std::uint32_t>(f.data[1U + b]) << (8U * b);
  }
  bool ok = (f.id == p.id) && (f.len == p.len) && (f.flags == p.flags);
  for (std::size_t i = 5U; ok && (i < p.len); ++i) {
    ok = (f.data[i] == pattern(sender, seq, i));
  }
  if (!ok) {
    ++t.corrupt;
    return;
  }
  std::uint32_t& next = t.next_seq[sender];
  if (seq == next) {
    ++next;
  } else if (seq > next) {
    t.lost += seq - next;
    next = seq + 1U;
  } else {
    ++t.duplicated;
  }
}

void drain(std::vector<std::unique_ptr<CanPort>>& ports, std::array<ReceiverTally, kNodes>& tallies,
           std::uint64_t& io_errors) {
  for (std::size_t n = 0U; n < kNodes; ++n) {
    Frame f;
    for (;;) {
      const PortStatus s = ports[n]->receive(f);
      if (s == PortStatus::kOk) {
        check_frame(n, f, tallies[n]);
      } else {
        if (s != PortStatus::kWouldBlock) {
          ++io_errors;
        }
        break;
      }
    }
  }
}

timespec add_ns(timespec t, long ns) {
  t.tv_nsec += ns;
  while (t.tv_nsec >= 1000000000L) {
    t.tv_nsec -= 1000000000L;
    ++t.tv_sec;
  }
  return t;
}

long diff_ns(const timespec& a, const timespec& b) {
  return ((a.tv_sec - b.tv_sec) * 1000000000L) + (a.tv_nsec - b.tv_nsec);
}

std::uint64_t expected_for(std::size_t node) {
  return static_cast<std::uint64_t>((node < kSenders) ? (kSenders - 1U) : kSenders) * kCycles;
}

TEST(UdpBusLoad, TenNodesNineFramesPerMsFor10s_NoLoss) {
  std::vector<std::unique_ptr<CanPort>> ports;
  for (std::size_t n = 0U; n < kNodes; ++n) {
    ports.push_back(open_udp(kPortLoad));
    ASSERT_TRUE(ports.back()) << "node " << n;
  }
  std::array<ReceiverTally, kNodes> tallies{};
  std::uint64_t sent = 0U;
  std::uint64_t send_retries = 0U;
  std::uint64_t send_failures = 0U;
  std::uint64_t rx_errors = 0U;
  std::uint64_t late_cycles = 0U;
  std::uint64_t skipped_slots = 0U;
  std::uint64_t restarts = 0U;
  long max_late_ns = 0L;

  timespec start{};
  ASSERT_EQ(::clock_gettime(CLOCK_MONOTONIC, &start), 0);
  timespec deadline = start;
  for (std::uint32_t cycle = 0U; cycle < kCycles; ++cycle) {
    for (std::size_t s = 0U; s < kSenders; ++s) {
      const Frame f = load_frame(s, cycle);
      // kWouldBlock is back-pressure, not loss: drain (which frees socket memory) and
      // retry within the cycle, as a node would resend in its next slot.
      PortStatus st = ports[s]->send(f);
      for (int tries = 0; (st == PortStatus::kWouldBlock) && (tries < 1000); ++tries) {
        ++send_retries;
        drain(ports, tallies, rx_errors);
        std::this_thread::sleep_for(std::chrono::microseconds(50));
        st = ports[s]->send(f);
      }
      if (st == PortStatus::kOk) {
        ++sent;
      } else {
        ++send_failures;
      }
    }
    drain(ports, tallies, rx_errors);

    deadline = add_ns(deadline, kCycleNs);
    int rc = 0;
    do {
      rc = ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr);
    } while (rc == EINTR);
    ASSERT_EQ(rc, 0) << std::strerror(rc);
    timespec now{};
    ASSERT_EQ(::clock_gettime(CLOCK_MONOTONIC, &now), 0);
    const long late = diff_ns(now, deadline);
    if (late > kCycleNs) {
      ++late_cycles;  // woke more than a whole cycle late
    }
    if (late > max_late_ns) {
      max_late_ns = late;
    }
    if (late > (kMaxCatchUpCycles * kCycleNs)) {
      // A long stall (preemption, a loaded CI machine): catching up would send the missed
      // cycles' frames as one burst. Restart the schedule instead, as a node's timer would.
      skipped_slots += static_cast<std::uint64_t>(late / kCycleNs);
      ++restarts;
      deadline = now;
    }
  }
  timespec end{};
  ASSERT_EQ(::clock_gettime(CLOCK_MONOTONIC, &end), 0);

  // Datagrams still in flight (deferred softirq work) get a bounded grace period.
  std::uint64_t expected_total = 0U;
  for (std::size_t n = 0U; n < kNodes; ++n) {
    expected_total += expected_for(n);
  }
  const auto grace_end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (;;) {
    drain(ports, tallies, rx_errors);
    std::uint64_t got = 0U;
    for (const ReceiverTally& t : tallies) {
      got += t.received;
    }
    if ((got >= expected_total) || (std::chrono::steady_clock::now() >= grace_end)) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  settle();
  drain(ports, tallies, rx_errors);  // anything beyond the expected count is a duplicate

  std::uint64_t received_total = 0U;
  std::uint64_t lost_total = 0U;
  std::uint64_t dup_total = 0U;
  std::uint64_t corrupt_total = 0U;
  std::uint64_t would_block_total = 0U;
  std::printf(
      "[ load     ] %zu nodes, %zu senders, %u cycles of 1 ms in %.3f s (%llu cycles woke >1 ms late, max "
      "lateness %.3f ms; %llu schedule restarts after >%ld ms stalls skipped %llu cycle slots)\n",
      kNodes, kSenders, kCycles, static_cast<double>(diff_ns(end, start)) / 1e9,
      static_cast<unsigned long long>(late_cycles), static_cast<double>(max_late_ns) / 1e6,
      static_cast<unsigned long long>(restarts), kMaxCatchUpCycles, static_cast<unsigned long long>(skipped_slots));
  std::printf("[ load     ] receive buffer granted: %d bytes per node\n", detail::udp_rcvbuf_bytes(*ports[0]));
  for (std::size_t n = 0U; n < kNodes; ++n) {
    const ReceiverTally& t = tallies[n];
    const PortCounters& c = ports[n]->counters();
    std::printf(
        "[ load     ] node %zu: tx %llu, rx %llu of %llu expected, lost %llu, dup/reordered %llu, corrupt "
        "%llu, rx_invalid %llu, rx_overflow %llu, tx_would_block %llu\n",
        n, static_cast<unsigned long long>(c.tx_frames), static_cast<unsigned long long>(t.received),
        static_cast<unsigned long long>(expected_for(n)), static_cast<unsigned long long>(t.lost),
        static_cast<unsigned long long>(t.duplicated), static_cast<unsigned long long>(t.corrupt),
        static_cast<unsigned long long>(c.rx_invalid), static_cast<unsigned long long>(c.rx_overflow),
        static_cast<unsigned long long>(c.tx_would_block));
    received_total += t.received;
    lost_total += t.lost;
    dup_total += t.duplicated;
    corrupt_total += t.corrupt;
    would_block_total += c.tx_would_block;

    EXPECT_EQ(t.received, expected_for(n)) << "node " << n;
    EXPECT_EQ(c.rx_frames, expected_for(n)) << "node " << n;
    EXPECT_EQ(t.lost, 0U) << "node " << n;
    EXPECT_EQ(t.duplicated, 0U) << "node " << n;
    EXPECT_EQ(t.corrupt, 0U) << "node " << n;
    EXPECT_EQ(c.rx_invalid, 0U) << "node " << n;
    EXPECT_EQ(c.rx_filtered, 0U) << "node " << n;
    EXPECT_EQ(c.io_errors, 0U) << "node " << n;
    EXPECT_EQ(c.tx_frames, (n < kSenders) ? kCycles : 0U) << "node " << n;
    for (std::size_t s = 0U; s < kSenders; ++s) {
      if (s != n) {
        EXPECT_EQ(t.next_seq[s], kCycles) << "node " << n << " from sender " << s;
      }
    }
  }
  std::printf(
      "[ load     ] total: sent %llu, received %llu of %llu expected, lost %llu, dup/reordered %llu, "
      "corrupt %llu, tx_would_block %llu (retried), send failures %llu, receive errors %llu\n",
      static_cast<unsigned long long>(sent), static_cast<unsigned long long>(received_total),
      static_cast<unsigned long long>(expected_total), static_cast<unsigned long long>(lost_total),
      static_cast<unsigned long long>(dup_total), static_cast<unsigned long long>(corrupt_total),
      static_cast<unsigned long long>(would_block_total), static_cast<unsigned long long>(send_failures),
      static_cast<unsigned long long>(rx_errors));
  std::fflush(stdout);
  RecordProperty("frames_sent", std::to_string(sent));
  RecordProperty("frames_received", std::to_string(received_total));
  RecordProperty("frames_expected", std::to_string(expected_total));
  RecordProperty("skipped_cycle_slots", std::to_string(skipped_slots));

  EXPECT_EQ(sent, static_cast<std::uint64_t>(kSenders) * kCycles);
  EXPECT_EQ(send_failures, 0U);
  EXPECT_EQ(rx_errors, 0U);
  EXPECT_EQ(received_total, expected_total);
  EXPECT_EQ(send_retries, would_block_total);
}

}  // namespace
}  // namespace cdli::can
