// SPDX-License-Identifier: Apache-2.0
// What the bridge publishes per reel and per bus (cdli/bridge/reel_entry.hpp), from a real
// ReelLink on an in-memory bus fed with frames encoded by hand with the codec: the reel's
// watchdog counters from its heartbeat, and the receive path split by reason, so that a healthy
// shared bus (other hosts' e-stops and heartbeats, telemetry, parameter traffic) shows 0 errors
// and a malformed frame does not.
#include <gtest/gtest.h>

#include <memory>

#include "cdli/bridge/reel_entry.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/protocol/protocol.hpp"
#include "reel_link_rig.hpp"

using namespace cdli;
using namespace cdli::protocol;

namespace {

constexpr std::uint16_t kReelEpoch = 0x7100;

struct Rig : bridge_test::ReelLinkRig {
  using ReelLinkRig::ReelLinkRig;
  void heartbeat(std::uint8_t node, std::uint8_t seq, std::uint16_t host_timeouts = 0) {
    NodeHeartbeat hb{};
    hb.fw_version = 0x000100U;
    hb.config_hash = 0xC0FFEEU;
    hb.epoch = kReelEpoch;
    hb.state = static_cast<std::uint8_t>(ReelState::kTimeout);
    hb.host_timeouts = host_timeouts;
    hb.period_misses = 7U;
    hb.rx_errors = 3U;
    hb.wdg_withheld = 2U;
    hb.reset_cause = 3U;
    hb.seq = seq;
    send(hb, node, 0U);
  }
  void status(std::uint8_t node, std::uint8_t seq) {
    ReelStatus s{};
    s.tension_N = 250.0F;
    s.length_m = 2.5;
    s.state = static_cast<std::uint8_t>(ReelState::kTimeout);
    s.faults = kFaultSetpointTimeout;
    s.seq = seq;
    send(s, node, kReelEpoch);
  }
};

}  // namespace

TEST(BridgeReelEntry, HeartbeatWatchdogCountersReachTheEntryWithTheirAge) {
  Rig r("mem:bridge-entry-hb");
  r.heartbeat(1, 0, 4);
  r.status(1, 0);
  r.link.poll();
  cdli_msg_ReelEntry e{};
  bridge::fill_reel_entry(1, r.link.reel(1), e);
  EXPECT_EQ(e.node, 1U);
  EXPECT_EQ(e.state, static_cast<std::uint8_t>(ReelState::kTimeout));
  EXPECT_EQ(e.faults, kFaultSetpointTimeout);
  EXPECT_FLOAT_EQ(e.tension_N, 250.0F);
  EXPECT_EQ(e.host_timeouts, 4U);
  EXPECT_EQ(e.period_misses, 7U);
  EXPECT_EQ(e.reel_rx_errors, 3U);
  EXPECT_EQ(e.wdg_withheld, 2U);
  EXPECT_EQ(e.reset_cause, 3U);
  EXPECT_EQ(e.fw_version, 0x000100U);
  EXPECT_EQ(e.config_hash, 0xC0FFEEU);
  EXPECT_EQ(e.heartbeat_age_cycles, 0U);
  // WHEN three cycles pass without a heartbeat, THEN the counters stay and their age says so.
  for (int i = 0; i < 3; ++i) r.link.poll();
  bridge::fill_reel_entry(1, r.link.reel(1), e);
  EXPECT_EQ(e.heartbeat_age_cycles, 3U);
  EXPECT_EQ(e.host_timeouts, 4U);
  // A newer heartbeat with a higher count replaces it.
  r.heartbeat(1, 1, 5);
  r.link.poll();
  bridge::fill_reel_entry(1, r.link.reel(1), e);
  EXPECT_EQ(e.host_timeouts, 5U);
  // A reel never heard: never seen, zero counters.
  bridge::fill_reel_entry(2, r.link.reel(2), e);
  EXPECT_EQ(e.heartbeat_age_cycles, control::kNeverSeen);
  EXPECT_EQ(e.host_timeouts, 0U);
}

TEST(BridgeReelEntry, ForeignFramesOnAHealthyBusAreNotErrors) {
  Rig r("mem:bridge-entry-foreign");
  // A status before its reel's heartbeat (start-up), then a healthy bus.
  r.status(0, 0);
  r.heartbeat(0, 0);
  r.status(0, 1);
  // Other senders on the shared bus: the dashboard's e-stop and heartbeat, the reel's
  // telemetry, a parameter response, a reel of the other bus and its heartbeat.
  EStop es{};
  es.sender = static_cast<std::uint8_t>(Sender::kDashboard);
  es.reason = 1;
  es.platform_mask = 0xFF;
  es.epoch = 0x0D0D;
  r.send(es, 0U, 0U);
  HostHeartbeat hh{};
  hh.epoch = 0x0D0D;
  r.send(hh, static_cast<std::uint8_t>(Sender::kDashboard), 0U);
  ReelTelemetry t{};
  r.send(t, 0U, kReelEpoch);
  ParamResponse pr{};
  pr.op = 1;
  r.send(pr, 0U, kReelEpoch);
  r.heartbeat(6, 0);
  r.status(6, 0);
  r.link.poll();
  const bridge::RxSplit x = bridge::split_rx(r.link.rx_stats(), r.link.counters());
  EXPECT_EQ(x.frames, 9U);
  EXPECT_EQ(x.errors, 0U);
  EXPECT_EQ(x.no_epoch, 1U);
  EXPECT_EQ(x.foreign, 6U);
  // The old single count mixed the start-up frame in: what the page used to show as rejects.
  EXPECT_EQ(r.link.rx_stats().rejected(), 1U);
}

TEST(BridgeReelEntry, MalformedCorruptedAndDuplicateFramesAreErrors) {
  Rig r("mem:bridge-entry-bad");
  r.heartbeat(0, 0);
  r.status(0, 0);
  r.link.poll();
  ASSERT_EQ(bridge::split_rx(r.link.rx_stats(), r.link.counters()).errors, 0U);
  ReelStatus s{};
  s.seq = 1;
  can::Frame f;
  ASSERT_TRUE(encode(s, 0U, kReelEpoch, f).ok());
  can::Frame corrupt = f;
  corrupt.data[2] = static_cast<std::uint8_t>(corrupt.data[2] ^ 0x01U);
  can::Frame short_frame = f;
  short_frame.len = 12;
  can::Frame no_message = f;
  no_message.id = 0x0FFU;  // no message has this ID
  for (const can::Frame& g : {corrupt, short_frame, no_message, f, f}) ASSERT_EQ(r.bus->send(g), can::PortStatus::kOk);
  r.link.poll();
  const bridge::RxSplit x = bridge::split_rx(r.link.rx_stats(), r.link.counters());
  // The corrupted, the short, the unknown ID and the repeated (duplicate) frame.
  EXPECT_EQ(x.errors, 4U);
  EXPECT_EQ(x.no_epoch, 0U);
  EXPECT_EQ(x.foreign, 0U);
  EXPECT_EQ(x.frames, 7U);
}
