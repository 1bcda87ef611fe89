// SPDX-License-Identifier: Apache-2.0
// MachineController on 16 real firmware reels (4 in-memory buses): SELF_TEST -> READY -> ARMED ->
// ACTIVE through the reels' own state machines; a cable cut on one reel stops that platform in
// a controlled way (hold, ramp to tau_min, disarm) while the other keeps tracking; the e-stop
// latches every reel; the whole run allocates nothing after construction.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "cdli/control/machine_controller.hpp"
#include "common.hpp"
#include "fw_machine.hpp"

using namespace cdli;
using namespace cdli::control;
using namespace cdli::control::testing;
using protocol::ReelState;

namespace {

MachineControllerConfig no_sensors() {
  MachineControllerConfig c;
  c.require_sensors = false;  // the firmware rig has no F/T or IMU node
  return c;
}

struct Rig {
  FwMachine m;
  MachineController mc;
  double t{0.0};
  explicit Rig(const std::string& tag, const MachineControllerConfig& c = no_sensors())
      : m(machine(), tag, 2),
        mc(machine(), {m.links[0].get(), m.links[1].get(), m.links[2].get(), m.links[3].get()}, c) {}
  const MachineOutputs& cycle() {
    t += 1e-3;
    const MachineOutputs& o = mc.step(t, 1e-3, {nullptr, nullptr});
    m.step_reels();
    return o;
  }
  bool run_until(HostState s, int max_cycles) {
    for (int k = 0; k < max_cycles; ++k) {
      if (cycle().state == s) return true;
    }
    return mc.state() == s;
  }
  void to_active() {
    ASSERT_TRUE(run_until(HostState::kReady, 500)) << mc.reason();
    ASSERT_TRUE(mc.arm());
    ASSERT_TRUE(run_until(HostState::kArmed, 500)) << mc.reason() << " / " << mc.sequencer(0).failure();
    ASSERT_TRUE(mc.activate());
    ASSERT_TRUE(run_until(HostState::kActive, 500)) << mc.reason() << " / " << mc.sequencer(0).failure();
  }
};

}  // namespace

TEST(MachineController, SixteenFirmwareReels_SelfTestReadyArmedActiveAndTheyTrackTheOtd) {
  Rig r("ctl-mc-a");
  EXPECT_EQ(r.mc.state(), HostState::kBoot);
  EXPECT_FALSE(r.mc.arm());  // refused before READY
  r.to_active();
  for (int i = 0; i < 300; ++i) (void)r.cycle();
  EXPECT_EQ(r.mc.state(), HostState::kActive);
  for (int p = 0; p < 2; ++p) {
    const PlatformReport& rep = r.mc.output().platform[static_cast<std::size_t>(p)];
    EXPECT_EQ(rep.hazards, 0U) << "platform " << p;
    EXPECT_EQ(rep.mode, protocol::SetpointMode::kTrack);
    for (int n = 0; n < 8; ++n) {
      EXPECT_EQ(r.m.reel(p, n).ctl->state(), ReelState::kActive) << "platform " << p << " reel " << n;
      // The reel tracks what the OTD asked for.
      EXPECT_NEAR(r.m.reel(p, n).plant.tension_N(), rep.setpoints_N(n), 30.0) << "platform " << p << " reel " << n;
      EXPECT_GE(rep.setpoints_N(n), machine().tension_min_N);
      EXPECT_LE(rep.setpoints_N(n), machine().tension_max_N);
    }
  }
}

