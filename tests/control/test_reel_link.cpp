// SPDX-License-Identifier: Apache-2.0
// ReelLink against fake reels that encode their frames by hand with the codec: statuses,
// heartbeats and the F/T node decoded and aged; the bridge's heartbeat, setpoints and commands
// as a reel decodes them; corrupted, stale, duplicate, foreign-epoch and malformed frames
// rejected, counted by reason, and never acted on.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cdli/control/reel_link.hpp"
#include "common.hpp"

using namespace cdli;
using namespace cdli::control;
using namespace cdli::control::testing;
using protocol::ReelState;

namespace {

constexpr std::uint16_t kEpoch = 0x1234;

struct Rig {
  std::unique_ptr<can::CanPort> host;
  FakeReels reels;
  ReelLink link;
  explicit Rig(const std::string& bus)
      : host(can::open_port(bus).port),
        reels(bus, 0, 4, 0x7000),
        link(*host, ReelLinkConfig{0, 0, 4, true, false, kEpoch}) {}
  // Every frame the link sent since the last call, decoded as T under the bridge's epoch.
  template <typename T>
  bool next(T& out, std::uint8_t& node) {
    can::Frame f;
    while (reels.port().receive(f) == can::PortStatus::kOk) {
      if (protocol::classify(f.id).id == T::kId) return protocol::decode(f, kEpoch, out, node).ok();
    }
    return false;
  }
};

}  // namespace

TEST(ReelLink, RoundTrip_StatusesHeartbeatsAndTheFtNodeAreDecodedAndAged) {
  Rig r("mem:ctl-rl-rt");
  r.reels.heartbeats();
  for (std::uint8_t n = 0; n < 4; ++n) r.reels.status(n, 3.0 + 0.1 * n, 100.0F + 10.0F * n, ReelState::kIdle);
  protocol::NodeHeartbeat hb{};
  hb.epoch = 0x0F0F;
  ASSERT_TRUE(r.reels.send(hb, protocol::kFtNode, 0U));
  protocol::FtWrench w{};
  w.force_N_PF = {1.5F, -2.0F, -650.0F};
  w.moment_Nm_PF = {0.5F, -3.25F, 1.0F};
  ASSERT_TRUE(r.reels.send(w, 0U, 0x0F0F));
  r.link.poll();
  for (std::uint8_t n = 0; n < 4; ++n) {
    const ReelFeedback& f = r.link.reel(n);
    EXPECT_EQ(f.status_age, 0U);
    EXPECT_EQ(f.heartbeat_age, 0U);
    EXPECT_NEAR(f.status.length_m, 3.0 + 0.1 * n, 1e-6);  // the wire's resolution
    EXPECT_NEAR(f.status.tension_N, 100.0F + 10.0F * n, 0.05F);
    EXPECT_EQ(f.status.state, static_cast<std::uint8_t>(ReelState::kIdle));
    EXPECT_EQ(f.heartbeat.epoch, r.reels.epoch(n));
  }
  EXPECT_EQ(r.link.sensors().ft_age, 0U);
  EXPECT_NEAR(r.link.sensors().ft.force_N_PF[2], -650.0F, 0.1F);
  EXPECT_NEAR(r.link.sensors().ft.moment_Nm_PF[1], -3.25F, 0.01F);
  EXPECT_EQ(r.link.rx_stats().rejected(), 0U);
  EXPECT_EQ(r.link.rx_stats().accepted, 4U + 4U + 2U);
  // A cycle with nothing new: everything one cycle older, a node never heard stays never.
  r.link.poll();
  EXPECT_EQ(r.link.reel(2).status_age, 1U);
  EXPECT_EQ(r.link.sensors().ft_age, 1U);
  EXPECT_EQ(r.link.sensors().imu_age, kNeverSeen);
  EXPECT_EQ(r.link.reel(5).status_age, kNeverSeen);
}

