// SPDX-License-Identifier: Apache-2.0
// The in-process bus and the spec factory. The mem bus is synchronous, so every frame is
// in the receivers' rings when send() returns and no test here waits.

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "can/can_backends.hpp"
#include "can/mem_bus_internal.hpp"

namespace cdli::can {
namespace {

constexpr std::uint8_t kFdLens[] = {0U, 1U, 2U, 3U, 4U, 5U, 6U, 7U, 8U, 12U, 16U, 20U, 24U, 32U, 48U, 64U};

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

std::unique_ptr<CanPort> open_mem(const char* name) {
  OpenResult r = open_mem_bus(name);
  EXPECT_NE(r.port, nullptr) << r.error;
  return std::move(r.port);
}

TEST(MemBus, RoundTripsEveryFdLengthWithEveryFlagCombination) {
  auto a = open_mem("rt-fd");
  auto b = open_mem("rt-fd");
  ASSERT_TRUE(a && b);
  const std::uint8_t flag_sets[] = {kFlagFd, kFlagFd | kFlagBrs, kFlagFd | kFlagEsi, kFlagFd | kFlagBrs | kFlagEsi};
  std::uint64_t n = 0U;
  for (const std::uint8_t flags : flag_sets) {
    for (const std::uint8_t len : kFdLens) {
      const Frame sent = make_frame(0x123U, len, flags, len);
      ASSERT_EQ(a->send(sent), PortStatus::kOk);
      Frame got;
      ASSERT_EQ(b->receive(got), PortStatus::kOk);
      expect_same_frame(sent, got);
      ++n;
    }
  }
  Frame none;
  EXPECT_EQ(b->receive(none), PortStatus::kWouldBlock);
  EXPECT_EQ(a->counters().tx_frames, n);
  EXPECT_EQ(b->counters().rx_frames, n);
}

TEST(MemBus, RoundTripsClassicLengths0To8) {
  auto a = open_mem("rt-classic");
  auto b = open_mem("rt-classic");
  ASSERT_TRUE(a && b);
  for (std::uint8_t len = 0U; len <= kMaxClassicLen; ++len) {
    const Frame sent = make_frame(0x7FFU, len, kFlagNone, len);
    ASSERT_EQ(a->send(sent), PortStatus::kOk);
    Frame got;
    ASSERT_EQ(b->receive(got), PortStatus::kOk);
    expect_same_frame(sent, got);
    EXPECT_FALSE(got.is_fd());
  }
}

TEST(MemBus, StaleBytesBeyondLenAreNotDelivered) {
  auto a = open_mem("stale");
  auto b = open_mem("stale");
  ASSERT_TRUE(a && b);
  Frame sent = make_frame(0x10U, 2U, kFlagNone);
  for (std::size_t i = 2U; i < kMaxFdLen; ++i) {
    sent.data[i] = 0xEEU;
  }
  ASSERT_EQ(a->send(sent), PortStatus::kOk);
  Frame got;
  ASSERT_EQ(b->receive(got), PortStatus::kOk);
  expect_same_frame(sent, got);
}

TEST(MemBus, EveryOtherPortReceivesButNeverTheSender) {
  auto a = open_mem("own");
  auto b = open_mem("own");
  auto c = open_mem("own");
  ASSERT_TRUE(a && b && c);
  ASSERT_EQ(a->send(make_frame(0x1U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(b->send(make_frame(0x2U, 1U, kFlagNone)), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(a->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x2U);
  EXPECT_EQ(a->receive(f), PortStatus::kWouldBlock);
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x1U);
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  ASSERT_EQ(c->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x1U);
  ASSERT_EQ(c->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x2U);
  EXPECT_EQ(c->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->counters().rx_frames, 1U);
  EXPECT_EQ(c->counters().rx_frames, 2U);
}

TEST(MemBus, FiltersPassMatchingIdsAndCountTheRest) {
  auto a = open_mem("filt");
  auto b = open_mem("filt");
  ASSERT_TRUE(a && b);
  // 0x100..0x10F by mask, plus exactly 0x321.
  const Filter filters[] = {{0x100U, 0x7F0U}, {0x321U, 0x7FFU}};
  ASSERT_EQ(b->set_filters(filters, 2U), PortStatus::kOk);
  std::vector<std::uint32_t> passed;
  for (std::uint32_t id = 0x0F0U; id < 0x120U; ++id) {
    ASSERT_EQ(a->send(make_frame(id, 1U, kFlagNone)), PortStatus::kOk);
  }
  ASSERT_EQ(a->send(make_frame(0x321U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x320U, 1U, kFlagNone)), PortStatus::kOk);
  Frame f;
  while (b->receive(f) == PortStatus::kOk) {
    passed.push_back(f.id);
  }
  ASSERT_EQ(passed.size(), 17U);
  for (std::size_t i = 0U; i < 16U; ++i) {
    EXPECT_EQ(passed[i], 0x100U + i);
  }
  EXPECT_EQ(passed[16], 0x321U);
  EXPECT_EQ(b->counters().rx_filtered, (0x30U - 16U) + 1U);
  EXPECT_EQ(b->counters().rx_frames, 17U);

  // n == 0 accepts everything again.
  ASSERT_EQ(b->set_filters(nullptr, 0U), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x555U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x555U);
}

// A refused set_filters() must leave the previous set in force, not none and not half of one.
TEST(MemBus, MoreThanMaxFiltersIsRefusedAndTheOldSetSurvives) {
  auto a = open_mem("toomany");
  auto b = open_mem("toomany");
  ASSERT_TRUE(a && b);
  const Filter only_0x123[] = {{0x123U, 0x7FFU}};
  ASSERT_EQ(b->set_filters(only_0x123, 1U), PortStatus::kOk);
  Filter accept_all[kMaxFilters + 1U]{};  // {0, 0} accepts everything, had it been installed
  EXPECT_EQ(b->set_filters(accept_all, kMaxFilters + 1U), PortStatus::kTooManyFilters);
  EXPECT_EQ(b->set_filters(nullptr, 1U), PortStatus::kInvalidFrame);
  EXPECT_EQ(b->set_filters(nullptr, kMaxFilters), PortStatus::kInvalidFrame);

  ASSERT_EQ(a->send(make_frame(0x124U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x123U, 1U, kFlagNone)), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x123U);
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(b->counters().rx_filtered, 1U);

  // Exactly kMaxFilters is allowed and replaces the set.
  ASSERT_EQ(b->set_filters(accept_all, kMaxFilters), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x124U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x124U);
}

// Frames queued under the old filter set are filtered again when they are read, as SocketCAN's
// are: after set_filters() returns, nothing outside the new set comes out.
TEST(MemBus, FilterChangeAlsoAppliesToFramesAlreadyQueued) {
  auto a = open_mem("refilter");
  auto b = open_mem("refilter");
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->send(make_frame(0x050U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x060U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x051U, 1U, kFlagNone)), PortStatus::kOk);
  EXPECT_EQ(b->counters().rx_filtered, 0U);  // all three queued under the open filter
  const Filter filters[] = {{0x060U, 0x7FFU}};
  ASSERT_EQ(b->set_filters(filters, 1U), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x060U);
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(b->counters().rx_filtered, 2U);
  EXPECT_EQ(b->counters().rx_frames, 1U);
}

TEST(MemBus, InvalidFramesAreRefusedAndCounted) {
  auto a = open_mem("invalid");
  auto b = open_mem("invalid");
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
  Frame got;
  EXPECT_EQ(b->receive(got), PortStatus::kWouldBlock);
  EXPECT_EQ(b->counters().rx_frames, 0U);
}

TEST(MemBus, FullRingCountsOverflowAndKeepsTheOldestFrames) {
  auto a = open_mem("overflow");
  auto b = open_mem("overflow");
  ASSERT_TRUE(a && b);
  constexpr std::uint32_t kSent = 1024U + 10U;
  for (std::uint32_t i = 0U; i < kSent; ++i) {
    Frame f = make_frame(0x10U, 4U, kFlagNone);
    f.data[0] = static_cast<std::uint8_t>(i & 0xFFU);
    f.data[1] = static_cast<std::uint8_t>(i >> 8U);
    ASSERT_EQ(a->send(f), PortStatus::kOk);  // the sender is not held back by a slow receiver
  }
  EXPECT_EQ(b->counters().rx_overflow, 10U);
  EXPECT_EQ(a->counters().tx_frames, kSent);
  std::uint32_t next = 0U;
  Frame f;
  while (b->receive(f) == PortStatus::kOk) {
    const std::uint32_t seq = f.data[0] | (static_cast<std::uint32_t>(f.data[1]) << 8U);
    ASSERT_EQ(seq, next);
    ++next;
  }
  EXPECT_EQ(next, 1024U);
  // Drained: there is room again, and the ring wraps correctly.
  ASSERT_EQ(a->send(make_frame(0x11U, 1U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(b->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x11U);
  EXPECT_EQ(b->counters().rx_overflow, 10U);
}

TEST(MemBus, BusesWithDifferentNamesAreIsolated) {
  auto a = open_mem("iso-a");
  auto b = open_mem("iso-b");
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->send(make_frame(0x1U, 0U, kFlagNone)), PortStatus::kOk);
  Frame f;
  EXPECT_EQ(b->receive(f), PortStatus::kWouldBlock);
}

TEST(MemBus, ClosedPortsDetachFromTheBus) {
  ASSERT_EQ(detail::mem_bus_port_count("detach"), 0U);
  auto a = open_mem("detach");
  auto c = open_mem("detach");
  ASSERT_TRUE(a && c);
  {
    auto b = open_mem("detach");
    ASSERT_TRUE(b);
    EXPECT_EQ(detail::mem_bus_port_count("detach"), 3U);
    ASSERT_EQ(a->send(make_frame(0x1U, 0U, kFlagNone)), PortStatus::kOk);
    Frame f;
    ASSERT_EQ(b->receive(f), PortStatus::kOk);
  }
  EXPECT_EQ(detail::mem_bus_port_count("detach"), 2U);
  // b is gone: a frame sent now reaches c exactly once and nobody else (ASan would also catch
  // a dangling receiver).
  ASSERT_EQ(a->send(make_frame(0x2U, 0U, kFlagNone)), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(c->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x1U);
  ASSERT_EQ(c->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x2U);
  EXPECT_EQ(c->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->counters().tx_frames, 2U);
  EXPECT_EQ(c->counters().rx_frames, 2U);

  // With c closed too, a is alone: its frame is counted as sent and lands nowhere.
  c.reset();
  EXPECT_EQ(detail::mem_bus_port_count("detach"), 1U);
  ASSERT_EQ(a->send(make_frame(0x3U, 0U, kFlagNone)), PortStatus::kOk);
  EXPECT_EQ(a->receive(f), PortStatus::kWouldBlock);
  EXPECT_EQ(a->counters().tx_frames, 3U);
  EXPECT_EQ(a->counters().rx_frames, 0U);
  EXPECT_EQ(a->counters().rx_overflow, 0U);
  a.reset();
  // The last port closed removed the bus; a reopened one starts empty and works.
  EXPECT_EQ(detail::mem_bus_port_count("detach"), 0U);
  auto d = open_mem("detach");
  auto e = open_mem("detach");
  ASSERT_TRUE(d && e);
  EXPECT_EQ(detail::mem_bus_port_count("detach"), 2U);
  EXPECT_EQ(e->receive(f), PortStatus::kWouldBlock);
  ASSERT_EQ(d->send(make_frame(0x4U, 0U, kFlagNone)), PortStatus::kOk);
  ASSERT_EQ(e->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x4U);
}

TEST(MemBus, NameIsTheSpecAndStateErrorActive) {
  auto a = open_mem("named");
  ASSERT_TRUE(a);
  EXPECT_STREQ(a->name(), "mem:named");
  EXPECT_EQ(a->bus_state(), BusState::kErrorActive);
  EXPECT_FALSE(open_mem_bus("").error.empty());
}

// --- open_port(): spec parsing -------------------------------------------------------

void expect_spec_error(const std::string& spec, const std::string& detail = {}) {
  const OpenResult r = open_port(spec);
  EXPECT_EQ(r.port, nullptr) << spec;
  EXPECT_NE(r.error.find("\"" + spec + "\""), std::string::npos) << "spec not quoted: " << r.error;
  EXPECT_NE(r.error.find("socketcan:<ifname>"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("udp:<group>:<port>"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("mem:<name>"), std::string::npos) << r.error;
  if (!detail.empty()) {
    EXPECT_NE(r.error.find(detail), std::string::npos) << r.error;
  }
}

TEST(Factory, UnknownOrMalformedSpecsQuoteTheSpecAndListTheValidForms) {
  expect_spec_error("", "unknown backend");
  expect_spec_error("can0", "unknown backend");
  expect_spec_error("vcan:vcan0", "unknown backend");
  expect_spec_error("MEM:x", "unknown backend");
  expect_spec_error("socketcan:", "interface name");
  expect_spec_error("mem:", "bus name");
  expect_spec_error("udp:239.255.0.1", "port");
  expect_spec_error("udp::47000", "group");
  expect_spec_error("udp:239.255.0.1:", "port \"\"");
  expect_spec_error("udp:239.255.0.1:abc", "port \"abc\"");
  expect_spec_error("udp:239.255.0.1:0", "1..65535");
  expect_spec_error("udp:239.255.0.1:65536", "1..65535");
  expect_spec_error("udp:239.255.0.1:+4700", "1..65535");
  expect_spec_error("udp:239.255.0.1:123456", "1..65535");
  expect_spec_error("udp:239.255.0.1:04700", "leading zeros");  // 4700 to some, 2496 (octal) to others
  expect_spec_error("udp:239.255.0.1:00001", "leading zeros");
  expect_spec_error("udp:239.255.0.1: 4700", "1..65535");
}

TEST(Factory, UdpGroupThatIsNotMulticastIsNamedInTheError) {
  OpenResult r = open_port("udp:10.1.2.3:47000");
  EXPECT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("10.1.2.3"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("multicast"), std::string::npos) << r.error;
  r = open_port("udp:239.255.0.256:47000");
  EXPECT_EQ(r.port, nullptr);
  EXPECT_NE(r.error.find("239.255.0.256"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("not an IPv4 address"), std::string::npos) << r.error;
}

TEST(Factory, MemSpecOpensAWorkingBus) {
  OpenResult a = open_port("mem:factory");
  OpenResult b = open_port("mem:factory");
  ASSERT_NE(a.port, nullptr) << a.error;
  ASSERT_NE(b.port, nullptr) << b.error;
  EXPECT_TRUE(a.error.empty());
  ASSERT_EQ(a.port->send(make_frame(0x42U, 3U, kFlagNone)), PortStatus::kOk);
  Frame f;
  ASSERT_EQ(b.port->receive(f), PortStatus::kOk);
  EXPECT_EQ(f.id, 0x42U);
  EXPECT_STREQ(a.port->name(), "mem:factory");
}

}  // namespace
}  // namespace cdli::can