TEST(MachineController, ACutCable_StopsItsPlatformInAControlledWayWhileTheOtherTracks) {
  MachineControllerConfig c = no_sensors();
  c.safety.ramp_to_pretension = true;  // the stop with its ramp (the default brakes after the hold)
  Rig r("ctl-mc-b", c);
  r.to_active();
  for (int i = 0; i < 100; ++i) (void)r.cycle();
  const double cut_t = r.t;
  r.m.reel(0, 3).plant.cut_cable();
  double detected = -1.0;
  double fault_t = -1.0;  // the reel latched its fault (seen after the cycle's reel step)
  Tensions prev = r.mc.output().platform[0].setpoints_N;
  double worst_ramp_step = 0.0;
  bool saw_hold = false, saw_ramp = false, saw_disarm = false;
  for (int i = 0; i < 3000 && r.mc.output().platform[0].stop != StopPhase::kStopped; ++i) {
    const MachineOutputs& o = r.cycle();
    if (fault_t < 0.0 && r.m.reel(0, 3).ctl->state() == ReelState::kFault) fault_t = r.t;
    const PlatformReport& rep = o.platform[0];
    if (detected < 0.0 && rep.stop != StopPhase::kNone) {
      detected = rep.first_hazard_s;
      std::printf("[ figure ] stop at %.1f ms: hazards 0x%x, reel 3 state %d faults 0x%x dkp %s\n", (r.t - cut_t) * 1e3,
                  rep.hazards, static_cast<int>(r.mc.inputs(0).reels[3].state), r.mc.inputs(0).reels[3].faults,
                  mech::to_string(r.mc.platform(0).output().dkp_status));
    }
    saw_hold = saw_hold || rep.stop == StopPhase::kHold;
    saw_disarm = saw_disarm || rep.stop == StopPhase::kDisarm;
    if (rep.stop == StopPhase::kRamp) {
      saw_ramp = true;
      worst_ramp_step = std::max(worst_ramp_step, (prev - rep.setpoints_N).maxCoeff());
    }
    if (rep.setpoints_sent) {
      for (int n = 0; n < 8; ++n) {
        EXPECT_GE(rep.setpoints_N(n), machine().tension_min_N);
        EXPECT_LE(rep.setpoints_N(n), machine().tension_max_N);
      }
      prev = rep.setpoints_N;
    }
  }
  const MachineOutputs& o = r.mc.output();
  ASSERT_EQ(o.platform[0].stop, StopPhase::kStopped);
  EXPECT_EQ(o.state, HostState::kSafeStop);
  EXPECT_NE(o.platform[0].hazards & (kHazReelFault | kHazDkp), 0U);
  EXPECT_TRUE(saw_hold && saw_ramp && saw_disarm);
  EXPECT_LE(worst_ramp_step, 2000.0 * 1e-3 + 1e-9);  // the configured ramp
  ASSERT_GE(detected, 0.0);
  ASSERT_GE(fault_t, 0.0);
  // The host stops the platform no later than one cycle after the reel reports its fault; on
  // this rig it is earlier: the slack cable winds in, its length no longer fits a rigid pose,
  // and the DKP fails 5 cycles in a row (kHazDkp). At the weight-hold tensions (~35 N) the reel
  // itself sees a slack cable (tension-low), not a cut (that needs >= 150 N commanded).
  const double host_ms = (detected - cut_t) * 1e3;
  const double reel_ms = (fault_t - cut_t) * 1e3;
  EXPECT_LE(host_ms, reel_ms + 2.0 + 1e-9);
  std::printf("[ figure ] cable cut: host stop %.1f ms, reel fault %.1f ms after the cut\n", host_ms, reel_ms);
  EXPECT_EQ(r.m.reel(0, 3).ctl->state(), ReelState::kFault);
  for (int n = 0; n < 8; ++n) {
    if (n != 3) {
      EXPECT_EQ(r.m.reel(0, n).ctl->state(), ReelState::kIdle) << "reel " << n;  // disarmed, braked
    }
    EXPECT_EQ(r.m.reel(1, n).ctl->state(), ReelState::kActive) << "right reel " << n;  // untouched
  }
  EXPECT_EQ(o.platform[1].stop, StopPhase::kNone);
  EXPECT_EQ(o.platform[1].mode, protocol::SetpointMode::kTrack);
  EXPECT_FALSE(r.mc.arm());  // refused until reset
}

TEST(MachineController, EStop_LatchesEveryReelAndResetReturnsToSelfTest) {
  Rig r("ctl-mc-c");
  r.to_active();
  r.mc.estop();
  for (int i = 0; i < 20; ++i) (void)r.cycle();
  EXPECT_EQ(r.mc.state(), HostState::kEStop);
  for (int p = 0; p < 2; ++p) {
    for (int n = 0; n < 8; ++n) EXPECT_EQ(r.m.reel(p, n).ctl->state(), ReelState::kEStop);
  }
  ASSERT_TRUE(r.mc.reset());
  EXPECT_EQ(r.mc.state(), HostState::kSelfTest);
  // The reels' e-stop is a latched state: arming again clears it (the sequencer's clearing).
  ASSERT_TRUE(r.run_until(HostState::kReady, 500)) << r.mc.reason();
  ASSERT_TRUE(r.mc.arm());
  ASSERT_TRUE(r.run_until(HostState::kArmed, 500)) << r.mc.sequencer(0).failure();
}

