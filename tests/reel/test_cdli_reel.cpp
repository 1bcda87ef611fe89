// SPDX-License-Identifier: Apache-2.0
// cdli-reel as a process on the UDP bus, driven by a host peer: it announces itself, takes a
// configuration over CAN, arms, homes and tracks, times out on its own when the host goes
// silent, latches the hardwired e-stop, and stops cleanly on SIGTERM.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <climits>
#include <cmath>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/mman.h>

#include "can/can_backends.hpp"
#include "host_peer.hpp"
#include "reel/hil_slot.hpp"

extern char** environ;

using namespace cdli;

namespace {

double now_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

struct ReelProcess {
  pid_t pid{-1};
  std::string nvm;
  ReelProcess(const std::string& bus, int node, const std::string& hil = "", const std::string& period_us = "") {
    nvm = "/tmp/cdli-test-reel-" + std::to_string(getpid()) + "-" + std::to_string(node) + ".nvm";
    (void)unlink(nvm.c_str());
    // A long emulated IWDG: the tests exercise the protocol, and a loaded CI machine can stall a
    // process for more than the default 100 ms.
    std::vector<std::string> args = {CDLI_REEL_BIN, "--node", std::to_string(node), "--bus", bus,
                                     "--params",    nvm,      "--watchdog-ms",      "2000"};
    if (!hil.empty()) {
      args.push_back("--hil");
      args.push_back(hil);
    }
    if (!period_us.empty()) {
      args.push_back("--period-us");
      args.push_back(period_us);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid, CDLI_REEL_BIN, nullptr, nullptr, argv.data(), environ) != 0) pid = -1;
  }
  ~ReelProcess() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    (void)unlink(nvm.c_str());
    (void)unlink((nvm + ".reset").c_str());
  }
  int stop() {
    kill(pid, SIGTERM);
    int st = 0;
    const double t0 = now_s();
    while (waitpid(pid, &st, WNOHANG) == 0) {
      if (now_s() - t0 > 5.0) return -1;
      usleep(10000);
    }
    pid = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
};

// Runs the host side at 1 kHz for `seconds`, calling `each(t)` every cycle.
template <typename F>
void run(test::HostPeer& host, double seconds, F&& each) {
  const double t0 = now_s();
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  while (now_s() - t0 < seconds) {
    next.tv_nsec += 1000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    host.poll();
    each(now_s() - t0);
  }
}

std::string unique_bus() {
  const unsigned p = static_cast<unsigned>(getpid());
  return "udp:239.66." + std::to_string((p >> 8) & 0xFFU) + "." + std::to_string(p & 0xFFU) + ":47100";
}

}  // namespace

namespace {
// One run of the configure-arm-home-track-timeout scenario against a fresh cdli-reel.
struct TrackRun {
  bool started{false};
  std::uint32_t heartbeats{0U};
  std::uint32_t fw_version{0U};
  std::uint16_t boot_faults{0U};
  std::uint8_t param_result{0xFFU};
  int active_cycles{0};
  float max_err_N{0.0F};
  double timeout_seen_s{-1.0};
  std::uint8_t state{0U};
  std::uint16_t faults{0U};
  bool loop_timing_tripped{false};  // the machine stalled the process: not the behaviour under test
  int stop_status{-1};
};

TrackRun track_run() {
  TrackRun r;
  const std::string bus = unique_bus();
  auto port = can::open_port(bus);
  if (!port.port) return r;
  ReelProcess reel(bus, 2);
  if (reel.pid <= 0) return r;
  r.started = true;
  test::HostPeer host(*port.port, 2U);

  // It announces itself (heartbeat with version) within a second.
  run(host, 1.0, [&](double t) {
    if (static_cast<int>(t * 1000) % 100 == 0) host.heartbeats();
  });
  r.heartbeats = static_cast<std::uint32_t>(host.heartbeats_seen);
  r.fw_version = host.heartbeat.fw_version;
  r.boot_faults = host.status.faults;

  // Configure a Linux-friendly timeout, save, clear, arm, home at 1.5 m, then track 300 N.
  bool sent[6] = {};
  double last_setpoint_s = 0.0;
  run(host, 6.0, [&](double t) {
    if (static_cast<int>(t * 1000) % 100 == 0) host.heartbeats();
    if (!sent[0] && t > 0.05) sent[0] = host.param(protocol::ParamOp::kSet, 30U, 0.020F);
    if (!sent[1] && t > 0.10) sent[1] = host.param(protocol::ParamOp::kSave, 0U, 0.0F);
    if (!sent[2] && t > 0.30) sent[2] = host.command(protocol::Command::kClearFaults);
    if (!sent[3] && t > 0.40) sent[3] = host.command(protocol::Command::kArm);
    if (!sent[4] && t > 0.90) sent[4] = host.command(protocol::Command::kSetLengthOffset, 1500000);
    // Armed reels expect a setpoint every cycle: hold-minimum until homed, then track.
    if (t > 0.35 && t <= 1.0) (void)host.setpoint(30.0F, protocol::SetpointMode::kHoldMinimum);
    if (t > 1.0 && t < 4.0) {
      (void)host.setpoint(300.0F);
      last_setpoint_s = t;
      if (host.status.state == static_cast<std::uint8_t>(protocol::ReelState::kActive)) {
        ++r.active_cycles;
        if (t > 2.0) r.max_err_N = std::max(r.max_err_N, std::fabs(host.status.tension_N - 300.0F));
      }
    }
    if ((host.status.faults & protocol::kFaultLoopTiming) != 0U) r.loop_timing_tripped = true;
    if (t > 4.0 && r.timeout_seen_s < 0.0 &&
        host.status.state == static_cast<std::uint8_t>(protocol::ReelState::kTimeout)) {
      r.timeout_seen_s = t - last_setpoint_s;
    }
  });
  r.param_result = host.response.result;
  r.state = host.status.state;
  r.faults = host.status.faults;
  r.stop_status = reel.stop();
  return r;
}
}  // namespace

