// SPDX-License-Identifier: Apache-2.0
// One VEM query (Vem::step: both feet through ODE, selection, deadband) with both feet on the
// demo stairs, on the bumpy terrain, and the collision and selection alone. At 200 Hz the VEM
// has 5 ms per step; the SIL wants it far below that.
#include <benchmark/benchmark.h>

#include <stdexcept>
#include <string>

#include "cdli/vem/vem.hpp"

using namespace cdli::vem;

namespace {

Scene scene(const char* name) {
  std::string error;
  auto s = load_scene(std::string(CDLI_SCENE_DIR) + "/" + name, error);
  if (!s) throw std::runtime_error(error);
  return *s;
}

Eigen::Isometry3d at(double x, double y, double z, double yaw = 0.0) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Vec3(x, y, z);
  p.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  return p;
}

}  // namespace

// Left foot over the first nosing, right foot on the second tread; a small sway so the deadband
// sends full sets about every other step.
static void BM_VemStepBothFeetOnStairs(benchmark::State& state) {
  Vem vem(scene("demo.yaml"));
  std::int64_t t = 0;
  int k = 0;
  for (auto _ : state) {
    const double s = 0.003 * (k++ % 8);
    t += vem.period_ns();
    benchmark::DoNotOptimize(
        vem.step(t, {at(22.05 + s, 0.15, 0.149), at(22.75 + s, -0.15, 0.2985)}, Eigen::Isometry3d::Identity()));
  }
}
BENCHMARK(BM_VemStepBothFeetOnStairs);

// Both feet on the terrain mesh (12 000 triangles), yawed, a few mm in: ODE gives ~20-32 points.
static void BM_VemStepBothFeetOnTerrain(benchmark::State& state) {
  Vem vem(scene("terrain.yaml"));
  std::int64_t t = 0;
  int k = 0;
  for (auto _ : state) {
    const double s = 0.003 * (k++ % 8);
    t += vem.period_ns();
    benchmark::DoNotOptimize(
        vem.step(t, {at(0.3 + s, 0.1, 0.0, 0.4), at(0.8 + s, -0.2, 0.005, -0.3)}, Eigen::Isometry3d::Identity()));
  }
}
BENCHMARK(BM_VemStepBothFeetOnTerrain);

static void BM_CollideAndSelectOneFootOnTerrain(benchmark::State& state) {
  const World w(scene("terrain.yaml"));
  RawContacts raw;
  cdli::haptics::ContactSet set;
  const FootBox foot{};
  const Eigen::Isometry3d X = at(0.3, 0.1, 0.0, 0.4);
  for (auto _ : state) {
    w.collide(foot, X, raw);
    benchmark::DoNotOptimize(select_points(raw, deepest_object(raw), X, SelectConfig{}, set));
  }
  state.counters["ode_contacts"] = raw.count;
}
BENCHMARK(BM_CollideAndSelectOneFootOnTerrain);

BENCHMARK_MAIN();
