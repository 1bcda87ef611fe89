// SPDX-License-Identifier: Apache-2.0
// cdli-sim's real-time core without processes (also under the sanitizers): the HIL region it
// creates, the run-time commands reaching the slots, the dead-board rule. The oracle for the
// slot contents is an independent sim::MachinePlant built from the same machine file (its encoder
// counts are exact, its ADC rails are the plant's own constants); time is given to tick(), so the
// stale-board rule is tested on a synthetic clock.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "cdli/control/machine_controller.hpp"
#include "cdli/live/live_sim.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/sim/machine_plant.hpp"
#include "reel/hil_slot.hpp"

using namespace cdli;

namespace {

struct Region {
  board::HilRegion* r{nullptr};
  explicit Region(const std::string& name) {
    const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
    if (fd < 0) return;
    void* p = ::mmap(nullptr, sizeof(board::HilRegion), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    (void)::close(fd);
    if (p != MAP_FAILED) r = static_cast<board::HilRegion*>(p);
  }
  ~Region() {
    if (r != nullptr) (void)::munmap(r, sizeof(board::HilRegion));
  }
  Region(const Region&) = delete;
  Region& operator=(const Region&) = delete;
  board::HilSensors sensors(int i) const {
    board::HilSensors s{};
    EXPECT_TRUE(board::seqlock_read(r->slot[i].sensors_seq, r->slot[i].sensors, s));
    return s;
  }
  void act(int i, const board::HilActuators& a) {
    board::seqlock_write(r->slot[i].actuators_seq, r->slot[i].actuators, a);
  }
};

// A simulator of its own (HIL instance, in-memory buses) with the fixture holding both platforms.
live::LiveSimConfig held_config(const std::string& tag) {
  live::LiveSimConfig cfg;
  cfg.hil_instance = "unit" + std::to_string(getpid()) + tag;
  for (int b = 0; b < 4; ++b) cfg.buses[static_cast<std::size_t>(b)] = "mem:livesim" + tag + std::to_string(b);
  cfg.fixture = live::FixtureMode::kHold;
  return cfg;
}

std::unique_ptr<live::LiveSim> make(const std::string& tag, const live::LiveSimConfig* with = nullptr) {
  const live::LiveSimConfig cfg = (with != nullptr) ? *with : held_config(tag);
  std::string err;
  auto s = live::LiveSim::create(cfg, err);
  EXPECT_EQ(err, "");
  return s;
}

live::SimCommand cmd(const std::string& line) {
  live::SimCommand c;
  EXPECT_EQ(live::parse_command(line, c), "") << line;
  return c;
}

constexpr std::int64_t kTick_ns = 200'000;

}  // namespace

TEST(LiveSimCore, TheHilRegionHoldsHomedEncodersAndValidSensorsBeforeTheFirstTick) {
  auto sim = make("a");
  ASSERT_TRUE(sim);
  Region reg(sim->shm_name());
  ASSERT_NE(reg.r, nullptr);
  EXPECT_EQ(reg.r->magic, board::kHilMagic);
  EXPECT_EQ(reg.r->version, board::kHilVersion);
  EXPECT_EQ(reg.r->slots, board::kHilSlots);
  // The oracle: a plant of its own at the same home pose counts the same (exact, no noise).
  mech::Machine m;
  ASSERT_EQ(mech::load_machine_file(mech::default_config_path(), m), "");
  sim::MachinePlant oracle(m, sim::PlantOptions{});
  for (int r = 0; r < 16; ++r) {
    const board::HilSensors s = reg.sensors(r);
    EXPECT_EQ(s.encoder_count, oracle.reel(r / 8, r % 8).encoder_count()) << "slot " << r;
    EXPECT_EQ(s.encoder_ok, 1U);
    EXPECT_EQ(s.estop, 0U);
    EXPECT_GT(s.adc_counts, 0U);
    EXPECT_LT(s.adc_counts, oracle.reel(r / 8, r % 8).params().adc_max_counts);
  }
}

TEST(LiveSimCore, ParseCommand_RefusesUnknownUnsupportedAndBadSpecsNamingThePart) {
  live::SimCommand c;
  EXPECT_EQ(live::parse_command("clear\n", c), "");
  EXPECT_EQ(c.kind, live::SimCommand::Kind::kClearFaults);
  EXPECT_EQ(live::parse_command("  estop-release", c), "");
  EXPECT_EQ(c.kind, live::SimCommand::Kind::kEStopRelease);
  EXPECT_EQ(live::parse_command("fault adc-stuck@2.5,reel=3,dur_s=1", c), "");
  EXPECT_EQ(c.fault.kind, sil::FaultKind::kAdcStuck);
  EXPECT_DOUBLE_EQ(c.fault.t_s, 2.5);
  EXPECT_NE(live::parse_command("fault cable-cut@0,reel=16", c).find("reel must be 0..15"), std::string::npos);
  EXPECT_NE(live::parse_command("fault reel-silent@0,reel=1", c).find("kill -STOP"), std::string::npos);
  EXPECT_NE(live::parse_command("fault can-drop@0,bus=1,rate=0.5", c).find("not injectable"), std::string::npos);
  EXPECT_NE(live::parse_command("fault vem-silent@0", c).find("cdli-vem"), std::string::npos);
  EXPECT_NE(live::parse_command("launch-missiles", c).find("unknown command"), std::string::npos);
}

TEST(LiveSimCore, CommandsReachTheSlots_RailEncoderLossEStopAndClear) {
  auto sim = make("b");
  ASSERT_TRUE(sim);
  Region reg(sim->shm_name());
  ASSERT_NE(reg.r, nullptr);
  std::int64_t t = 1'000'000'000;
  const std::uint16_t max_counts = plant::ReelPlantParams{}.adc_max_counts;  // the plant rail
  // GIVEN a rail on reel 3, a lost encoder on reel 5, the e-stop chain open.
  ASSERT_TRUE(sim->submit(cmd("fault adc-rail-high@0,reel=3")));
  ASSERT_TRUE(sim->submit(cmd("fault encoder-loss@0,reel=5")));
  ASSERT_TRUE(sim->submit(cmd("estop")));
  sim->tick(t += kTick_ns, 0);
  EXPECT_EQ(reg.sensors(3).adc_counts, max_counts);
  EXPECT_NE(reg.sensors(2).adc_counts, max_counts);
  EXPECT_EQ(reg.sensors(5).encoder_ok, 0U);
  EXPECT_EQ(reg.sensors(4).encoder_ok, 1U);
  for (int r = 0; r < 16; ++r) EXPECT_EQ(reg.sensors(r).estop, 1U);
  live::SimStatus st;
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.active_faults, 2U);
  // WHEN cleared THEN the sensors read the plant again.
  ASSERT_TRUE(sim->submit(cmd("clear")));
  ASSERT_TRUE(sim->submit(cmd("estop-release")));
  sim->tick(t += kTick_ns, 0);
  EXPECT_NE(reg.sensors(3).adc_counts, max_counts);
  EXPECT_EQ(reg.sensors(5).encoder_ok, 1U);
  EXPECT_EQ(reg.sensors(0).estop, 0U);
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.active_faults, 0U);
  EXPECT_EQ(st.commands_applied, 5U);
}