// The reel process end to end over the UDP bus. A run in which the reel's own loop-timing
// supervision tripped (kFaultLoopTiming: the loaded machine stalled the process for over 25 ms,
// or 10 periods in a row, which under ASan on 2 shared cores happens) is run again, at most
// three times; the last run asserts whatever happened.
TEST(CdliReel, ConfiguresArmsHomesTracksTimesOutAndStopsCleanly) {
  TrackRun r;
  for (int attempt = 0; attempt < 3; ++attempt) {
    r = track_run();
    ASSERT_TRUE(r.started) << "could not open the bus or start cdli-reel";
    if (!r.loop_timing_tripped || attempt == 2) break;
    std::printf("[ retry    ] the reel's loop timing tripped (faults 0x%x): the machine stalled it; again\n",
                static_cast<unsigned>(r.faults));
  }
  ASSERT_GT(r.heartbeats, 0U) << "no heartbeat from cdli-reel";
  EXPECT_EQ(r.fw_version, 0x000100U);
  EXPECT_EQ(r.boot_faults & protocol::kFaultConfig, protocol::kFaultConfig) << "fresh storage: defaults";
  EXPECT_EQ(r.param_result, 0U);
  EXPECT_GT(r.active_cycles, 2000) << "state " << int(r.state) << " faults 0x" << std::hex << r.faults;
  EXPECT_LT(r.max_err_N, 60.0F) << "tracking 300 N on the built-in plant";
  ASSERT_GE(r.timeout_seen_s, 0.0) << "the reel did not time out when the host went silent";
  // 20 ms configured; the host sees it one status frame later, plus scheduling.
  EXPECT_LT(r.timeout_seen_s, 0.060);
  std::printf("[ figure   ] tracking max error after 1 s = %.1f N; timeout seen by the host after %.1f ms\n",
              static_cast<double>(r.max_err_N), r.timeout_seen_s * 1e3);
  EXPECT_EQ(r.stop_status, 0) << "SIGTERM must stop cdli-reel cleanly";
}

TEST(CdliReel, HardwiredEStopLatchesEStop) {
  const std::string bus = unique_bus();
  auto port = can::open_port(bus);
  ASSERT_TRUE(port.port) << port.error;
  ReelProcess reel(bus, 5);
  ASSERT_GT(reel.pid, 0);
  test::HostPeer host(*port.port, 5U);
  run(host, 0.5, [&](double) {});
  kill(reel.pid, SIGUSR1);
  run(host, 0.5, [&](double) {});
  EXPECT_EQ(host.status.state, static_cast<std::uint8_t>(protocol::ReelState::kEStop));
  EXPECT_NE(host.status.faults & protocol::kFaultEStop, 0U);
  EXPECT_EQ(reel.stop(), 0);
}

TEST(CdliReel, MissingBusInterfaceGivesAClearErrorAndExitCode) {
  ReelProcess reel("socketcan:cdli-nosuch", 0);
  ASSERT_GT(reel.pid, 0);
  int st = 0;
  waitpid(reel.pid, &st, 0);
  reel.pid = -1;
  EXPECT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 1);
}

