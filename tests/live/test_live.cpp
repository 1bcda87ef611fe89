// SPDX-License-Identifier: Apache-2.0
// The live system's processes and their faults (issue 8 sections 4 and 7), each scenario a
// cdli-launch run of its own: cdli-sim, 16 cdli-reel, cdli-vem and cdli-bridge as separate
// processes on UDP buses and DDS. Independent observers: a CAN listener that decodes the reels'
// own status frames (E2E-checked), the bridge's SafetyEvents on DDS (their stamps are the
// bridge's CLOCK_MONOTONIC, the test's clock too), /proc for the processes.
//
// What the fault tests do not depend on: with the host controller of this commit the platforms
// do not stay ACTIVE for long in the live system (docs/live.md: the reels' 1 kHz tension loops
// trip tension-low/cable-cut within ~0.5 s of tracking, and the SIL's closed-loop instability),
// so every reaction tested here is one the safety chain shows in any state after the fault:
// the reel's own firmware (status on the bus), the bridge's SafetyEvents, the launcher's report.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include "cdli/control/machine_controller.hpp"
#include "live_support.hpp"

using namespace cdli;
using namespace cdli::live_test;

namespace {

std::int64_t now_ns() {
  return rt::mono_ns();
}

void expect_all_gone(const std::map<std::string, pid_t>& pids) {
  for (const auto& [name, pid] : pids) {
    if (name == "group") continue;
    EXPECT_FALSE(alive(pid)) << name << " (pid " << pid << ") survived the launcher";
  }
}

}  // namespace

// GIVEN the full live system WHEN it runs THEN the bridge gets through its self-test (all 16
// reel heartbeats on the HIL plant and the sim's F/T and IMU frames plausible: READY needs them),
// the VEM publishes, and WHEN the launcher gets SIGINT THEN every child is gone and the HIL
// region removed.
TEST(LiveLaunch, FullSystemPassesTheBridgeSelfTestAndSigintLeavesNoProcessBehind) {
  // --auto-clear: reels latched at boot (seen with cdli-sim on this loaded machine) hold the
  // self-test until cleared; the launcher does it as the operator, and READY follows.
  Launch l("full", {"--no-auto-arm", "--auto-clear"});
  ASSERT_GT(l.pid(), 0);
  ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
  const auto pids = l.pids();
  ASSERT_EQ(pids.size(), 1U + 1U + 16U + 1U + 1U) << "group, sim, 16 reels, vem, bridge";
  EXPECT_TRUE(wait_for([&] { return l.bridge_says("cdli-bridge: READY"); }, 20000))
      << "the bridge did not pass its self-test on the sim's sensors: " << l.log("bridge.log");
  EXPECT_TRUE(wait_for([&] { return l.log("vem.log").find("samples/s") != std::string::npos; }, 5000));
  EXPECT_TRUE(wait_for([&] { return l.log("sim.log").find("tick p50") != std::string::npos; }, 5000));
  // Every child runs (a reel its IWDG reset on this loaded machine runs again under a new pid:
  // the launcher restarts it as a board reboots).
  const auto now_pids = l.pids();
  for (const auto& [name, pid] : pids) {
    if (name != "group") {
      EXPECT_TRUE(now_pids.count(name) == 1U && alive(now_pids.at(name))) << name << " is not running";
    }
  }
  const auto t0 = Clock::now();
  EXPECT_EQ(l.stop(15000), 0) << l.log("launch.out");
  expect_all_gone(l.pids());
  const double teardown_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("[ live ] teardown %.2f s\n", teardown_s);
  expect_all_gone(pids);
  struct stat st {};
  EXPECT_NE(::stat(("/dev/shm/cdli-hil-t" + std::to_string(getpid()) + "full").c_str(), &st), 0)
      << "the HIL region was left behind";
}

