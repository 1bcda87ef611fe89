// SPDX-License-Identifier: Apache-2.0
// A restarted bridge must not report READY while reels are latched (TIMEOUT, FAULT, ESTOP).
// 1. latched_reels()/describe_latched() on a real ReelLink on an in-memory bus fed with frames
//    encoded by hand: the state from a fresh status, else from the heartbeat, never from a reel
//    not heard; the text names each reel and its state.
// 2. The whole bridge against 16 real firmware cores (fw::ReelController on the fake HAL and the
//    reel plant, tests/control/fw_machine.hpp) on four UDP buses, stepped by one thread on a
//    simulated clock: a previous host arms left reel 2 and right reel 5 and dies, so their own
//    setpoint watchdogs latch them in TIMEOUT (the firmware's state, read from the cores
//    themselves, is the oracle). A new bridge then holds SELF_TEST naming both, refuses arming,
//    sends no ClearFaults on its own; the operator's clear faults releases them and it is READY.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "cdli/bridge/bridge.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/dds/node.hpp"
#include "cdli/protocol/protocol.hpp"
#include "common.hpp"
#include "fw_machine.hpp"
#include "reel_link_rig.hpp"

using namespace cdli;
using namespace cdli::protocol;
using Clock = std::chrono::steady_clock;

namespace {

struct MemRig : bridge_test::ReelLinkRig {
  using ReelLinkRig::ReelLinkRig;
  void heartbeat(std::uint8_t node, ReelState s, std::uint8_t seq) {
    NodeHeartbeat hb{};
    hb.epoch = static_cast<std::uint16_t>(0x7100U + node);
    hb.state = static_cast<std::uint8_t>(s);
    hb.seq = seq;
    send(hb, node, 0U);
  }
  void status(std::uint8_t node, ReelState s, std::uint8_t seq) {
    ReelStatus st{};
    st.state = static_cast<std::uint8_t>(s);
    st.seq = seq;
    send(st, node, static_cast<std::uint16_t>(0x7100U + node));
  }
};

}  // namespace

TEST(BridgeSelfTest, LatchedReelsFromStatusElseHeartbeatAndNeverAReelNotHeard) {
  MemRig r("mem:bridge-selftest-latched");
  // Node 0 IDLE, 1 TIMEOUT, 2 FAULT (status), 3 ESTOP by heartbeat only.
  r.heartbeat(0, ReelState::kIdle, 0);
  r.heartbeat(1, ReelState::kTimeout, 0);
  r.heartbeat(2, ReelState::kFault, 0);
  r.heartbeat(3, ReelState::kEStop, 0);
  r.status(0, ReelState::kIdle, 0);
  r.status(1, ReelState::kTimeout, 0);
  r.status(2, ReelState::kFault, 0);
  r.link.poll();
  const std::array<const control::ReelLink*, 4> links{&r.link, nullptr, nullptr, nullptr};
  bridge::LatchedReels l = bridge::latched_reels(links);
  EXPECT_EQ(bridge::latched_state(l, 0, 0), 0U);
  EXPECT_EQ(bridge::latched_state(l, 0, 1), static_cast<std::uint8_t>(ReelState::kTimeout));
  EXPECT_EQ(bridge::latched_state(l, 0, 2), static_cast<std::uint8_t>(ReelState::kFault));
  EXPECT_EQ(bridge::latched_state(l, 0, 3), static_cast<std::uint8_t>(ReelState::kEStop));
  EXPECT_EQ(bridge::describe_latched(l), "left reel 1 TIMEOUT, left reel 2 FAULT, left reel 3 ESTOP");
  // WHEN node 1's status says IDLE (cleared) while its older heartbeat still says TIMEOUT, THEN
  // the newer status wins.
  r.status(1, ReelState::kIdle, 1);
  r.link.poll();
  l = bridge::latched_reels(links);
  EXPECT_EQ(bridge::latched_state(l, 0, 1), 0U);
  // WHEN a newer heartbeat says FAULT while node 0's status (IDLE) has aged THEN the heartbeat wins.
  r.link.poll();
  r.heartbeat(0, ReelState::kFault, 1);
  r.link.poll();
  l = bridge::latched_reels(links);
  EXPECT_EQ(bridge::latched_state(l, 0, 0), static_cast<std::uint8_t>(ReelState::kFault));
  EXPECT_EQ(bridge::describe_latched(l), "left reel 0 FAULT, left reel 2 FAULT, left reel 3 ESTOP");
  // Anything older than the bound counts for nothing: the reel is then not heard.
  for (int i = 0; i < 251; ++i) r.link.poll();
  EXPECT_EQ(bridge::latched_reels(links), 0U);
  EXPECT_EQ(bridge::describe_latched(0U), "");
  // The right platform's encoding: reel 5 (index 13).
  const bridge::LatchedReels right5 = static_cast<bridge::LatchedReels>(ReelState::kFault) << (4U * 13U);
  EXPECT_EQ(bridge::describe_latched(right5), "right reel 5 FAULT");
}

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr int kSlow = 4;  // the firmware cores run several times slower under the sanitizers
#else
constexpr int kSlow = 1;
#endif