TEST(LiveSimCore, ADeadBoardIsBrakedWithoutCurrentAndALiveOneDrivesItsMotor) {
  auto sim = make("c");
  ASSERT_TRUE(sim);
  Region reg(sim->shm_name());
  ASSERT_NE(reg.r, nullptr);
  std::int64_t t = 1'000'000'000;
  board::HilActuators a{};
  a.enable = 1U;
  a.brake = 0U;
  a.current_cmd_A = 2.0F;
  // GIVEN reel 0's board ticking every millisecond with 2 A commanded THEN the driver follows
  // (the plant's current loop, its measured current in the slot).
  for (int ms = 0; ms < 20; ++ms) {
    a.tick = static_cast<std::uint32_t>(ms + 1);
    reg.act(0, a);
    for (int k = 0; k < 5; ++k) sim->tick(t += kTick_ns, 0);
  }
  live::SimStatus st;
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.dead_reels & 1U, 0U);
  EXPECT_EQ(st.silent_slots & 1U, 0U);
  EXPECT_EQ(st.silent_slots & 2U, 2U) << "slot 1 was never written";
  EXPECT_NEAR(reg.sensors(0).measured_current_A, 2.0F, 0.2F);
  // WHEN its tick stops (the board hangs) for more than 5 ms of wall clock THEN no current: the
  // driver's enable dropped, and the slot is reported dead.
  for (int k = 0; k < 60; ++k) sim->tick(t += kTick_ns, 0);
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.dead_reels & 1U, 1U);
  EXPECT_NEAR(reg.sensors(0).measured_current_A, 0.0F, 0.05F);
  // WHEN it ticks again THEN it drives again.
  for (int ms = 0; ms < 20; ++ms) {
    a.tick = static_cast<std::uint32_t>(100 + ms);
    reg.act(0, a);
    for (int k = 0; k < 5; ++k) sim->tick(t += kTick_ns, 0);
  }
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.dead_reels & 1U, 0U);
  EXPECT_NEAR(reg.sensors(0).measured_current_A, 2.0F, 0.2F);
}