// GIVEN a running live system WHEN the launcher itself is killed with SIGKILL (no teardown)
// THEN no child survives it (PR_SET_PDEATHSIG on every child).
TEST(LiveLaunch, AKilledLauncherTakesEveryChildWithIt) {
  Launch l("kill", {"--no-auto-arm", "--no-vem"});
  ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
  const auto pids = l.pids();
  ASSERT_GE(pids.size(), 18U);
  ASSERT_EQ(::kill(l.pid(), SIGKILL), 0);
  (void)waitpid(l.pid(), nullptr, 0);
  l.forget();
  const bool gone = wait_for(
      [&] {
        for (const auto& [name, pid] : pids) {
          if (name != "group" && alive(pid)) return false;
        }
        return true;
      },
      3000);
  EXPECT_TRUE(gone);
  expect_all_gone(pids);
  // The region the killed launcher could not remove (a crashed run's; cdli-sim replaces it).
  (void)::shm_unlink(("/cdli-hil-t" + std::to_string(getpid()) + "kill").c_str());
}

// GIVEN the full system with the reels IDLE on the sim's HIL slots WHEN faults are injected
// through cdli-sim's command FIFO THEN the reel's own firmware detects each on the real
// hardware path and reports it in its status frames: a tension sensor at its high rail on reel
// 3 (left bus 0) and a lost encoder on reel 5 (left bus 1); an injection the live system cannot
// do (a CAN fault) is refused with its reason.
TEST(LiveSim, FaultsInjectedThroughTheCommandFifoAreDetectedByThatReelsFirmware) {
  (void)observer_realtime();
  Launch l("fifo", {"--no-auto-arm", "--no-vem"});
  ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
  BusListener b0(l.bus(0), 0);
  BusListener b1(l.bus(1), 4);
  ASSERT_TRUE(b0.ok() && b1.ok());
  // The reels' statuses flow (IDLE, or latched by a load-induced loop-timing fault on this
  // shared machine: the test needs their status frames, not a particular state).
  ASSERT_TRUE(wait_for(
      [&] {
        b0.pump();
        b1.pump();
        return b0.seen(3) && b1.seen(1);
      },
      15000))
      << "no status of reels 3 and 5 on the buses";
  ASSERT_EQ(b0.status(3).faults & protocol::kFaultTensionSensor, 0U);
  ASSERT_EQ(b1.status(1).faults & protocol::kFaultEncoder, 0U);
  {
    std::ofstream cmd(l.dir() + "/sim.cmd");
    cmd << "fault adc-rail-high@0,reel=3\nfault encoder-loss@0,reel=5\nfault can-drop@0,bus=1,rate=0.5\n";
  }
  const std::int64_t t_inj = now_ns();
  std::int64_t t_rail = -1;
  std::int64_t t_enc = -1;
  ASSERT_TRUE(wait_for(
      [&] {
        b0.pump();
        b1.pump();
        if (t_rail < 0 && (b0.status(3).faults & protocol::kFaultTensionSensor) != 0U) t_rail = now_ns();
        if (t_enc < 0 && (b1.status(1).faults & protocol::kFaultEncoder) != 0U) t_enc = now_ns();
        return t_rail >= 0 && t_enc >= 0;
      },
      30000))
      << l.log("sim.log");
  EXPECT_EQ(b0.status(3).state, static_cast<std::uint8_t>(protocol::ReelState::kFault));
  EXPECT_EQ(b1.status(1).state, static_cast<std::uint8_t>(protocol::ReelState::kFault));
  // When cdli-sim accepted the command (its soft side prints CLOCK_MONOTONIC): from there the
  // real-time queue, the plant's ADC/encoder in the HIL slot and the reel's own detection.
  const std::string sl = l.log("sim.log");
  const std::string key = "command ok: fault adc-rail-high@0,reel=3 (t=";
  const std::size_t at = sl.find(key);
  ASSERT_NE(at, std::string::npos) << sl;
  const auto t_acc = static_cast<std::int64_t>(std::stod(sl.substr(at + key.size())) * 1e9);
  const double fifo_ms = static_cast<double>(t_acc - t_inj) * 1e-6;
  const double rail_ms = static_cast<double>(t_rail - t_acc) * 1e-6;
  const double enc_ms = static_cast<double>(t_enc - t_acc) * 1e-6;
  std::printf(
      "[ live ] FIFO read %.1f ms after the write; reel FAULT on the bus %.1f ms (adc-rail-high), %.1f ms "
      "(encoder-loss) after it\n",
      fifo_ms, rail_ms, enc_ms);
  // A rail or a lost encoder latches within 1-2 reel periods (the firmware and SIL tests time
  // that exactly); here the observer is a SCHED_OTHER test process reading UDP on a loaded
  // machine (seen: 106 ms late once, both faults stamped at one instant), so the bound only
  // says that the fault went through the slot to that reel's firmware, promptly. The FIFO's own
  // delay is the soft side's and only reported.
  EXPECT_LT(rail_ms, 500.0);
  EXPECT_LT(enc_ms, 500.0);
  // The other reels of the bus are untouched by the injection.
  EXPECT_EQ(b0.status(2).faults & (protocol::kFaultTensionSensor | protocol::kFaultEncoder), 0U);
  EXPECT_EQ(b0.rx().bad_crc, 0U);
  EXPECT_TRUE(
      wait_for([&] { return l.log("sim.log").find("command refused: fault can-drop") != std::string::npos; }, 2000))
      << l.log("sim.log");
  EXPECT_EQ(l.stop(15000), 0);
}

