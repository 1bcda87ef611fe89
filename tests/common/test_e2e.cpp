// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"

using namespace cdli::protocol;

TEST(SeqChecker, FirstFrameSynchronisesThenStepsOfOneAreAccepted) {
  SeqChecker s;
  EXPECT_EQ(s.check(200), SeqVerdict::kAcceptFirst);
  EXPECT_EQ(s.check(201), SeqVerdict::kAccept);
  EXPECT_EQ(s.counters().accepted, 2U);
  EXPECT_EQ(s.counters().lost, 0U);
}

TEST(SeqChecker, DuplicateIsRejectedAndCounted) {
  SeqChecker s;
  (void)s.check(5);
  EXPECT_EQ(s.check(5), SeqVerdict::kDuplicate);
  EXPECT_EQ(s.counters().duplicate, 1U);
  EXPECT_EQ(s.last(), 5U);
}

TEST(SeqChecker, GapInsideWindowIsAcceptedAndLostFramesCounted) {
  SeqChecker s(8U);
  (void)s.check(10);
  EXPECT_EQ(s.check(14), SeqVerdict::kAccept);
  EXPECT_EQ(s.counters().lost, 3U);
}

TEST(SeqChecker, WrapFrom255To0IsInOrder) {
  SeqChecker s;
  (void)s.check(254);
  EXPECT_EQ(s.check(255), SeqVerdict::kAccept);
  EXPECT_EQ(s.check(0), SeqVerdict::kAccept);
  EXPECT_EQ(s.check(1), SeqVerdict::kAccept);
}

TEST(SeqChecker, OlderFrameIsStaleAndDoesNotMoveTheCounter) {
  SeqChecker s;
  (void)s.check(50);
  (void)s.check(51);
  EXPECT_EQ(s.check(49), SeqVerdict::kStale);
  EXPECT_EQ(s.check(30), SeqVerdict::kStale);
  EXPECT_EQ(s.last(), 51U);
  EXPECT_EQ(s.check(52), SeqVerdict::kAccept);
  EXPECT_EQ(s.counters().stale, 2U);
}

TEST(SeqChecker, OneStrayFrameFarAheadNeverResyncs) {
  SeqChecker s(8U, 3U);
  (void)s.check(0);
  EXPECT_EQ(s.check(100), SeqVerdict::kStale);
  EXPECT_EQ(s.check(1), SeqVerdict::kAccept);
  EXPECT_EQ(s.check(150), SeqVerdict::kStale);
  EXPECT_EQ(s.check(2), SeqVerdict::kAccept);
  EXPECT_EQ(s.counters().resync, 0U);
}

TEST(SeqChecker, ThreeConsecutiveFramesOutsideWindowReacquire) {
  SeqChecker s(8U, 3U);
  (void)s.check(0);
  EXPECT_EQ(s.check(100), SeqVerdict::kStale);
  EXPECT_EQ(s.check(101), SeqVerdict::kStale);
  EXPECT_EQ(s.check(102), SeqVerdict::kResync);
  EXPECT_EQ(s.check(103), SeqVerdict::kAccept);
  EXPECT_EQ(s.counters().resync, 1U);
}

namespace {

// GIVEN a sender with an epoch, frames encoded as that sender would.
cdli::can::Frame setpoints(std::uint16_t epoch, std::uint8_t seq) {
  TensionSetpoints m{};
  m.mode = 1;
  m.reel_mask = 0x0F;
  m.tension_N.fill(100.0F);
  m.seq = seq;
  cdli::can::Frame f;
  EXPECT_TRUE(encode(m, 0U, epoch, f).ok());
  return f;
}

HostHeartbeat heartbeat(std::uint16_t epoch, std::uint8_t seq) {
  HostHeartbeat h{};
  h.epoch = epoch;
  h.seq = seq;
  return h;
}

// Receiver: accepts a setpoint frame only under the announced epoch and the sequence rules.
struct Receiver {
  E2eStream stream;
  int crc_errors = 0;
  bool on_heartbeat(const cdli::can::Frame& f) {
    HostHeartbeat h{};
    std::uint8_t node = 0;
    if (!decode(f, 0U, h, node).ok()) return false;
    (void)stream.announce_epoch(h.epoch);
    return true;
  }
  bool on_setpoints(const cdli::can::Frame& f) {
    if (!stream.epoch_known()) return false;
    TensionSetpoints m{};
    std::uint8_t node = 0;
    const CodecResult r = decode(f, stream.epoch(), m, node);
    if (r.status == CodecStatus::kBadCrc) {
      ++crc_errors;
      return false;
    }
    return r.ok() && accepted(stream.check(m.seq));
  }
};

cdli::can::Frame hb_frame(std::uint16_t epoch, std::uint8_t seq) {
  cdli::can::Frame f;
  EXPECT_TRUE(encode(heartbeat(epoch, seq), 0U, 0U, f).ok());
  return f;
}

}  // namespace

