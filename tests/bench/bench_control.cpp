// SPDX-License-Identifier: Apache-2.0
// One full host cycle of MachineController for both platforms (poll 4 reel buses, decode, DKP,
// motion, IMU, haptics with 4 contacts every 10th cycle, compensation, limits, OTD, washout,
// safety checks, setpoints and heartbeats out), ACTIVE on 16 real firmware reels. The reels'
// cables end at fixed points (the platforms in their fixtures), so the foot does not push
// (CTL_PUSH=N overrides): a push on a platform that cannot move winds the force loop up until
// the reels latch faults. BM_PlatformControllerCycle times one platform under a 650 N push. The reels,
// the plant models and the sensor frames run outside the timed region. Per-cycle p50/p99/p99.9
// are reported as counters (each cycle timed on the steady clock); the budget of both platforms
// is 100 us at p99.9 (ARCHITECTURE.md).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cdli/control/machine_controller.hpp"
#include "fw_machine.hpp"

using namespace cdli;
using namespace cdli::control;
using namespace cdli::control::testing;

namespace {

const mech::Machine& the_machine() {
  static const mech::Machine m = [] {
    mech::Machine out;
    const std::string err = mech::load_machine_file(mech::default_config_path(), out);
    if (!err.empty()) std::fprintf(stderr, "bench_control: %s\n", err.c_str());
    return out;
  }();
  return m;
}

// The F/T and IMU nodes of both platforms: heartbeats and one sample per cycle.
struct SensorNodes {
  std::vector<std::unique_ptr<can::CanPort>> ports;  // p0b0, p0b1, p1b0, p1b1
  std::uint8_t seq{0};
  explicit SensorNodes(const std::string& tag) {
    for (int p = 0; p < 2; ++p) {
      for (int b = 0; b < 2; ++b) {
        ports.push_back(can::open_port("mem:" + tag + "-p" + std::to_string(p) + "b" + std::to_string(b)).port);
      }
    }
  }
  template <typename T>
  void send(can::CanPort& port, const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    if (protocol::encode(m, node, epoch, f).ok()) (void)port.send(f);
  }
  void cycle(int k, double push_N) {
    for (std::uint8_t p = 0; p < 2; ++p) {
      can::CanPort& ft_bus = *ports[2U * p];
      can::CanPort& imu_bus = *ports[2U * p + 1U];
      if (k % 100 == 0) {
        protocol::NodeHeartbeat hb{};
        hb.epoch = 0x0F00U;
        hb.seq = seq;
        send(ft_bus, hb, protocol::kFtNode, 0U);
        hb.epoch = 0x0F01U;
        send(imu_bus, hb, protocol::kImuNode, 0U);
      }
      protocol::FtWrench w{};
      w.force_N_PF = {25.0F, -10.0F, static_cast<float>(-push_N)};
      w.moment_Nm_PF = {2.0F, -8.0F, 0.5F};
      w.seq = seq;
      send(ft_bus, w, p, 0x0F00U);
      protocol::ImuSample s{};
      s.accel_mps2 = {0.02F, -0.01F, 9.81F};
      s.gyro_radps = {0.001F, 0.0F, -0.002F};
      s.seq = seq;
      send(imu_bus, s, p, 0x0F01U);
    }
    ++seq;
  }
};

haptics::ContactSet sole(std::uint8_t foot, std::uint32_t seq, double now_s) {
  haptics::ContactSet s;
  s.seq = seq;
  s.stamp_ns = static_cast<std::int64_t>(now_s * 1e9);
  s.foot = foot;
  s.object_id = 1;
  s.count = 4;
  const double xs[4] = {-0.13, 0.13, 0.13, -0.13};
  const double ys[4] = {-0.05, -0.05, 0.05, 0.05};
  for (std::size_t i = 0; i < 4; ++i) {
    s.points[i].q_PF = haptics::Vec3(xs[i], ys[i], 0.0);
    s.points[i].penetration_m = 0.0;  // standing on the floor; the rig cannot move
  }
  return s;
}

}  // namespace

