// SPDX-License-Identifier: Apache-2.0
// The reel's watchdog counters on the wire: each event (the host going silent, a late control
// period, a corrupted frame, the cause of the last reset) is counted by the controller and read
// back from the node's own NodeHeartbeat, decoded with the codec as the bridge decodes it.
#include "cdli/protocol/protocol.hpp"
#include "core/reel_controller.hpp"
#include "fake_hal.hpp"
#include "fwtest.hpp"

using namespace cdli;
using namespace cdli::fw;
using namespace cdli::fwtest;
using namespace cdli::protocol;

namespace {

constexpr std::uint16_t kBridgeEpoch = 0x2B2BU;
constexpr std::uint16_t kReelEpoch = 0x5E5EU;
constexpr std::uint8_t kNode = 2U;

struct CounterRig : FakeBoard {
  ReelController reel{hal, ReelIdentity{kNode, 0U, kReelEpoch}};
  std::uint8_t sp_seq{0U};
  std::uint8_t cmd_seq{0U};
  std::uint8_t hb_seq{0U};

  explicit CounterRig(hal::ResetCause why = hal::ResetCause::kPowerOn)
      : FakeBoard(hal::BoardFacts{"fake-1k", 1000U, 0.05F, 3U, 2500U, false, 12U, 1.0F}) {
    reset.why = why;
    clock.t_us = 1000000U;
    adc.counts = 41U;
    ParamStore ps(storage, kReelParamsVersion);
    const ReelParams p{};
    (void)ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
    reel.init();
  }
  void tick(int n = 1, std::uint32_t period_us = 1000U) {
    for (int i = 0; i < n; ++i) {
      clock.t_us += period_us;
      reel.poll();
    }
  }
  template <typename T>
  void push(const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    (void)encode(m, node, epoch, f);
    (void)can.push_rx(f);
  }
  void bridge_heartbeat() {
    HostHeartbeat hb{};
    hb.epoch = kBridgeEpoch;
    hb.seq = hb_seq++;
    push(hb, static_cast<std::uint8_t>(Sender::kBridge), 0U);
  }
  void command(Command c, std::int32_t arg = 0) {
    ReelCommand cmd{};
    cmd.sender = static_cast<std::uint8_t>(Sender::kBridge);
    cmd.command = static_cast<std::uint8_t>(c);
    cmd.arg = arg;
    cmd.seq = cmd_seq++;
    push(cmd, kNode, kBridgeEpoch);
  }
  void setpoint(float tension_N, SetpointMode mode = SetpointMode::kTrack) {
    TensionSetpoints sp{};
    sp.mode = static_cast<std::uint8_t>(mode);
    sp.reel_mask = 0xFFU;
    sp.tension_N.fill(tension_N);
    sp.seq = sp_seq++;
    push(sp, 0U, kBridgeEpoch);
  }
  // GIVEN an armed, homed reel tracking the host's setpoints.
  void make_active() {
    bridge_heartbeat();
    tick();
    command(Command::kArm);
    tick();
    command(Command::kSetLengthOffset, 2500000);
    tick();
    setpoint(300.0F);
    tick();
  }
  // Runs (with setpoints when `feed`) until the node's next heartbeat and decodes it.
  bool next_heartbeat(NodeHeartbeat& out, bool feed) {
    for (int i = 0; i < 120; ++i) {
      can.clear_tx();
      if (feed) setpoint(300.0F);
      tick();
      for (std::size_t k = 0U; k < can.tx_count; ++k) {
        std::uint8_t node = 0U;
        if (classify(can.tx[k].id).id == MsgId::NodeHeartbeat && decode(can.tx[k], 0U, out, node).ok()) {
          return node == kNode;
        }
      }
    }
    return false;
  }
};

}  // namespace