// A simulator-side HIL region (what cdli-sim creates), removed again at the end of the test.
struct SimRegion {
  std::string name;
  board::HilRegion* region{nullptr};
  explicit SimRegion(const std::string& inst, std::uint32_t sync_period_us = 0U) : name("/cdli-hil-" + inst) {
    const int fd = shm_open(name.c_str(), O_CREAT | O_RDWR | O_TRUNC, 0600);
    if (fd < 0) return;
    const bool sized = ftruncate(fd, static_cast<off_t>(sizeof(board::HilRegion))) == 0;
    void* mem = sized ? mmap(nullptr, sizeof(board::HilRegion), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0) : MAP_FAILED;
    close(fd);
    if (mem == MAP_FAILED) return;
    region = new (mem) board::HilRegion{};
    region->sync_period_us = sync_period_us;
    region->magic = board::kHilMagic;
    region->version = board::kHilVersion;
    region->slots = board::kHilSlots;
  }
  ~SimRegion() {
    if (region != nullptr) munmap(region, sizeof(board::HilRegion));
    shm_unlink(name.c_str());
  }
  SimRegion(const SimRegion&) = delete;
  SimRegion& operator=(const SimRegion&) = delete;
};

// A healthy reel's sensors at ~40 N.
board::HilSensors healthy_sensors() {
  board::HilSensors s{};
  s.adc_counts = 55U;
  s.encoder_ok = 1U;
  s.bus_voltage_V = 320.0F;
  s.temperature_C = 30.0F;
  return s;
}

TEST(CdliReel, HilSlotCarriesSensorsInAndActuatorsOut) {
  // GIVEN a simulator-side HIL region with slot 1 filled with a healthy reel's sensors
  const std::string inst = "t" + std::to_string(getpid());
  SimRegion sim(inst);
  ASSERT_NE(sim.region, nullptr);
  board::HilRegion* region = sim.region;
  board::HilSensors s = healthy_sensors();
  board::seqlock_write(region->slot[1].sensors_seq, region->slot[1].sensors, s);

  const std::string bus = unique_bus();
  auto port = can::open_port(bus);
  ASSERT_TRUE(port.port) << port.error;
  ReelProcess reel(bus, 1, inst);
  ASSERT_GT(reel.pid, 0);
  test::HostPeer host(*port.port, 1U);
  // WHEN it runs for half a second
  run(host, 0.5, [&](double t) {
    s.adc_counts = static_cast<std::uint16_t>(55U + (static_cast<unsigned>(t * 1000.0) & 1U));  // sensor noise
    board::seqlock_write(region->slot[1].sensors_seq, region->slot[1].sensors, s);
  });
  board::HilActuators a{};
  ASSERT_TRUE(board::seqlock_read(region->slot[1].actuators_seq, region->slot[1].actuators, a));
  // THEN its actuators tick at ~1 kHz with the brake on, and its status reports the HIL tension
  EXPECT_GT(a.tick, 300U);
  EXPECT_EQ(a.brake, 1U);
  EXPECT_EQ(a.enable, 0U);
  EXPECT_NEAR(host.status.tension_N, 55.0F * 3000.0F / 4095.0F, 2.0F);
  // AND the hardwired e-stop of the HIL slot latches ESTOP
  s.estop = 1U;
  run(host, 0.3, [&](double) { board::seqlock_write(region->slot[1].sensors_seq, region->slot[1].sensors, s); });
  EXPECT_EQ(host.status.state, static_cast<std::uint8_t>(protocol::ReelState::kEStop));
  EXPECT_EQ(reel.stop(), 0);
}