static void BM_MachineCycleBothPlatforms(benchmark::State& state) {
  const double push_N = std::getenv("CTL_PUSH") ? std::atof(std::getenv("CTL_PUSH")) : 0.0;
  FwMachine m(the_machine(), "bench-ctl", 2);
  SensorNodes sensors("bench-ctl");
  MachineController mc(the_machine(), {m.links[0].get(), m.links[1].get(), m.links[2].get(), m.links[3].get()});
  double t = 0.0;
  int k = 0;
  const auto cycle = [&](bool sets) {
    t += 1e-3;
    haptics::ContactSet s0 = sole(0, static_cast<std::uint32_t>(k), t);
    haptics::ContactSet s1 = sole(1, static_cast<std::uint32_t>(k), t);
    const bool send = sets && k % 10 == 0;
    (void)mc.step(t, 1e-3, {send ? &s0 : nullptr, send ? &s1 : nullptr});
  };
  const auto outside = [&] {
    m.step_reels();
    sensors.cycle(k, push_N);
    ++k;
  };
  // Boot to ACTIVE (with sensors, the full self-test).
  for (int i = 0; i < 3000 && mc.state() != HostState::kReady; ++i) {
    cycle(false);
    outside();
  }
  (void)mc.arm();
  for (int i = 0; i < 3000 && mc.state() != HostState::kArmed; ++i) {
    cycle(false);
    outside();
  }
  (void)mc.activate();
  for (int i = 0; i < 3000 && mc.state() != HostState::kActive; ++i) {
    cycle(false);
    outside();
  }
  if (mc.state() != HostState::kActive) {
    state.SkipWithError(mc.reason());
    return;
  }
  std::vector<double> us;
  us.reserve(2000000);
  for (auto _ : state) {
    state.PauseTiming();
    outside();
    state.ResumeTiming();
    const auto a = std::chrono::steady_clock::now();
    cycle(true);
    const auto b = std::chrono::steady_clock::now();
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(b - a).count());
  }
  if (mc.state() != HostState::kActive) {
    std::fprintf(stderr, "bench_control: hazards 0x%x / 0x%x, %s\n", mc.output().platform[0].hazards,
                 mc.output().platform[1].hazards, mc.reason());
    for (int n = 0; n < 8; ++n) {
      std::fprintf(stderr, "  reel %d: state %d faults 0x%x tension %.0f N\n", n,
                   static_cast<int>(m.reel(0, n).ctl->state()), m.reel(0, n).ctl->faults(),
                   m.reel(0, n).plant.tension_N());
    }
    std::fprintf(stderr, "  cycles %d\n", k);
    state.SkipWithError("left ACTIVE during the run");
  }
  std::sort(us.begin(), us.end());
  const auto pct = [&](double q) {
    return us.empty() ? 0.0 : us[static_cast<std::size_t>(q * static_cast<double>(us.size() - 1))];
  };
  state.counters["p50_us"] = pct(0.50);
  state.counters["p99_us"] = pct(0.99);
  state.counters["p999_us"] = pct(0.999);
  state.counters["max_us"] = us.empty() ? 0.0 : us.back();
}
BENCHMARK(BM_MachineCycleBothPlatforms)->Unit(benchmark::kMicrosecond)->Iterations(5000)->Repetitions(5);

static void BM_PlatformControllerCycle(benchmark::State& state) {
  const mech::Machine& mm = the_machine();
  const mech::PlatformModel& pm = mm.platform[0];
  PlatformController pc(mm, 0);
  PlatformInputs in;
  mech::Kinematics kin;
  mech::ikp(pm, pm.home, kin);
  for (int i = 0; i < kCables; ++i) {
    ReelInput& r = in.reels[static_cast<std::size_t>(i)];
    r.tension_N = 100.0;
    r.length_m = kin.rho_m(i) / (1.0 + 100.0 / mm.reel.cable_EA_N);
    r.state = protocol::ReelState::kActive;
    r.valid = true;
  }
  in.ft_valid = true;
  in.ft_sensor << 25.0, -10.0, -650.0, 2.0, -8.0, 0.5;
  in.imu_valid = true;
  in.imu.specific_force_imu_m_s2 = Vec3(0.0, 0.0, mech::kGravity_m_s2);
  double t = 0.0;
  std::uint32_t k = 0;
  for (auto _ : state) {
    t += 1e-3;
    in.now_s = t;
    in.imu.t_s = t;
    haptics::ContactSet s = sole(0, k, t);
    in.contact_set = (k % 10 == 0) ? &s : nullptr;
    benchmark::DoNotOptimize(pc.step(in));
    ++k;
  }
}
BENCHMARK(BM_PlatformControllerCycle)->Unit(benchmark::kMicrosecond)->Repetitions(5);

BENCHMARK_MAIN();