FWTEST(WatchdogCounters, HostTimeoutCountsEachSilenceOnceAndTheHeartbeatCarriesIt) {
  CounterRig r;
  NodeHeartbeat hb{};
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.host_timeouts, 0U);  // GIVEN a fresh reel: nothing counted yet
  // WHEN the host goes silent on an active reel, THEN one trip, however long the silence.
  r.make_active();
  FW_ASSERT(static_cast<int>(r.reel.state()) == static_cast<int>(State::kActive));
  r.tick(50);
  FW_ASSERT(static_cast<int>(r.reel.state()) == static_cast<int>(State::kTimeout));
  FW_EXPECT_EQ(r.reel.host_timeouts(), 1U);
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.host_timeouts, 1U);
  // The host returns, clears and re-arms; a second silence is a second trip.
  r.setpoint(30.0F, SetpointMode::kHoldMinimum);
  r.tick();
  r.command(Command::kClearFaults);
  r.tick();
  FW_ASSERT(static_cast<int>(r.reel.state()) == static_cast<int>(State::kIdle));
  r.command(Command::kArm);
  r.tick();
  r.setpoint(300.0F);
  r.tick();
  FW_ASSERT(static_cast<int>(r.reel.state()) == static_cast<int>(State::kActive));
  r.tick(20);
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.host_timeouts, 2U);
}

FWTEST(WatchdogCounters, IdleReelWithoutSetpointsCountsNoTimeout) {
  CounterRig r;
  r.bridge_heartbeat();
  r.tick(300);  // idle and never armed: no supervision, nothing to count
  NodeHeartbeat hb{};
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.host_timeouts, 0U);
  FW_EXPECT_EQ(hb.rx_errors, 0U);
}

FWTEST(WatchdogCounters, LatePeriodsAreCountedAsTheMonitorCountsThem) {
  CounterRig r;
  r.tick(10);
  // Two periods 20 % late (outside +-5 %, below the 3-run trip), then on time again.
  r.tick(1, 1200U);
  r.tick(1);
  r.tick(1, 1200U);
  NodeHeartbeat hb{};
  FW_ASSERT(r.next_heartbeat(hb, false));
  // By hand: the control task runs at every tick here, so the periods are 1000 (x9), 1200,
  // 1000, 1200 us and then 1000 us: exactly the two 20 % late ones are outside the window.
  FW_EXPECT_EQ(hb.period_misses, 2U);
}

FWTEST(WatchdogCounters, CorruptedFrameIsAnRxErrorAFrameBeforeTheHeartbeatIsNot) {
  CounterRig r;
  // A setpoint before the bridge's heartbeat: the reel cannot check it yet (no epoch): normal
  // at start-up, not counted as an error.
  r.setpoint(300.0F);
  r.tick();
  FW_EXPECT(r.reel.rx_stats().no_epoch >= 1U);
  r.bridge_heartbeat();
  r.tick();
  // A corrupted setpoint frame (one payload bit flipped): a CRC error.
  TensionSetpoints sp{};
  sp.mode = static_cast<std::uint8_t>(SetpointMode::kTrack);
  sp.reel_mask = 0xFFU;
  sp.seq = r.sp_seq++;
  can::Frame f;
  FW_ASSERT(encode(sp, 0U, kBridgeEpoch, f).ok());
  f.data[4] = static_cast<std::uint8_t>(f.data[4] ^ 0x10U);
  (void)r.can.push_rx(f);
  r.tick();
  FW_EXPECT_EQ(r.reel.rx_stats().bad_crc, 1U);
  NodeHeartbeat hb{};
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.rx_errors, 1U);
}

FWTEST(WatchdogCounters, ResetCauseAtBootIsReported) {
  CounterRig r(hal::ResetCause::kWatchdog);
  // The cause is read once at boot: a later change of the register is not the last reset's.
  r.reset.why = hal::ResetCause::kPowerOn;
  NodeHeartbeat hb{};
  FW_ASSERT(r.next_heartbeat(hb, false));
  FW_EXPECT_EQ(hb.reset_cause, static_cast<std::uint8_t>(hal::ResetCause::kWatchdog));
  FW_EXPECT_EQ(hb.wdg_withheld, 0U);  // every vital task ran in every control period
}