TEST(LiveSimCore, BadConfigurationIsAClearErrorNotACrash) {
  live::LiveSimConfig cfg;
  cfg.hil_instance = "unitbad" + std::to_string(getpid());
  std::string err;
  EXPECT_EQ(live::LiveSim::create(cfg, err), nullptr);
  EXPECT_NE(err.find("bus 0 is not set"), std::string::npos) << err;
  for (int b = 0; b < 4; ++b) cfg.buses[static_cast<std::size_t>(b)] = "mem:livesimbad" + std::to_string(b);
  cfg.tick_us = 300;
  EXPECT_EQ(live::LiveSim::create(cfg, err), nullptr);
  EXPECT_NE(err.find("--tick-us"), std::string::npos) << err;
  cfg.tick_us = 200;
  cfg.machine_file = "/nonexistent/cdli.yaml";
  EXPECT_EQ(live::LiveSim::create(cfg, err), nullptr);
  EXPECT_NE(err.find("/nonexistent/cdli.yaml"), std::string::npos) << err;
}

#if defined(__SANITIZE_ADDRESS__)
constexpr int kCountedTicks = 500;  // ~20x slower under the sanitizers, same checks
#else
constexpr int kCountedTicks = 5000;
#endif

// GIVEN the host reported ACTIVE (the fixture released, the walker walking a parametric gait) and
// faults arriving through the command queue WHEN cdli-sim ticks THEN nothing is allocated: the
// plant, the walker, the HIL exchange, the sensor nodes' encoding and sending, the commands.
TEST(LiveSimCore, TicksAllocateNothing_WalkingWithFaultsAndSensorNodes) {
  live::LiveSimConfig cfg;
  cfg.hil_instance = "unitalloc" + std::to_string(getpid());
  for (int b = 0; b < 4; ++b) cfg.buses[static_cast<std::size_t>(b)] = "mem:livesimalloc" + std::to_string(b);
  cfg.gait = sil::GaitKind::kParametric;
  cfg.walk_from_s = 0.05;
  cfg.recorder_ms = 200;      // the flight recorder wraps many times in the counted ticks
  cfg.sync_period_us = 1000;  // and the synchronous boards' trigger runs (no board: no wait)
  std::string err;
  auto sim = live::LiveSim::create(cfg, err);
  ASSERT_TRUE(sim) << err;
  live::HostView v;
  v.host_state = {4U, 4U};  // control::HostState::kActive
  v.fresh = true;
  sim->set_host_view(v);
  std::int64_t t = 1'000'000'000;
  for (int k = 0; k < 600; ++k) sim->tick(t += kTick_ns, 0);
  live::SimStatus st;
  ASSERT_TRUE(sim->status(st));
  ASSERT_TRUE(st.walking) << "the walker did not start";
  ASSERT_FALSE(st.fixture_on[0] || st.fixture_on[1]);
  const live::SimCommand spike = cmd("fault wrench-spike@0,platform=0,force_N=500,dur_s=0.01");
  const live::SimCommand rail = cmd("fault adc-rail-low@0,reel=9,dur_s=0.02");
  long allocs = 0;
  {
    cdli::testing::CountAllocations count;
    for (int k = 0; k < kCountedTicks; ++k) {
      if (k % 1000 == 10) {
        (void)sim->submit(spike);
        (void)sim->submit(rail);
      }
      sim->tick(t += kTick_ns, (k % 997) == 0 ? 2 : 0);
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0);
  ASSERT_TRUE(sim->status(st));
  EXPECT_TRUE(st.walking);
  EXPECT_GT(st.commands_applied, 0U);
}

// Synchronous boards (hil_slot.hpp): each millisecond of plant the simulator triggers the boards
// and waits, within a bound, for the ones that are alive; a board that stops answering costs
// that bound until the stale-board rule drops it.
TEST(LiveSimCore, SynchronousBoardsAreTriggeredEachMillisecondAndWaitedForWithinABound) {
  live::LiveSimConfig cfg = held_config("sync");
  cfg.sync_period_us = 1000;
  cfg.sync_wait_us = 400;
  auto sim = make("sync", &cfg);
  ASSERT_TRUE(sim);
  Region reg(sim->shm_name());
  ASSERT_NE(reg.r, nullptr);
  EXPECT_EQ(reg.r->sync_period_us, 1000U);
  // A board on slot 0 that answers every tick (the cdli-reel loop without the firmware).
  std::atomic<bool> answer{true};
  std::atomic<bool> quit{false};
  std::atomic<int> answers{0};
  std::atomic<bool> ready{false};
  std::thread boardth([&] {
    std::uint32_t seen = reg.r->tick_seq.load();
    board::HilActuators a{};
    a.tick = 1U;
    reg.act(0, a);  // booted: its own first period, before any tick
    ready.store(true);
    while (!quit.load()) {
      timespec dl{};
      clock_gettime(CLOCK_MONOTONIC, &dl);
      dl.tv_nsec += 20000000L;
      if (dl.tv_nsec >= 1000000000L) {
        dl.tv_nsec -= 1000000000L;
        ++dl.tv_sec;
      }
      const bool ticked = board::hil_futex_wait(reg.r->tick_seq, seen, dl);
      seen = reg.r->tick_seq.load();
      if (!ticked || !answer.load()) continue;
      ++a.tick;
      reg.act(0, a);
      if (reg.r->acks.fetch_add(1U) + 1U >= reg.r->expected.load()) board::hil_futex_wake(reg.r->acks, 1);
      ++answers;
    }
  });
  while (!ready.load()) std::this_thread::yield();
  std::int64_t t = 1'000'000'000;
  // GIVEN the board answering WHEN 40 ms of plant run THEN 40 ticks, each answered in time
  for (int k = 0; k < 200; ++k) sim->tick(t += kTick_ns, 0);
  live::SimStatus st;
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.sync_ticks, 40U);
  EXPECT_GE(answers.load(), 32);  // a few missed: this thread descheduled on a loaded machine
  EXPECT_LE(st.sync_timeouts, 10U) << "the board thread answers within 400 us (more: a stalled machine)";
  EXPECT_EQ(st.dead_reels & 1U, 0U);
  const std::uint64_t timeouts_answering = st.sync_timeouts;
  // WHEN it stops answering THEN each tick waits at most the bound until the board is stale (5 ms)
  answer.store(false);
  const auto w0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 100; ++k) sim->tick(t += kTick_ns, 0);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  ASSERT_TRUE(sim->status(st));
  EXPECT_EQ(st.sync_ticks, 60U);
  EXPECT_EQ(st.dead_reels & 1U, 1U);
  EXPECT_GE(st.sync_timeouts - timeouts_answering, 4U);
  EXPECT_LE(st.sync_timeouts - timeouts_answering, 7U);
  EXPECT_LT(wall_s, 0.5) << "20 ms of plant with a dead board: about 6 bounded waits of 0.4 ms";
  quit.store(true);
  board::hil_futex_wake(reg.r->tick_seq, INT_MAX);
  boardth.join();
}