TEST(MachineController, TheWholeRunFromBootToAStopAllocatesNothing) {
  Rig r("ctl-mc-d");
  const int extra = quick() ? 1000 : 8000;
  g_counting = true;
  ASSERT_TRUE(r.run_until(HostState::kReady, 500));
  ASSERT_TRUE(r.mc.arm());
  ASSERT_TRUE(r.run_until(HostState::kArmed, 500));
  ASSERT_TRUE(r.mc.activate());
  ASSERT_TRUE(r.run_until(HostState::kActive, 500));
  for (int i = 0; i < extra; ++i) (void)r.cycle();
  r.mc.stop();
  for (int i = 0; i < 1500; ++i) (void)r.cycle();
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(r.mc.output().platform[0].stop, StopPhase::kStopped);
  EXPECT_EQ(r.mc.output().platform[1].stop, StopPhase::kStopped);
  EXPECT_GT(r.mc.output().cycle, static_cast<std::uint64_t>(extra));
}

// The IMU's sample times (SampleClock): its sequence counter times its period, never the
// host's jittered cycle times; a repeat keeps its time to the bit.
TEST(SampleClock, FreshSamplesAreOnePeriodApartWhateverTheCycleJitter) {
  SampleClock c(1e-3);
  const double now[] = {72000.0, 72000.00164, 72000.00204, 72000.00304};  // a late wake, then its catch-up
  double last = c.update(0U, 7U, now[0]);
  EXPECT_EQ(last, now[0]);
  for (int k = 1; k < 4; ++k) {
    const double t = c.update(0U, static_cast<std::uint8_t>(7 + k), now[k]);
    EXPECT_NEAR(t - last, 1e-3, 1e-9) << k;
    last = t;
  }
}

TEST(SampleClock, ARepeatedSampleKeepsItsTimeExactlyAndADuplicateFrameToo) {
  SampleClock c(1e-3);
  const double t0 = c.update(0U, 200U, 72000.0);
  // Not received again for two cycles, whose lengths differ (the old arithmetic, now - age * dt,
  // moved the sample's time by a rounding error or by the jitter).
  EXPECT_EQ(c.update(1U, 200U, 72000.00133), t0);
  EXPECT_EQ(c.update(2U, 200U, 72000.00198), t0);
  // The same frame received again (same counter): the same sample.
  EXPECT_EQ(c.update(0U, 200U, 72000.0030), t0);
}

TEST(SampleClock, ALostSampleCountsItsPeriodAndTheCounterWrapsAt256) {
  SampleClock c(1e-3);
  const double t0 = c.update(0U, 254U, 10.0);
  EXPECT_NEAR(c.update(0U, 1U, 10.0031) - t0, 3e-3, 1e-12);  // 254 -> 255 lost -> 0 lost -> 1
}

TEST(SampleClock, AfterASilenceLongEnoughToWrapTheCounterItReanchorsOnTheCycle) {
  SampleClock c(1e-3);
  EXPECT_EQ(c.update(kNeverSeen, 0U, 5.0), 5.0);  // never seen: the cycle's time, nothing kept
  (void)c.update(0U, 10U, 5.001);
  for (std::uint32_t a = 1U; a <= 300U; ++a) (void)c.update(a, 10U, 5.001 + 1e-3 * a);
  EXPECT_EQ(c.update(0U, 11U, 5.5), 5.5);  // 300 periods later: seq 11 is not "one period on"
}

