// SPDX-License-Identifier: Apache-2.0
// The live system's host against 16 real cdli-reel processes (each with its built-in plant) on
// the shipped four UDP buses: the bridge self-tests, arms, homes and activates both platforms;
// a reel killed with SIGKILL is detected as silent on its platform only, which goes to its
// controlled stop while the other keeps control; a stopped bridge leaves every reel in its safe
// state through the reels' own setpoint watchdog. The platforms do not move (the reels' plants
// hold their far ends), so the homed lengths stay consistent and the DKP holds the home pose.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "can/can_backends.hpp"
#include "cdli/bridge/bridge.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"

extern char** environ;

#if defined(__SANITIZE_ADDRESS__)
#define CDLI_SANITIZED 1
#else
#define CDLI_SANITIZED 0
#endif

using namespace cdli;
using Clock = std::chrono::steady_clock;

namespace {

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  return posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) == 0 ? pid : -1;
}

struct Reels {
  std::array<pid_t, 16> pid{};
  ~Reels() {
    for (pid_t p : pid) {
      if (p > 0) (void)kill(p, SIGTERM);
    }
    for (pid_t p : pid) {
      if (p > 0) (void)waitpid(p, nullptr, 0);
    }
  }
};

template <typename Pred>
bool wait_for(Pred p, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return p();
}

}  // namespace