// The flight recorder keeps the last recorder_ms of plant, one row per simulated millisecond,
// oldest first; its cable tensions are the plant's (the oracle: the slot's own ADC reading).
TEST(LiveSimCore, TheFlightRecorderKeepsTheLastMillisecondsOldestFirst) {
  live::LiveSimConfig cfg = held_config("rec");
  cfg.recorder_ms = 50;
  auto sim = make("rec", &cfg);
  ASSERT_TRUE(sim);
  Region reg(sim->shm_name());
  ASSERT_NE(reg.r, nullptr);
  std::int64_t t = 1'000'000'000;
  for (int k = 0; k < 400; ++k) sim->tick(t += kTick_ns, 0);  // 80 ms of plant
  const std::string path = "/tmp/cdli-test-recorder-" + std::to_string(getpid()) + ".csv";
  ASSERT_EQ(sim->write_recorder(path), "");
  FILE* f = std::fopen(path.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[8192];
  ASSERT_NE(std::fgets(line, sizeof(line), f), nullptr);
  EXPECT_EQ(std::string(line).rfind("t_s,wall_s,host0,host1,x0", 0), 0U) << line;
  std::vector<double> ts;
  double last_T0 = -1.0;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    ts.push_back(std::strtod(line, nullptr));
    // Column 19 is T0 (t_s, wall_s, host0, host1, 7 per platform, then T0).
    const char* c = line;
    for (int col = 0; col < 18 && c != nullptr; ++col) {
      c = std::strchr(c, ',');
      if (c != nullptr) ++c;
    }
    ASSERT_NE(c, nullptr);
    last_T0 = std::strtod(c, nullptr);
  }
  std::fclose(f);
  (void)std::remove(path.c_str());
  ASSERT_EQ(ts.size(), 50U);
  EXPECT_NEAR(ts.front(), 0.031, 1e-6);
  EXPECT_NEAR(ts.back(), 0.080, 1e-6);
  for (std::size_t i = 1; i < ts.size(); ++i) EXPECT_NEAR(ts[i] - ts[i - 1], 0.001, 1e-9);
  const double adc_N = static_cast<double>(reg.sensors(0).adc_counts) * 3000.0 / 4095.0;
  EXPECT_NEAR(last_T0, adc_N, 15.0) << "the held cable's tension, within the ADC's noise and offset";
  EXPECT_NE(sim->write_recorder("/nonexistent-dir/x.csv"), "");
}