TEST(ReelLink, HeartbeatSetpointsAndCommands_AreWhatAReelDecodes) {
  Rig r("mem:ctl-rl-tx");
  ASSERT_TRUE(r.link.heartbeat(HostState::kReady));
  protocol::HostHeartbeat hb{};
  std::uint8_t node = 0xFF;
  ASSERT_TRUE(r.next(hb, node));
  EXPECT_EQ(node, 0U);  // sender slot 0: the bridge
  EXPECT_EQ(hb.epoch, kEpoch);
  EXPECT_EQ(hb.state, static_cast<std::uint8_t>(HostState::kReady));
  // Periodic: the next 99 calls send nothing, the 100th sends.
  for (int i = 0; i < 99; ++i) (void)r.link.heartbeat(HostState::kReady);
  EXPECT_FALSE(r.next(hb, node));
  (void)r.link.heartbeat(HostState::kArmed);
  ASSERT_TRUE(r.next(hb, node));
  EXPECT_EQ(hb.state, static_cast<std::uint8_t>(HostState::kArmed));
  EXPECT_EQ(hb.seq, 1U);

  const std::array<double, kReelsPerPlatform> t{100.0, 250.5, 1999.95, 30.0, 700.0, 800.0, 900.0, 1000.0};
  ASSERT_TRUE(r.link.setpoints(protocol::SetpointMode::kTrack, t, 7));
  protocol::TensionSetpoints sp{};
  ASSERT_TRUE(r.next(sp, node));
  EXPECT_EQ(sp.mode, static_cast<std::uint8_t>(protocol::SetpointMode::kTrack));
  EXPECT_EQ(sp.reel_mask, 0x0FU);
  EXPECT_EQ(sp.cycle, 7U);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(sp.tension_N[i], t[i], 0.025);
  for (std::size_t i = 4; i < 8; ++i) EXPECT_EQ(sp.tension_N[i], 0.0F);  // not this bus's slots
  const std::uint8_t seq0 = sp.seq;
  std::array<double, kReelsPerPlatform> bad = t;
  bad[2] = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(r.link.setpoints(protocol::SetpointMode::kTrack, bad, 8));
  ASSERT_TRUE(r.next(sp, node));
  EXPECT_EQ(sp.seq, static_cast<std::uint8_t>(seq0 + 1U));
  EXPECT_EQ(sp.mode, static_cast<std::uint8_t>(protocol::SetpointMode::kHoldMinimum));  // never a made-up value

  ASSERT_TRUE(r.link.command(2, protocol::Command::kSetLengthOffset, 3141593));
  protocol::ReelCommand c{};
  ASSERT_TRUE(r.next(c, node));
  EXPECT_EQ(node, 2U);
  EXPECT_EQ(c.sender, 0U);
  EXPECT_EQ(c.command, static_cast<std::uint8_t>(protocol::Command::kSetLengthOffset));
  EXPECT_EQ(c.arg, 3141593);
  EXPECT_FALSE(r.link.command(5, protocol::Command::kArm));  // node 5 is on the other bus
  EXPECT_EQ(r.link.counters().tx_failed, 1U);
}

TEST(ReelLink, CorruptedStaleDuplicateForeignEpochAndMalformedFrames_AreCountedByReasonAndNeverAct) {
  Rig r("mem:ctl-rl-bad");
  // A status before its node's heartbeat: no epoch yet.
  r.reels.status(1, 2.0, 50.0F, ReelState::kIdle);
  r.link.poll();
  EXPECT_EQ(r.link.rx_stats().no_epoch, 1U);
  EXPECT_EQ(r.link.reel(1).statuses, 0U);

  r.reels.heartbeats();
  r.reels.status(1, 2.5, 60.0F, ReelState::kIdle);
  r.link.poll();
  ASSERT_EQ(r.link.reel(1).statuses, 1U);
  const can::Frame good = r.reels.last_;

  // The same frame again: a duplicate.
  ASSERT_EQ(r.reels.port().send(good), can::PortStatus::kOk);
  // A flipped payload bit: bad CRC.
  can::Frame flipped = good;
  flipped.data[3] ^= 0x10U;
  ASSERT_EQ(r.reels.port().send(flipped), can::PortStatus::kOk);
  // Protected with another epoch (a previous incarnation of the reel): bad CRC.
  protocol::ReelStatus st{};
  st.length_m = 9.0;
  st.seq = 40;
  ASSERT_TRUE(r.reels.send(st, 1U, 0x5555));
  // A wrong length.
  can::Frame shortf = good;
  shortf.len = 12;
  ASSERT_EQ(r.reels.port().send(shortf), can::PortStatus::kOk);
  // Classic instead of FD.
  can::Frame classic = good;
  classic.len = 8;
  classic.flags = can::kFlagNone;
  ASSERT_EQ(r.reels.port().send(classic), can::PortStatus::kOk);
  // An ID no message has.
  can::Frame unknown = good;
  unknown.id = 0x7F0;
  ASSERT_EQ(r.reels.port().send(unknown), can::PortStatus::kOk);
  r.link.poll();

  const protocol::RxStats& s = r.link.rx_stats();
  EXPECT_EQ(s.duplicate, 1U);
  EXPECT_EQ(s.bad_crc, 2U);
  EXPECT_EQ(s.wrong_dlc, 1U);
  EXPECT_EQ(s.wrong_format, 1U);
  EXPECT_EQ(s.unknown_id, 1U);
  EXPECT_EQ(s.no_epoch, 1U);
  EXPECT_EQ(s.rejected(), 7U);
  // Nothing of it acted: the last good status stands, one cycle older.
  EXPECT_EQ(r.link.reel(1).statuses, 1U);
  EXPECT_NEAR(r.link.reel(1).status.length_m, 2.5, 1e-6);
  EXPECT_EQ(r.link.reel(1).status_age, 1U);
  // And a good next frame is accepted.
  r.reels.status(1, 2.6, 60.0F, ReelState::kIdle);
  r.link.poll();
  EXPECT_EQ(r.link.reel(1).statuses, 2U);
  EXPECT_EQ(r.link.reel(1).status_age, 0U);
}