// 16 firmware cores on the four UDP buses, stepped every 1 ms (simulated clock: a late step is
// only a late step, never a timeout), and a previous host on the victims' buses.
struct UdpMachine {
  control::testing::FwReel* reel(int p, int n) { return reels[static_cast<std::size_t>(p * 8 + n)].get(); }
  fwtest::FakeClock clock;
  std::array<std::string, 4> buses;
  std::vector<std::unique_ptr<control::testing::FwReel>> reels;
  std::array<std::unique_ptr<can::CanPort>, 4> prev_port{};
  std::array<std::unique_ptr<control::ReelLink>, 4> prev{};
  std::vector<std::pair<int, int>> victims;  // (platform, node)
  std::array<std::atomic<std::uint8_t>, 16> state{};
  std::atomic<bool> stop{false};
  std::atomic<bool> prev_alive{true};
  // One reel's status frames lost for mute_cycles steps (its firmware runs on): a few lost frames.
  std::atomic<int> mute_reel{-1};
  std::atomic<int> mute_cycles{0};
  std::thread th;

  UdpMachine(const std::vector<std::pair<int, int>>& v) : victims(v) {
    const int base = 45000 + static_cast<int>(getpid() % 4000) * 4;
    for (int b = 0; b < 4; ++b) buses[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(base + b);
    clock.t_us = 1000U;
    const mech::Machine& m = control::testing::machine();
    for (std::uint8_t p = 0; p < 2; ++p) {
      for (std::uint8_t n = 0; n < 8; ++n) {
        const mech::PlatformModel& pm = m.platform[p];
        const double rho = (pm.anchor[n] - pm.home.p - pm.home.Q * pm.attach_PF[n]).norm();
        reels.push_back(std::make_unique<control::testing::FwReel>(clock, buses[p * 2U + n / 4U], p, n, rho));
      }
    }
    for (const auto& [p, n] : victims) {
      const std::size_t b = static_cast<std::size_t>(p * 2 + n / 4);
      if (prev[b]) continue;
      prev_port[b] = can::open_port(buses[b]).port;
      control::ReelLinkConfig c;
      c.platform = static_cast<std::uint8_t>(p);
      c.first_node = static_cast<std::uint8_t>((n / 4) * 4);
      c.reel_count = 4;
      c.epoch = 0x2222;
      prev[b] = std::make_unique<control::ReelLink>(*prev_port[b], c);
    }
    th = std::thread([this] { run(); });
  }
  ~UdpMachine() {
    stop = true;
    th.join();
  }
  // The previous host: heartbeats, Arm to its victims while IDLE, hold-minimum setpoints; once
  // it dies (prev_alive false) it sends nothing more.
  void run() {
    std::uint16_t cycle = 0;
    auto next = Clock::now();
    while (!stop.load()) {
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
      if (Clock::now() > next + std::chrono::milliseconds(50)) next = Clock::now();  // no catch-up burst
      ++cycle;
      if (prev_alive.load()) {
        std::array<double, 8> tau{};
        tau.fill(control::testing::machine().tension_min_N);
        for (auto& l : prev) {
          if (!l) continue;
          l->poll();
          (void)l->heartbeat(control::HostState::kArmed);
          (void)l->setpoints(SetpointMode::kHoldMinimum, tau, cycle);
        }
        if (cycle % 20U == 0U) {
          for (const auto& [p, n] : victims) {
            if (reel(p, n)->ctl->state() == ReelState::kIdle) {
              (void)prev[static_cast<std::size_t>(p * 2 + n / 4)]->command(static_cast<std::uint8_t>(n), Command::kArm);
            }
          }
        }
      }
      clock.t_us += 1000U;
      const int muted = mute_cycles.load() > 0 ? mute_reel.load() : -1;
      if (muted >= 0) (void)mute_cycles.fetch_sub(1);
      for (std::size_t i = 0; i < reels.size(); ++i) {
        reels[i]->port->mute = static_cast<int>(i) == muted;
        reels[i]->step();
        state[i] = static_cast<std::uint8_t>(reels[i]->ctl->state());
      }
    }
  }
  [[nodiscard]] ReelState at(int p, int n) const {
    return static_cast<ReelState>(state[static_cast<std::size_t>(p * 8 + n)].load());
  }
};

template <typename Pred>
bool wait_for(Pred p, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms * kSlow);
  while (Clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return p();
}

// A bridge's options for the rig: its buses, no memory lock, no F/T or IMU node.
bridge::BridgeOptions rig_options(const UdpMachine& m) {
  bridge::BridgeOptions opt;
  opt.config_path = mech::default_config_path();
  opt.buses = m.buses;
  opt.rt.lock_memory = false;
  opt.control.require_sensors = false;
  return opt;
}

// A new bridge on the rig's buses, its DDS side in a partition of the test's own (`name`),
// watched by a SafetyEvent reader as the dashboard's. Empty on success, else what failed.
std::string start_watched_bridge(const UdpMachine& m, const std::string& name, dds::Node& watcher, bridge::Bridge& br) {
  dds::NodeOptions wo;
  wo.machine = name;
  std::string e = watcher.open(wo);
  if (!e.empty()) return e;
  if (watcher.reader(dds::Topic::kSafetyEvent) <= 0) return "no SafetyEvent reader";
  bridge::BridgeOptions opt = rig_options(m);
  opt.machine = name;
  e = br.open(opt);
  if (!e.empty()) return e;
  br.start();
  return {};
}

}  // namespace