namespace {
// One run of the scenario below. A run whose bridge raised hazards before any fault was spoiled by
// the shared machine's load (the live system's false alarms, issue 8), not by the fault under
// test: `again` asks for another run, except on the last one, which asserts it.
void sixteen_reel_scenario(int attempt, bool last, bool& again) {
  const int base = 40000 + static_cast<int>(getpid() % 5000) * 4;
  std::array<std::string, 4> buses;
  for (int b = 0; b < 4; ++b) buses[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(base + b);
  Reels reels;
  for (int p = 0; p < 2; ++p) {
    for (int n = 0; n < 8; ++n) {
      const std::string params = "/tmp/cdli-bridge-test-" + std::to_string(getpid()) + "-" + std::to_string(p) + "-" +
                                 std::to_string(n) + ".nvm";
      (void)unlink(params.c_str());
      const std::vector<std::string> common{
          CDLI_REEL_BIN, "--node",          std::to_string(n),
          "--platform",  std::to_string(p), "--params",
          params,        "--bus",           buses[static_cast<std::size_t>(p * 2 + n / 4)]};
      std::vector<std::string> prov = common;
      prov.emplace_back("--provision");
      const pid_t pp = spawn(prov);
      ASSERT_GT(pp, 0);
      int status = 0;
      ASSERT_EQ(waitpid(pp, &status, 0), pp);
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "provisioning reel " << p << "/" << n;
      std::vector<std::string> run = common;
      run.insert(run.end(), {"--watchdog-ms", "5000", "--run-for-s", "120"});
      reels.pid[static_cast<std::size_t>(p * 8 + n)] = spawn(run);
      ASSERT_GT(reels.pid[static_cast<std::size_t>(p * 8 + n)], 0);
    }
  }

  bridge::BridgeOptions opt;
  opt.config_path = CDLI_CONFIG;
  opt.buses = buses;
  opt.dds = false;
  opt.rt.lock_memory = false;           // a test process (and ASan's shadow) must not be locked in RAM
  opt.control.require_sensors = false;  // no F/T or IMU node processes in this test
  bridge::Bridge br;
  ASSERT_EQ(br.open(opt), "");
  br.start();

  // GIVEN the bridge sees every reel WHEN the operator arms and activates THEN both are ACTIVE.
  const bool ready = wait_for([&] { return br.state() == control::HostState::kReady; }, 15000);
  if (!ready) {
    for (std::size_t i = 0; i < 16; ++i) {
      int st = 0;
      if (waitpid(reels.pid[i], &st, WNOHANG) == reels.pid[i]) {
        std::printf("reel %zu exited (status %d)\n", i, st);
        reels.pid[i] = 0;
      }
    }
  }
  ASSERT_TRUE(ready) << "state " << control::to_string(br.state()) << ": " << br.reason();
  ASSERT_TRUE(br.request(bridge::RtOp::kArm));
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kArmed; }, 10000))
      << "state " << control::to_string(br.state());
  ASSERT_TRUE(br.request(bridge::RtOp::kActivate));
  ASSERT_TRUE(wait_for([&] { return br.state() == control::HostState::kActive; }, 10000))
      << "state " << control::to_string(br.state());
  // A listener on the right platform's first bus, as an independent observer of the reels: it
  // learns each reel's epoch from its heartbeat and checks every status frame's CRC and seq.
  auto listen = can::open_port(buses[2]);
  ASSERT_TRUE(listen.port);
  std::array<protocol::E2eStream, 4> hb_stream{};
  std::array<protocol::E2eStream, 4> st_stream{};
  protocol::RxStats rx;
  std::array<std::int64_t, 4> safe_at{-1, -1, -1, -1};
  std::int64_t stop_ns = -1;
  auto pump = [&] {
    can::Frame f;
    while (listen.port->receive(f) == can::PortStatus::kOk) {
      std::uint8_t node = 0;
      if (f.id >= 0x600U && f.id <= 0x603U) {
        protocol::NodeHeartbeat hb{};
        if (protocol::receive(f, hb_stream[f.id - 0x600U], rx, hb, node)) {
          (void)st_stream[f.id - 0x600U].announce_epoch(hb.epoch);
        }
      } else if (f.id >= 0x100U && f.id <= 0x103U) {
        protocol::ReelStatus st{};
        if (protocol::receive(f, st_stream[f.id - 0x100U], rx, st, node) && stop_ns >= 0 &&
            st.state == static_cast<std::uint8_t>(protocol::ReelState::kTimeout) && safe_at[node] < 0) {
          safe_at[node] = rt::mono_ns();
        }
      }
    }
  };
  bridge::HazardEvent e;
  for (int i = 0; i < 300; ++i) {
    pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  int false_alarms = 0;
  while (br.take_hazard(e)) ++false_alarms;
  if (false_alarms > 0 && !last) {
    std::printf("[ bridge ] attempt %d: %d hazards before any fault (load), again\n", attempt, false_alarms);
    again = true;
    br.stop();
    return;
  }
  EXPECT_EQ(false_alarms, 0) << "hazards before any fault: the machine was too loaded for 1 kHz";

  // WHEN reel 2 of the left platform is killed THEN the bridge reports it silent on platform 0.
  const auto t_kill = Clock::now();
  const std::int64_t kill_ns = rt::mono_ns();
  ASSERT_EQ(kill(reels.pid[2], SIGKILL), 0);
  (void)waitpid(reels.pid[2], nullptr, 0);
  reels.pid[2] = 0;
  bool seen = false;
  std::int64_t detect_ns = 0;
  std::uint16_t right_hazards = 0;
  while (Clock::now() - t_kill < std::chrono::seconds(2) && !seen) {
    while (br.take_hazard(e)) {
      if (e.platform == 0 && (e.hazards & control::kHazReelSilent) != 0U && !seen) {
        seen = true;
        detect_ns = e.stamp_ns;
      }
      if (e.platform == 1) right_hazards = static_cast<std::uint16_t>(right_hazards | e.hazards);
    }
    pump();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(seen);
  const double detect_ms = static_cast<double>(detect_ns - kill_ns) * 1e-6;
  std::printf("[ bridge ] killed reel detected silent %.2f ms after SIGKILL\n", detect_ms);
  EXPECT_EQ(right_hazards, 0U) << "the right platform must keep control";
#if !CDLI_SANITIZED
  // 3 stale cycles at 1 kHz plus the last status's age: ~4 ms here (docs/bridge.md); the bound
  // leaves room for a loaded CI machine.
  EXPECT_LT(detect_ms, 10.0);
#endif
  rt::CycleSummary s;
  if (br.stats(s)) {
    std::printf("[ bridge ] %llu cycles, %.2f %% outside +-5 %%, compute p50 %.0f us p99.9 %.0f us\n",
                static_cast<unsigned long long>(s.cycles), 100.0 * s.miss_rate(), s.compute_p50_us, s.compute_p999_us);
  }

  // WHEN the bridge stops THEN the right platform's reels, which were tracking, leave ACTIVE on
  // their own (setpoint watchdog: TIMEOUT, the safe state) without any host.
  for (const protocol::E2eStream& st : st_stream) ASSERT_TRUE(st.epoch_known()) << "no heartbeat seen";
  br.stop();
  stop_ns = rt::mono_ns();
  const auto t_stop = Clock::now();
  while (Clock::now() - t_stop < std::chrono::seconds(2)) {
    pump();
    bool all = true;
    for (const std::int64_t t : safe_at) all = all && t >= 0;
    if (all) break;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  for (std::size_t n = 0; n < 4; ++n) {
    ASSERT_GE(safe_at[n], 0) << "right reel " << n << " never reported its safe state";
    const double ms = static_cast<double>(safe_at[n] - stop_ns) * 1e-6;
    std::printf("[ bridge ] right reel %zu in TIMEOUT %.2f ms after the bridge stopped\n", n, ms);
#if !CDLI_SANITIZED
    EXPECT_LT(ms, 20.0);  // 5 ms setpoint timeout + one status period; measured 5-7 ms
#endif
  }
  EXPECT_EQ(rx.bad_crc, 0U);
}
}  // namespace

TEST(BridgeLive, SixteenReelProcessesArmAKilledReelIsDetectedAndAStoppedBridgeLeavesThemSafe) {
  constexpr int kAttempts = 3;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    bool again = false;
    sixteen_reel_scenario(attempt, attempt == kAttempts - 1, again);
    if (!again) break;
  }
}
