// SPDX-License-Identifier: Apache-2.0
// Bad input on the receive path: every malformed, corrupted or stale frame is rejected and
// counted, and never changes what the receiver holds.
#include <gtest/gtest.h>

#include "cdli/protocol/receive.hpp"

using namespace cdli::protocol;
using cdli::can::Frame;

namespace {

constexpr std::uint16_t kEpoch = 0x2468;

Frame status_frame(std::uint8_t seq, float tension_N = 500.0F) {
  ReelStatus s{};
  s.tension_N = tension_N;
  s.seq = seq;
  Frame f;
  EXPECT_TRUE(encode(s, 2U, kEpoch, f).ok());
  return f;
}

Frame heartbeat_frame(std::uint16_t epoch) {
  NodeHeartbeat h{};
  h.epoch = epoch;
  Frame f;
  EXPECT_TRUE(encode(h, 2U, 0U, f).ok());
  return f;
}

struct Node {
  E2eStream hb_stream;
  E2eStream status_stream;
  RxStats stats;
  ReelStatus held{};
  bool heartbeat(const Frame& f) {
    NodeHeartbeat h{};
    std::uint8_t n = 0;
    if (!receive(f, hb_stream, stats, h, n)) return false;
    (void)status_stream.announce_epoch(h.epoch);
    return true;
  }
  bool status(const Frame& f) {
    std::uint8_t n = 0;
    return receive(f, status_stream, stats, held, n);
  }
};

}  // namespace

TEST(Receive, ImplicitEpochFrameBeforeHeartbeatIsCountedAsNoEpoch) {
  Node n;
  EXPECT_FALSE(n.status(status_frame(0)));
  EXPECT_EQ(n.stats.no_epoch, 1U);
  ASSERT_TRUE(n.heartbeat(heartbeat_frame(kEpoch)));
  EXPECT_TRUE(n.status(status_frame(1)));
  EXPECT_FLOAT_EQ(n.held.tension_N, 500.0F);
}

TEST(Receive, WrongDlcUnknownIdBadCrcStaleAndDuplicateAreEachRejectedAndCounted) {
  Node n;
  ASSERT_TRUE(n.heartbeat(heartbeat_frame(kEpoch)));
  ASSERT_TRUE(n.status(status_frame(10, 700.0F)));

  Frame wrong_dlc = status_frame(11, 1.0F);
  wrong_dlc.len = 12;
  EXPECT_FALSE(n.status(wrong_dlc));
  Frame unknown = status_frame(11, 1.0F);
  unknown.id = 0x0FF;
  EXPECT_FALSE(n.status(unknown));
  Frame corrupt = status_frame(11, 1.0F);
  corrupt.data[3] ^= 0x10U;
  EXPECT_FALSE(n.status(corrupt));
  Frame classic = status_frame(11, 1.0F);
  classic.flags = 0;
  classic.len = 8;
  EXPECT_FALSE(n.status(classic));
  EXPECT_FALSE(n.status(status_frame(10, 1.0F)));  // duplicate
  EXPECT_FALSE(n.status(status_frame(5, 1.0F)));   // stale

  EXPECT_EQ(n.stats.wrong_dlc, 1U);
  EXPECT_EQ(n.stats.unknown_id, 1U);
  EXPECT_EQ(n.stats.bad_crc, 1U);
  EXPECT_EQ(n.stats.wrong_format, 1U);
  EXPECT_EQ(n.stats.duplicate, 1U);
  EXPECT_EQ(n.stats.stale, 1U);
  EXPECT_EQ(n.stats.rejected(), 6U);
  // THEN nothing rejected reached the receiver's state
  EXPECT_FLOAT_EQ(n.held.tension_N, 700.0F);
  EXPECT_TRUE(n.status(status_frame(11, 800.0F)));
  EXPECT_FLOAT_EQ(n.held.tension_N, 800.0F);
}

TEST(Receive, AFrameOfTheOldEpochAfterARestartIsABadCrc) {
  Node n;
  ASSERT_TRUE(n.heartbeat(heartbeat_frame(kEpoch)));
  ASSERT_TRUE(n.status(status_frame(0)));
  ASSERT_TRUE(n.heartbeat(heartbeat_frame(kEpoch + 1U)));
  EXPECT_FALSE(n.status(status_frame(1)));  // protected with the old epoch
  EXPECT_EQ(n.stats.bad_crc, 1U);
}