// GIVEN the full system armed and activated (the bridge publishes its SafetyEvents) WHEN the VEM
// process is killed with SIGKILL THEN the bridge raises the haptics' VEM-silent reaction (freeze,
// hold, SafetyEvent, controlled stop: docs/haptics.md) on both feet within the watchdog's 30 ms
// plus a cycle and the DDS hand-over, and the rest of the system keeps running.
TEST(LiveFaults, KilledVemRaisesTheVemSilentReactionOnBothPlatforms) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    Launch l("vem" + std::to_string(attempt), {"--fixture", "hold"});
    ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
    SafetyListener ev(l.domain());
    ASSERT_EQ(ev.error(), "");
    // Pre-condition: armed, contact sets flowing (the watchdog is live), no VEM-silent yet. On
    // this shared machine an arming sequence can fail to load (a reel latches loop-timing):
    // that is not the fault under test, so the scenario is run again.
    const bool armed = wait_for([&] { return l.bridge_says("cdli-bridge: ARMED"); }, 20000);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (!armed || ev.first(control::kHazVemSilent, -1, 0) != nullptr) {
      std::printf("[ live ] attempt %d: not armed or a VEM-silent before the kill (load), again\n", attempt);
      continue;
    }
    const auto pids = l.pids();
    const std::int64_t before = now_ns();
    ASSERT_EQ(::kill(pids.at("cdli-vem"), SIGKILL), 0);
    const std::int64_t t_kill = now_ns();
    const cdli_msg_SafetyEvent* e0 = nullptr;
    const cdli_msg_SafetyEvent* e1 = nullptr;
    ASSERT_TRUE(wait_for(
        [&] {
          e0 = ev.first(control::kHazVemSilent, 0, before);
          e1 = ev.first(control::kHazVemSilent, 1, before);
          return e0 != nullptr && e1 != nullptr;
        },
        3000))
        << l.log("bridge.log");
    const double d0 = static_cast<double>(e0->stamp_ns - t_kill) * 1e-6;
    const double d1 = static_cast<double>(e1->stamp_ns - t_kill) * 1e-6;
    std::printf("[ live ] VEM killed: VEM-silent on platform 0 after %.1f ms, platform 1 after %.1f ms (%s)\n", d0, d1,
                e0->text);
    // 30 ms watchdog after the last set (<= 10 ms heartbeat before the kill): <= 40 ms + a cycle.
    EXPECT_LT(d0, 80.0);
    EXPECT_LT(d1, 80.0);
    EXPECT_TRUE(wait_for([&] { return l.log("launch.out").find("cdli-vem (pid") != std::string::npos; }, 2000))
        << "the launcher did not report the death";
    EXPECT_TRUE(alive(pids.at("cdli-bridge")));
    EXPECT_TRUE(alive(pids.at("cdli-sim")));
    EXPECT_EQ(l.stop(15000), 0);
    expect_all_gone(l.pids());
    return;
  }
  FAIL() << "three attempts without an armed, quiet pre-condition (machine overloaded)";
}