// GIVEN both platforms ACTIVE WHEN reel 2 of the left platform runs on but its frames are lost
// for `lost` cycles THEN the host raises kHazReelSilent after reel_stale_cycles and puts its cable
// at tau_min in the OTD at once; a silence shorter than the ride-through ends with the reel
// re-admitted and no stop, a longer one stops that platform only.
namespace {
struct SilenceOutcome {
  int detected_after{-1};  // cycles from the mute to kHazReelSilent
  bool redistributed{false};
  int stop_after{-1};  // cycles from the mute to the stop's start; -1: none
  std::uint64_t recoveries{0};
  std::uint16_t hazards_at_end{0};
};
SilenceOutcome lose_frames(Rig& r, int lost, int after) {
  SilenceOutcome s;
  for (int i = 0; i < 100; ++i) (void)r.cycle();
  r.m.reel(0, 2).port->mute = true;
  for (int i = 0; i < lost + after; ++i) {
    if (i == lost) r.m.reel(0, 2).port->mute = false;
    const MachineOutputs& o = r.cycle();
    const PlatformReport& rep = o.platform[0];
    if (s.detected_after < 0 && (rep.hazards_now & kHazReelSilent) != 0U) s.detected_after = i + 1;
    if ((rep.equality_cables & (1U << 2U)) != 0U) s.redistributed = true;
    if (s.stop_after < 0 && rep.stop != StopPhase::kNone) s.stop_after = i + 1;
  }
  s.recoveries = r.mc.output().platform[0].reel_silent_recoveries;
  s.hazards_at_end = r.mc.output().platform[0].hazards;
  return s;
}
}  // namespace

TEST(MachineController, AReelSilentForLessThanTheRideThroughIsRedistributedThenReadmittedWithoutAStop) {
  Rig r("ctl-mc-ride-a");
  r.to_active();
  const SilenceOutcome s = lose_frames(r, 12, 100);
  EXPECT_GE(s.detected_after, 3);  // a status at most reel_stale_cycles old is still used
  EXPECT_LE(s.detected_after, 5);
  EXPECT_TRUE(s.redistributed);
  EXPECT_EQ(s.stop_after, -1);
  EXPECT_EQ(s.recoveries, 1U);
  // The re-admission names its reel and how long it was silent (the bridge's SafetyEvent says so):
  // from the detection to the first fresh status, so the silence less the staleness bound.
  EXPECT_EQ(r.mc.output().platform[0].readmitted_reels, 1U << 2U);
  EXPECT_GE(r.mc.output().platform[0].readmitted_after_cycles, 12U - 5U);
  EXPECT_LE(r.mc.output().platform[0].readmitted_after_cycles, 12U);
  EXPECT_EQ(r.mc.output().platform[0].silent_reels, 0U);
  EXPECT_EQ(r.mc.output().platform[1].readmitted_reels, 0U);
  EXPECT_EQ(s.hazards_at_end, 0U);
  EXPECT_EQ(r.mc.state(), HostState::kActive);
  EXPECT_EQ(r.mc.output().platform[0].equality_cables, 0U);
  for (int n = 0; n < 8; ++n) EXPECT_EQ(r.m.reel(0, n).ctl->state(), ReelState::kActive) << "reel " << n;
}

TEST(MachineController, AReelSilentForTheRideThroughStopsItsPlatformWhileTheOtherTracks) {
  Rig r("ctl-mc-ride-b");
  r.to_active();
  const std::uint32_t ride = MachineControllerConfig{}.safety.reel_silent_stop_cycles;
  const SilenceOutcome s = lose_frames(r, 40, 20);
  ASSERT_GE(s.detected_after, 3);
  // The stop starts when the silence has lasted the ride-through, counted from its detection.
  EXPECT_EQ(s.stop_after, s.detected_after + static_cast<int>(ride) - 1);
  EXPECT_EQ(s.recoveries, 0U);
  EXPECT_NE(s.hazards_at_end & kHazReelSilent, 0U);
  EXPECT_EQ(r.mc.state(), HostState::kSafeStop);
  EXPECT_EQ(r.mc.output().platform[1].stop, StopPhase::kNone);
  EXPECT_EQ(r.mc.output().platform[1].hazards, 0U);
}

TEST(MachineController, WithTheRideThroughOffASilentReelStopsAtDetection) {
  MachineControllerConfig c = no_sensors();
  c.safety.reel_silent_stop_cycles = 0U;
  Rig r("ctl-mc-ride-c", c);
  r.to_active();
  const SilenceOutcome s = lose_frames(r, 12, 20);
  ASSERT_GE(s.detected_after, 3);
  EXPECT_EQ(s.stop_after, s.detected_after);
  EXPECT_EQ(s.recoveries, 0U);
}