// GIVEN a recorder of 50 ms that keeps 10 ms after a stop WHEN a host is in SAFE_STOP from 80 ms
// of plant on THEN the file ends with the first 10 stopped rows: what led to the stop, not the
// quiet end of the run.
TEST(LiveSimCore, TheFlightRecorderFreezesShortlyAfterTheFirstStop) {
  live::LiveSimConfig cfg = held_config("recstop");
  cfg.recorder_ms = 50;
  cfg.recorder_after_stop_ms = 10;
  auto sim = make("recstop", &cfg);
  ASSERT_TRUE(sim);
  std::int64_t t = 1'000'000'000;
  for (int k = 0; k < 400; ++k) sim->tick(t += kTick_ns, 0);  // 80 ms of plant
  live::HostView v;
  v.host_state = {static_cast<std::uint8_t>(control::HostState::kSafeStop),
                  static_cast<std::uint8_t>(control::HostState::kActive)};
  v.fresh = true;
  sim->set_host_view(v);
  for (int k = 0; k < 400; ++k) sim->tick(t += kTick_ns, 0);  // 80 ms more
  const std::string path = "/tmp/cdli-test-recorder-stop-" + std::to_string(getpid()) + ".csv";
  ASSERT_EQ(sim->write_recorder(path), "");
  FILE* f = std::fopen(path.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[8192];
  ASSERT_NE(std::fgets(line, sizeof(line), f), nullptr);
  std::vector<double> ts;
  std::vector<int> host0;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    char* c = nullptr;
    ts.push_back(std::strtod(line, &c));  // c: ",wall_s,host0,..."
    c = std::strchr(c + 1, ',');          // ",host0,..."
    ASSERT_NE(c, nullptr);
    host0.push_back(std::atoi(c + 1));
  }
  std::fclose(f);
  (void)std::remove(path.c_str());
  ASSERT_EQ(ts.size(), 50U);
  // The first stopped row and the 9 after it are the last 10.
  int first_stop = -1;
  for (std::size_t i = 0; i < host0.size(); ++i) {
    if (host0[i] == static_cast<int>(control::HostState::kSafeStop)) {
      first_stop = static_cast<int>(i);
      break;
    }
  }
  ASSERT_GE(first_stop, 0);
  EXPECT_EQ(static_cast<int>(ts.size()) - first_stop, 10);
  EXPECT_NEAR(ts.back() - ts[static_cast<std::size_t>(first_stop)], 0.009, 1e-6);
  EXPECT_LT(ts.back(), 0.095);  // not the 160 ms of the run's end
}

// The plant time owed after overruns is paid back a tick per wake-up, not in one burst on the
// reels' last commands; beyond the bound (4 ms) it is dropped and counted. Oracle: the ticks run
// plus the ticks dropped equal the deadlines skipped, and no wake-up runs more than per_tick extra.
TEST(LiveSimCatchUp, AnOverrunIsPaidBackATickPerWakeUpAndBeyondTheBoundItIsDroppedAndCounted) {
  live::CatchUp c;
  c.max_owed = 20U;
  c.per_tick = 1U;
  EXPECT_EQ(c.take(0U), 0);                                   // on time: nothing owed
  EXPECT_EQ(c.take(5U), 1);                                   // an overrun of 5 ticks: one now ...
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c.take(5U), 1) << i;  // ... and one per wake-up after it
  EXPECT_EQ(c.take(5U), 0);
  EXPECT_EQ(c.dropped, 0U);
  // A 50-tick stall: 20 owed at most, 30 dropped; a new overrun while paying adds to the debt.
  std::uint64_t ran = 0U;
  std::uint64_t skipped = 55U;
  int most = 0;
  for (int i = 0; i < 40; ++i) {
    if (i == 3) skipped += 2U;
    const int n = c.take(skipped);
    most = std::max(most, n);
    ran += static_cast<std::uint64_t>(n);
  }
  EXPECT_EQ(most, 1);
  EXPECT_EQ(c.dropped, 30U);
  EXPECT_EQ(ran + c.dropped, 52U);
  EXPECT_EQ(c.owed, 0U);
  // Several per wake-up when asked (--catch-up-per-tick).
  c.per_tick = 4U;
  EXPECT_EQ(c.take(skipped + 6U), 4);
  EXPECT_EQ(c.take(skipped + 6U), 2);
}
