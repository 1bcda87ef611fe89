// SPDX-License-Identifier: Apache-2.0
// The lockstep SIL's speed: one simulated millisecond of the full machine (2 platforms, 16
// firmware reels at 5 kHz, the plant at 10 kHz, the host controller, the VEM at 200 Hz over the
// demo scene, the walker with the real gait), its real-time factor, and the share of each
// component (plant, firmware, host, VEM, walker, sensor-node codecs) as counters; plus the
// codecs of one bus cycle alone.
#include <benchmark/benchmark.h>

#include <string>

#include "cdli/protocol/protocol.hpp"
#include "cdli/sil/sil.hpp"

namespace {

cdli::sil::SilConfig walk_config() {
  cdli::sil::SilConfig cfg;
  cfg.scene_file = std::string(CDLI_SCENE_DIR) + "/demo.yaml";
  cfg.gait = cdli::sil::GaitKind::kFile;
  cfg.gait_file = CDLI_GAIT_FILE;
  cfg.duration_s = 3600.0;
  return cfg;
}

void report(benchmark::State& state, cdli::sil::Sil& sil, double t0_s) {
  const auto& s = sil.summary();
  const double sim_s = sil.time_s() - t0_s;
  const double wall =
      s.time_plant_s + s.time_firmware_s + s.time_host_s + s.time_vem_s + s.time_walker_s + s.time_sensors_s;
  state.counters["sim_s"] = sim_s;
  if (wall > 0.0) {
    state.counters["plant_pct"] = 100.0 * s.time_plant_s / wall;
    state.counters["firmware_pct"] = 100.0 * s.time_firmware_s / wall;
    state.counters["host_pct"] = 100.0 * s.time_host_s / wall;
    state.counters["vem_pct"] = 100.0 * s.time_vem_s / wall;
    state.counters["walker_pct"] = 100.0 * s.time_walker_s / wall;
    state.counters["sensor_codec_pct"] = 100.0 * s.time_sensors_s / wall;
  }
  // Simulated seconds per wall second, from the benchmark's own timing of the loop.
  state.counters["real_time_factor"] =
      benchmark::Counter(1e-3 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_SilWalkOneMillisecond(benchmark::State& state) {
  std::string err;
  auto sil = cdli::sil::Sil::create(walk_config(), err);
  if (!sil) {
    state.SkipWithError(err.c_str());
    return;
  }
  for (int i = 0; i < 600; ++i) sil->step_ms();  // boot, ACTIVE, the walker started
  const double t0 = sil->time_s();
  for (auto _ : state) sil->step_ms();
  report(state, *sil, t0);
}
BENCHMARK(BM_SilWalkOneMillisecond)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

void BM_SilStaticHostOneMillisecond(benchmark::State& state) {
  cdli::sil::SilConfig cfg;
  cfg.host = cdli::sil::HostKind::kStatic;
  cfg.duration_s = 3600.0;
  std::string err;
  auto sil = cdli::sil::Sil::create(cfg, err);
  if (!sil) {
    state.SkipWithError(err.c_str());
    return;
  }
  for (int i = 0; i < 100; ++i) sil->step_ms();
  const double t0 = sil->time_s();
  for (auto _ : state) sil->step_ms();
  report(state, *sil, t0);
}
BENCHMARK(BM_SilStaticHostOneMillisecond)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

// The codecs of one bus cycle: a setpoint broadcast and four statuses encoded and decoded.
void BM_CodecsOneBusCycle(benchmark::State& state) {
  using namespace cdli;
  protocol::TensionSetpoints sp{};
  sp.mode = 1U;
  sp.reel_mask = 0x0FU;
  sp.tension_N.fill(120.0F);
  protocol::ReelStatus st{};
  st.tension_N = 150.0F;
  st.length_m = 2.5;
  st.state = 4U;
  std::uint8_t seq = 0U;
  for (auto _ : state) {
    can::Frame f;
    sp.seq = seq;
    (void)protocol::encode(sp, 0U, 0x1234U, f);
    protocol::TensionSetpoints sp2{};
    std::uint8_t node = 0U;
    benchmark::DoNotOptimize(protocol::decode(f, 0x1234U, sp2, node));
    for (std::uint8_t n = 0U; n < 4U; ++n) {
      st.seq = seq;
      (void)protocol::encode(st, n, 0x4321U, f);
      protocol::ReelStatus st2{};
      benchmark::DoNotOptimize(protocol::decode(f, 0x4321U, st2, node));
    }
    ++seq;
  }
}
BENCHMARK(BM_CodecsOneBusCycle);

}  // namespace

BENCHMARK_MAIN();