// Synchronous boards (hil_slot.hpp): the simulator's tick starts the reel's control period, and
// the reel answers each tick it ran; without ticks it falls back to its own clock (1.25 periods).
TEST(CdliReel, SynchronousHilBoardRunsOnTheSimulatorsTickAndAnswersEachOne) {
  const std::string inst = "s" + std::to_string(getpid());
  SimRegion sim(inst, 1000U);
  ASSERT_NE(sim.region, nullptr);
  board::HilRegion* region = sim.region;
  board::HilSensors s = healthy_sensors();
  board::seqlock_write(region->slot[2].sensors_seq, region->slot[2].sensors, s);
  const std::string bus = unique_bus();
  ReelProcess reel(bus, 2, inst);
  ASSERT_GT(reel.pid, 0);
  auto actuator_tick = [&] {
    board::HilActuators a{};
    EXPECT_TRUE(board::seqlock_read(region->slot[2].actuators_seq, region->slot[2].actuators, a));
    return a.tick;
  };
  // GIVEN the reel up (it has run its own periods while no tick came)
  const double t_up = now_s();
  while (actuator_tick() == 0U && now_s() - t_up < 5.0) usleep(1000);
  ASSERT_GT(actuator_tick(), 0U);
  // WHEN a fast simulator ticks 300 times, 0.7 ms apart
  constexpr int kTicks = 300;
  constexpr long kSpacing_ns = 700000L;
  int answered = 0;
  const std::uint32_t periods_before = actuator_tick();
  timespec at{};
  clock_gettime(CLOCK_MONOTONIC, &at);
  for (int k = 0; k <= kTicks; ++k) {
    at.tv_nsec += kSpacing_ns;
    if (at.tv_nsec >= 1000000000L) {
      at.tv_nsec -= 1000000000L;
      ++at.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
    if (k > 0 && region->acks.load(std::memory_order_acquire) == 1U) ++answered;  // the last tick's
    if (k == kTicks) break;
    s.adc_counts = static_cast<std::uint16_t>(55U + (static_cast<unsigned>(k) & 1U));
    board::seqlock_write(region->slot[2].sensors_seq, region->slot[2].sensors, s);
    region->expected.store(1U);
    region->acks.store(0U);
    (void)region->tick_seq.fetch_add(1U, std::memory_order_release);
    board::hil_futex_wake(region->tick_seq, INT_MAX);
  }
  const std::uint32_t periods = actuator_tick() - periods_before;
  // THEN it ran one control period per tick, at the simulator's rate (on its own 1 kHz clock it
  // would have run 210) and answered each (a few missed: the CI machine's stalls)
  EXPECT_GE(answered, kTicks * 90 / 100);
  EXPECT_GE(periods, static_cast<std::uint32_t>(kTicks * 90 / 100));
  EXPECT_LE(periods, static_cast<std::uint32_t>(kTicks + 5));
  // WHEN the ticks stop THEN it runs on its own clock, one period per 1.25 ms
  const std::uint32_t before_own = actuator_tick();
  usleep(250000);
  const std::uint32_t own = actuator_tick() - before_own;
  EXPECT_GE(own, 150U);
  EXPECT_LE(own, 210U);
  EXPECT_EQ(reel.stop(), 0);
}

// The Linux board's control period is configuration (`--period-us`, default 1000): GIVEN a
// simulator-side HIL region WHEN one reel runs at the default and one at 500 us for the same
// time THEN the second ticks about twice as often (the slot's tick counter is the oracle); a
// period outside 200..10000 us is refused at start with the usage, not run.
TEST(CdliReel, ControlPeriodIsConfigurationAndTheSlotsTickCounterFollowsIt) {
  const std::string inst = "p" + std::to_string(getpid());
  SimRegion sim(inst);
  ASSERT_NE(sim.region, nullptr);
  board::HilRegion* region = sim.region;
  const board::HilSensors s = healthy_sensors();
  board::seqlock_write(region->slot[1].sensors_seq, region->slot[1].sensors, s);
  board::seqlock_write(region->slot[2].sensors_seq, region->slot[2].sensors, s);
  const std::string bus = unique_bus();
  auto port = can::open_port(bus);
  ASSERT_TRUE(port.port) << port.error;
  ReelProcess slow(bus, 1, inst);
  ReelProcess fast(bus, 2, inst, "500");
  ASSERT_GT(slow.pid, 0);
  ASSERT_GT(fast.pid, 0);
  auto tick = [&](int slot) {
    board::HilActuators a{};
    (void)board::seqlock_read(region->slot[slot].actuators_seq, region->slot[slot].actuators, a);
    return a.tick;
  };
  const double t_up = now_s();
  while ((tick(1) == 0U || tick(2) == 0U) && now_s() - t_up < 5.0) usleep(1000);
  ASSERT_GT(tick(1), 0U);
  ASSERT_GT(tick(2), 0U);
  const std::uint32_t s0 = tick(1);
  const std::uint32_t f0 = tick(2);
  const double t0 = now_s();
  usleep(500000);
  const double dt = now_s() - t0;
  const double slow_hz = static_cast<double>(tick(1) - s0) / dt;
  const double fast_hz = static_cast<double>(tick(2) - f0) / dt;
  std::printf("[ reel ] --period-us 1000: %.0f ticks/s, 500: %.0f ticks/s\n", slow_hz, fast_hz);
  EXPECT_GT(slow_hz, 600.0);
  EXPECT_LT(slow_hz, 1100.0);
  EXPECT_GT(fast_hz / slow_hz, 1.6);
  EXPECT_LT(fast_hz, 2100.0);
  EXPECT_EQ(slow.stop(), 0);
  EXPECT_EQ(fast.stop(), 0);

  for (const char* bad : {"50", "20000", "abc"}) {
    ReelProcess refused(bus, 3, inst, bad);
    ASSERT_GT(refused.pid, 0);
    int st = 0;
    ASSERT_EQ(waitpid(refused.pid, &st, 0), refused.pid);
    refused.pid = -1;
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2) << "--period-us " << bad;
  }
}