TEST(Receive, EStopIsActedOnWithoutAnyPriorHeartbeat) {
  EStop e{};
  e.sender = static_cast<std::uint8_t>(Sender::kDashboard);
  e.reason = 1;
  e.platform_mask = 0xFF;
  e.epoch = 0x0BAD;
  Frame f;
  ASSERT_TRUE(encode(e, 0U, 0U, f).ok());
  E2eStream s;
  RxStats st;
  EStop out{};
  std::uint8_t node = 0;
  EXPECT_TRUE(receive(f, s, st, out, node));
  EXPECT_EQ(out.reason, 1U);
  EXPECT_FALSE(receive(f, s, st, out, node)) << "the same frame again is a duplicate";
  EXPECT_EQ(st.duplicate, 1U);
}

// The reel's watchdog counters in its heartbeat, against the byte layout of docs/protocol.md
// read by hand (little-endian from byte 13), then the counters' malformed cases.
TEST(Receive, HeartbeatWatchdogCountersSitAtTheirDocumentedBytesAndRoundTrip) {
  NodeHeartbeat h{};
  h.epoch = kEpoch;
  h.uptime_s = 0x0102U;
  h.host_timeouts = 0xA1B2U;
  h.period_misses = 0x0C0DU;
  h.rx_errors = 0xFFFFU;  // saturated
  h.wdg_withheld = 0x7EU;
  h.reset_cause = 3U;  // watchdog
  h.seq = 9U;
  Frame f;
  ASSERT_TRUE(encode(h, 5U, 0U, f).ok());
  EXPECT_EQ(f.id, 0x605U);
  ASSERT_EQ(f.len, 24U);
  EXPECT_EQ(f.data[11], 0x02U);
  EXPECT_EQ(f.data[12], 0x01U);
  EXPECT_EQ(f.data[13], 0xB2U);
  EXPECT_EQ(f.data[14], 0xA1U);
  EXPECT_EQ(f.data[15], 0x0DU);
  EXPECT_EQ(f.data[16], 0x0CU);
  EXPECT_EQ(f.data[17], 0xFFU);
  EXPECT_EQ(f.data[18], 0xFFU);
  EXPECT_EQ(f.data[19], 0x7EU);
  EXPECT_EQ(f.data[20], 0x03U);
  EXPECT_EQ(f.data[21], 9U);
  Node n;
  NodeHeartbeat out{};
  std::uint8_t node = 0;
  ASSERT_TRUE(receive(f, n.hb_stream, n.stats, out, node));
  EXPECT_EQ(node, 5U);
  EXPECT_EQ(out.host_timeouts, 0xA1B2U);
  EXPECT_EQ(out.period_misses, 0x0C0DU);
  EXPECT_EQ(out.rx_errors, 0xFFFFU);
  EXPECT_EQ(out.wdg_withheld, 0x7EU);
  EXPECT_EQ(out.reset_cause, 3U);
}

TEST(Receive, HeartbeatOfTheOldSixteenByteLayoutAndAResetCauseBeyondItsRangeAreRejectedAndCounted) {
  Node n;
  NodeHeartbeat out{};
  out.host_timeouts = 42U;  // what the receiver held before
  std::uint8_t node = 0;
  // A node with the previous firmware sends 16 bytes: a wrong DLC, never half-decoded.
  Frame old = heartbeat_frame(kEpoch);
  old.len = 16;
  EXPECT_FALSE(receive(old, n.hb_stream, n.stats, out, node));
  EXPECT_EQ(n.stats.wrong_dlc, 1U);
  // reset_cause is 0..5: a raw 6 with a valid CRC is out of range.
  NodeHeartbeat h{};
  h.epoch = kEpoch;
  h.reset_cause = 5U;
  Frame f;
  ASSERT_TRUE(encode(h, 2U, 0U, f).ok());
  f.data[20] = 6U;
  const std::uint16_t crc = e2e_crc(spec(MsgId::NodeHeartbeat), f, kEpoch);
  f.data[22] = static_cast<std::uint8_t>(crc & 0xFFU);
  f.data[23] = static_cast<std::uint8_t>(crc >> 8U);
  EXPECT_FALSE(receive(f, n.hb_stream, n.stats, out, node));
  EXPECT_EQ(n.stats.out_of_range, 1U);
  EXPECT_EQ(n.stats.accepted, 0U);
  EXPECT_EQ(out.host_timeouts, 42U) << "a rejected heartbeat changes nothing the receiver holds";
}