TEST(BridgeSelfTest, RestartedBridgeWithReelsLatchedInTimeoutNamesThemRefusesReadyAndClearFaultsReleasesThem) {
  UdpMachine m({{0, 2}, {1, 5}});
  // GIVEN a previous host armed two reels and died: each latches TIMEOUT on its own watchdog.
  ASSERT_TRUE(
      wait_for([&] { return m.at(0, 2) == ReelState::kPretension && m.at(1, 5) == ReelState::kPretension; }, 5000))
      << "reel states " << static_cast<int>(m.at(0, 2)) << " " << static_cast<int>(m.at(1, 5));
  m.prev_alive = false;
  ASSERT_TRUE(wait_for([&] { return m.at(0, 2) == ReelState::kTimeout && m.at(1, 5) == ReelState::kTimeout; }, 5000));

  // WHEN a new bridge starts on the same buses (its DDS side in a partition of this test's own,
  // watched by a SafetyEvent reader as the dashboard's).
  dds::Node watcher;
  bridge::Bridge br;
  ASSERT_EQ(start_watched_bridge(m, "selftest-" + std::to_string(getpid()), watcher, br), "");
  // THEN its self-test names both reels and their latched state ...
  ASSERT_TRUE(wait_for([&] { return br.latched_text() == "left reel 2 TIMEOUT, right reel 5 TIMEOUT"; }, 10000))
      << "latched: '" << br.latched_text() << "', state " << control::to_string(br.state()) << ": " << br.reason();
  // ... and says so in a SafetyEvent per change (compact: L2T = left reel 2 TIMEOUT; the first
  // may name one reel if the other's status came a cycle later) ...
  const std::string want = "self-test holds, clear faults to release: L2T R5T";
  std::string event_text;
  EXPECT_TRUE(wait_for(
      [&] {
        std::array<cdli_msg_SafetyEvent, 8> ev{};
        const int n = watcher.take(dds::Topic::kSafetyEvent, ev.data(), sizeof(cdli_msg_SafetyEvent), 8);
        for (int i = 0; i < n; ++i) event_text = ev[static_cast<std::size_t>(i)].text;
        return event_text == want;
      },
      10000))
      << "last event: '" << event_text << "'";
  // ... and it holds SELF_TEST, never READY, refuses arming and clears nothing on its own.
  ASSERT_TRUE(br.request(bridge::RtOp::kArm));
  bool ever_ready = false;
  const auto hold_end = Clock::now() + std::chrono::milliseconds(1500);
  while (Clock::now() < hold_end) {
    ever_ready = ever_ready || br.state() == control::HostState::kReady || br.state() == control::HostState::kArmed;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_FALSE(ever_ready);
  EXPECT_EQ(br.state(), control::HostState::kSelfTest);
  EXPECT_NE(std::string(br.reason()).find("latched"), std::string::npos) << br.reason();
  EXPECT_EQ(br.clears_sent(), 0U);
  EXPECT_EQ(m.at(0, 2), ReelState::kTimeout);  // the firmware's own state: not cleared
  EXPECT_EQ(m.at(1, 5), ReelState::kTimeout);
  EXPECT_EQ(m.at(0, 0), ReelState::kIdle);  // and the refused arm armed nobody
  EXPECT_EQ(m.at(1, 7), ReelState::kIdle);

  // WHEN the operator clears faults THEN only the two latched reels get ClearFaults (one each,
  // or a second if the first was lost), they go IDLE and the bridge is READY.
  ASSERT_TRUE(br.request(bridge::RtOp::kClearFaults));
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kReady; }, 5000))
      << "state " << control::to_string(br.state()) << ": " << br.reason() << " latched '" << br.latched_text() << "'";
  EXPECT_GE(br.clears_sent(), 2U);
  EXPECT_LE(br.clears_sent(), 4U);
  EXPECT_EQ(br.latched(), 0U);
  EXPECT_EQ(m.at(0, 2), ReelState::kIdle);
  EXPECT_EQ(m.at(1, 5), ReelState::kIdle);
  br.stop();
}