TEST(E2eEpoch, NoImplicitEpochFrameIsAcceptedBeforeTheSendersHeartbeat) {
  Receiver r;
  EXPECT_FALSE(r.on_setpoints(setpoints(0x1111, 0)));
  ASSERT_TRUE(r.on_heartbeat(hb_frame(0x1111, 0)));
  EXPECT_TRUE(r.on_setpoints(setpoints(0x1111, 1)));
}

TEST(E2eEpoch, RestartedBridgeIsNotLockedOutAndOldFramesAreNeverAccepted) {
  // GIVEN a receiver synchronised on a bridge at seq 200 of epoch A
  Receiver r;
  ASSERT_TRUE(r.on_heartbeat(hb_frame(0xAAAA, 0)));
  for (std::uint8_t s = 190; s <= 200; ++s) ASSERT_TRUE(r.on_setpoints(setpoints(0xAAAA, s)));
  const cdli::can::Frame old_frame = setpoints(0xAAAA, 201);
  // WHEN the bridge restarts with epoch B and its counter at 0
  EXPECT_FALSE(r.on_setpoints(setpoints(0xBBBB, 0))) << "before its heartbeat, B's frames fail the CRC";
  ASSERT_TRUE(r.on_heartbeat(hb_frame(0xBBBB, 0)));
  // THEN its new sequence is accepted at once, and a delayed frame of epoch A is not
  EXPECT_TRUE(r.on_setpoints(setpoints(0xBBBB, 1)));
  EXPECT_TRUE(r.on_setpoints(setpoints(0xBBBB, 2)));
  EXPECT_FALSE(r.on_setpoints(old_frame));
  EXPECT_EQ(r.crc_errors, 2);
  EXPECT_EQ(r.stream.counters().epoch_changes, 1U);
}

TEST(E2eDataId, EachSenderHasItsOwnDataIdSoAForgedSenderFieldFailsTheCrc) {
  EStop e{};
  e.sender = static_cast<std::uint8_t>(Sender::kDashboard);
  e.reason = 1;
  e.platform_mask = 0xFF;
  e.epoch = 0x4242;
  cdli::can::Frame f;
  ASSERT_TRUE(encode(e, 0U, 0U, f).ok());
  EStop out{};
  std::uint8_t node = 0;
  ASSERT_TRUE(decode(f, 0U, out, node).ok());
  f.data[0] = static_cast<std::uint8_t>(Sender::kBridge);  // same bytes, claimed by another sender
  EXPECT_EQ(decode(f, 0U, out, node).status, CodecStatus::kBadCrc);
}

TEST(E2eDataId, TwoSendersKeepIndependentSequences) {
  E2eStream bridge;
  E2eStream dashboard;
  (void)bridge.announce_epoch(1);
  (void)dashboard.announce_epoch(2);
  EXPECT_TRUE(accepted(bridge.check(10)));
  EXPECT_TRUE(accepted(dashboard.check(0)));
  EXPECT_TRUE(accepted(bridge.check(11)));
  EXPECT_TRUE(accepted(dashboard.check(1)));
  EXPECT_EQ(bridge.counters().stale + dashboard.counters().stale, 0U);
}
