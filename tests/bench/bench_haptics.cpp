// SPDX-License-Identifier: Apache-2.0
// The haptic part of one host cycle for both feet: selection, FOP with 4 contacts, proxy and
// HDR, the hybrid law and the passivity controller (FootHaptics::step). Target <= 10 us median.
#include <benchmark/benchmark.h>

#include "cdli/haptics/foot_cycle.hpp"

using namespace cdli::haptics;

static void BM_BothFeetHapticCycle(benchmark::State& state) {
  FootHaptics feet[2] = {FootHaptics(0), FootHaptics(1)};
  ContactSet s;
  s.count = 4;
  s.material = Material{};
  const double xs[4] = {0.13, 0.13, -0.13, -0.13};
  const double ys[4] = {0.05, -0.05, -0.05, 0.05};
  for (std::size_t i = 0; i < 4; ++i) {
    s.points[i].q_PF = Vec3(xs[i], ys[i], 0.0);
    s.points[i].penetration_m = 0.002;
  }
  PlatformState st;
  st.h_a_PF << 90.0, -25.0, -650.0, 6.0, -30.0, 3.0;
  double t = 0.0;
  for (int f = 0; f < 2; ++f) {
    s.foot = static_cast<std::uint8_t>(f);
    (void)feet[f].step(t, &s, st, Vec6::Zero(), 1e-3);
  }
  int k = 0;
  for (auto _ : state) {
    t += 1e-3;
    st.h_a_PF(0) = 90.0 + 20.0 * ((++k % 100) / 100.0);  // a moving load, as in a gait
    for (int f = 0; f < 2; ++f) benchmark::DoNotOptimize(feet[f].step(t, nullptr, st, Vec6::Zero(), 1e-3));
  }
}
BENCHMARK(BM_BothFeetHapticCycle);

static void BM_Fop4Contacts(benchmark::State& state) {
  ContactSet s;
  s.count = 4;
  const double xs[4] = {0.13, 0.13, -0.13, -0.13};
  const double ys[4] = {0.05, -0.05, -0.05, 0.05};
  for (std::size_t i = 0; i < 4; ++i) s.points[i].q_PF = Vec3(xs[i], ys[i], 0.0);
  const Contacts c = merge_contacts(s);
  Wrench h;
  h << 90.0, -25.0, -650.0, 6.0, -30.0, 3.0;
  ContactGeometry g;
  const Selection sel = g.select(c, Material{}, h, Mat3::Identity());
  Fop fop;
  for (auto _ : state) {
    h(0) += 1e-3;
    benchmark::DoNotOptimize(fop.solve(c, sel, 0.6, h));
  }
}
BENCHMARK(BM_Fop4Contacts);
BENCHMARK_MAIN();