TEST(BridgeSelfTest, ClearFaultsWithNothingLatchedIsARefusalNamingWhy) {
  UdpMachine m({});
  bridge::BridgeOptions opt = rig_options(m);
  opt.dds = false;
  bridge::Bridge br;
  ASSERT_EQ(br.open(opt), "");
  br.start();
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kReady; }, 10000)) << br.reason();
  ASSERT_TRUE(br.request(bridge::RtOp::kClearFaults));
  ASSERT_TRUE(wait_for([&] { return std::string(br.reason()).find("no reel is latched") != std::string::npos; }, 2000))
      << br.reason();
  EXPECT_EQ(br.clears_sent(), 0U);
  EXPECT_EQ(br.state(), control::HostState::kReady);
  br.stop();
}

namespace {

// One attempt; `again` when this machine stalled the rig itself (the other platform's reels went
// silent too, or every reel at once): a stall of the stepping thread is not the fault under test.
void readmission_scenario(bool last, bool& again) {
  again = false;
  UdpMachine m({});
  dds::Node watcher;
  bridge::Bridge br;
  ASSERT_EQ(start_watched_bridge(m, "readmit-" + std::to_string(getpid()), watcher, br), "");
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kReady; }, 10000))
      << control::to_string(br.state()) << ": " << br.reason();
  ASSERT_TRUE(br.request(bridge::RtOp::kArm));
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kArmed; }, 10000))
      << control::to_string(br.state()) << ": " << br.reason();
  ASSERT_TRUE(br.request(bridge::RtOp::kActivate));
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kActive; }, 10000))
      << control::to_string(br.state()) << ": " << br.reason();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const bool quiet_before = br.reel_silent_recoveries(0) == 0U && br.reel_silent_recoveries(1) == 0U &&
                            br.state() == control::HostState::kActive;

  m.mute_reel = 2;
  m.mute_cycles = 12;
  const bool readmitted = wait_for([&] { return br.reel_silent_recoveries(0) >= 1U; }, 5000);
  std::vector<cdli_msg_SafetyEvent> got;
  (void)wait_for(
      [&] {
        std::array<cdli_msg_SafetyEvent, 8> ev{};
        const int n = watcher.take(dds::Topic::kSafetyEvent, ev.data(), sizeof(cdli_msg_SafetyEvent), 8);
        for (int i = 0; i < n; ++i) got.push_back(ev[static_cast<std::size_t>(i)]);
        for (const auto& e : got) {
          if (e.code == bridge::kEventReelReadmitted && e.platform == 0U) return true;
        }
        return false;
      },
      5000);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const bool stalled = !quiet_before || br.reel_silent_recoveries(1) != 0U || br.reel_silent_recoveries(0) > 1U;
  if (stalled && !last) {
    std::printf("[ bridge ] the rig stalled (re-admissions %llu/%llu, %s): again\n",
                static_cast<unsigned long long>(br.reel_silent_recoveries(0)),
                static_cast<unsigned long long>(br.reel_silent_recoveries(1)), control::to_string(br.state()));
    again = true;
    br.stop();
    return;
  }
  EXPECT_TRUE(readmitted);
  int readmissions = 0;
  for (const auto& e : got) {
    if (e.code != bridge::kEventReelReadmitted) continue;
    ++readmissions;
    std::printf("[ bridge ] SafetyEvent severity %u platform %u reel %u: %s\n", e.severity, e.platform, e.reel, e.text);
    EXPECT_EQ(e.platform, 0U);
    EXPECT_EQ(e.reel, 2U);
    EXPECT_EQ(e.severity, 1U);
    const std::string t = e.text;
    EXPECT_EQ(t.rfind("platform 0: reel 2 silent ", 0), 0U) << t;
    EXPECT_NE(t.find("re-admitted (1 so far)"), std::string::npos) << t;
  }
  EXPECT_EQ(readmissions, 1);
  EXPECT_EQ(br.state(), control::HostState::kActive) << br.reason();
  EXPECT_EQ(br.reel_silent_recoveries(1), 0U);
  br.stop();
}

}  // namespace

// GIVEN the bridge ACTIVE on both platforms against the 16 firmware cores WHEN left reel 2's
// status frames are lost for 12 ms (its firmware runs on) THEN the bridge rides through it: the
// reel is silent, redistributed, heard again and re-admitted without a stop, and the operator is
// told on DDS: one SafetyEvent (warning, code kEventReelReadmitted) naming platform 0, reel 2 and
// the silence's length, and none for the other platform.
TEST(BridgeSafetyEvents, AReelSilentShorterThanTheRideThroughIsReadmittedAndTheOperatorIsToldOnDds) {
  constexpr int kAttempts = 3;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    bool again = false;
    readmission_scenario(attempt == kAttempts - 1, again);
    if (!again) break;
  }
}