namespace {

// The built-in-plant system (reels hold their far ends, no F/T or IMU, no VEM): the bridge
// reaches ACTIVE and holds for a few seconds, the pre-condition of the stall tests. Returns
// false when ACTIVE was not reached or lost before `hold_ms` (a pre-condition, not the fault).
bool active_and_quiet(Launch& l, SafetyListener& ev, std::int64_t& active_ns) {
  if (!wait_for([&] { return l.bridge_says("cdli-bridge: ACTIVE"); }, 20000)) return false;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  active_ns = now_ns();
  return !l.bridge_says("SAFE_STOP") && ev.count_since(0) == 0U;
}

}  // namespace

// GIVEN both platforms ACTIVE WHEN one reel process is stopped with SIGSTOP (a stalled board)
// THEN the bridge reports it silent on its platform within 10 ms (3 stale cycles plus the age of
// its last status), the other platform raises nothing in that time, and WHEN it gets SIGCONT THEN
// it does not silently resume tracking: its setpoint watchdog (or its IWDG, a reset) leaves
// it out of ACTIVE and the bridge stays out of ACTIVE.
TEST(LiveFaults, StalledReelSigstopIsReportedSilentOnItsPlatformAndSigcontDoesNotResume) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    Launch l("rstop" + std::to_string(attempt), {"--no-sim", "--no-vem"});
    ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
    SafetyListener ev(l.domain());
    ASSERT_EQ(ev.error(), "");
    BusListener b0(l.bus(0), 0);
    std::int64_t active_ns = 0;
    if (!active_and_quiet(l, ev, active_ns)) {
      std::printf("[ live ] attempt %d: ACTIVE not reached or not held (load), again\n", attempt);
      continue;
    }
    const auto pids = l.pids();
    const pid_t reel = pids.at("cdli-reel-0-2");
    ASSERT_EQ(::kill(reel, SIGSTOP), 0);
    const std::int64_t t_stop = now_ns();
    const cdli_msg_SafetyEvent* e = nullptr;
    ASSERT_TRUE(wait_for([&] { return (e = ev.first(control::kHazReelSilent, 0, active_ns)) != nullptr; }, 2000))
        << l.log("bridge.log");
    const double ms = static_cast<double>(e->stamp_ns - t_stop) * 1e-6;
    const cdli_msg_SafetyEvent* other = ev.first(control::kHazReelSilent, 1, active_ns);
    std::printf("[ live ] reel 0/2 stopped: silent on platform 0 after %.2f ms (%s)\n", ms, e->text);
    EXPECT_LT(ms, 10.0);
    EXPECT_TRUE(other == nullptr || other->stamp_ns > e->stamp_ns + 20'000'000)
        << "the right platform lost a reel too: " << other->text;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    b0.pump();
    b0.reset_states();
    ASSERT_EQ(::kill(reel, SIGCONT), 0);
    const std::int64_t t_cont = now_ns();
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    for (int i = 0; i < 50; ++i) {
      b0.pump();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    // The first status after SIGCONT may be ACTIVE: computed before the stop caught the process
    // between its control task and its send (seen in CI). Any later one is a resumed reel.
    EXPECT_FALSE(b0.active_after_first(2)) << "the stalled reel resumed tracking after SIGCONT";
    const bool reset = l.log("launch.out").find("cdli-reel-0-2 restarted") != std::string::npos;
    std::printf("[ live ] after SIGCONT: reel 0/2 %s\n",
                reset ? "reset by its IWDG and restarted" : (b0.seen(2) ? "reports a safe state" : "silent"));
    EXPECT_TRUE(l.bridge_says("SAFE_STOP"));
    (void)t_cont;
    EXPECT_EQ(l.stop(15000), 0);
    expect_all_gone(pids);
    return;
  }
  FAIL() << "three attempts without a quiet ACTIVE pre-condition (machine overloaded)";
}

// GIVEN both platforms ACTIVE WHEN the bridge is stopped with SIGSTOP (a host stall) THEN every
// reel of the right platform's first bus reports TIMEOUT (its safe state: ramp to tau_min, then
// the brake) within 20 ms on its own setpoint watchdog, and WHEN the bridge gets SIGCONT THEN it
// sees the reels out of tracking and raises a reel-fault SafetyEvent instead of resuming.
TEST(LiveFaults, StalledBridgeSigstopPutsTheReelsInTheirSafeStateAndSigcontRaisesAHazard) {
  (void)observer_realtime();
  for (int attempt = 0; attempt < 3; ++attempt) {
    Launch l("bstop" + std::to_string(attempt), {"--no-sim", "--no-vem"});
    ASSERT_TRUE(l.started(20000)) << l.log("launch.out");
    SafetyListener ev(l.domain());
    ASSERT_EQ(ev.error(), "");
    BusListener b2(l.bus(2), 0);
    std::int64_t active_ns = 0;
    if (!active_and_quiet(l, ev, active_ns)) {
      std::printf("[ live ] attempt %d: ACTIVE not reached or not held (load), again\n", attempt);
      continue;
    }
    bool tracking = wait_for(
        [&] {
          b2.pump();
          for (int i = 0; i < 4; ++i) {
            if (!b2.seen(i) || b2.status(i).state != static_cast<std::uint8_t>(protocol::ReelState::kActive))
              return false;
          }
          return true;
        },
        1000);
    if (!tracking) continue;
    const auto pids = l.pids();
    b2.reset_states();
    ASSERT_EQ(::kill(pids.at("cdli-bridge"), SIGSTOP), 0);
    const std::int64_t t_stop = now_ns();
    ASSERT_TRUE(wait_for(
        [&] {
          b2.pump();
          for (int i = 0; i < 4; ++i) {
            if (b2.first_in(i, protocol::ReelState::kTimeout) < 0) return false;
          }
          return true;
        },
        2000));
    for (int i = 0; i < 4; ++i) {
      const double ms = static_cast<double>(b2.first_in(i, protocol::ReelState::kTimeout) - t_stop) * 1e-6;
      std::printf("[ live ] bridge stopped: right reel %d in TIMEOUT after %.2f ms\n", i, ms);
      EXPECT_LT(ms, 20.0);  // 5 ms setpoint timeout + a status period; docs/bridge.md measured 5-7 ms
    }
    ASSERT_EQ(::kill(pids.at("cdli-bridge"), SIGCONT), 0);
    const std::int64_t t_cont = now_ns();
    const cdli_msg_SafetyEvent* e = nullptr;
    EXPECT_TRUE(wait_for(
        [&] {  // Stamped at the bridge's first cycle after the stall: its deadline, before SIGCONT.
          return (e = ev.first(control::kHazReelFault | control::kHazReelSilent, -1, t_stop)) != nullptr;
        },
        3000))
        << l.log("bridge.log");
    if (e != nullptr) {
      std::printf("[ live ] bridge resumed: %s after %.1f ms\n", e->text,
                  static_cast<double>(e->stamp_ns - t_cont) * 1e-6);
    }
    EXPECT_EQ(b2.rx().bad_crc, 0U);
    EXPECT_EQ(l.stop(15000), 0);
    expect_all_gone(pids);
    return;
  }
  FAIL() << "three attempts without a quiet ACTIVE pre-condition (machine overloaded)";
}
