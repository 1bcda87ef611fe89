// SPDX-License-Identifier: Apache-2.0
// Per-cycle mechanics cost: IKP+W, DKP (warm), OTD with margin, the interference check, and one
// full kinematic cycle of both platforms; plus the worst case over 1e6 random inputs.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/interference.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"

using namespace cdli::mech;

namespace {

const Machine& machine() {
  static const Machine m = [] {
    Machine x;
    if (!load_machine_file(default_config_path(), x).empty()) std::abort();
    return x;
  }();
  return m;
}

// Poses near home (small tilt) with a light load the shipped anchors hold.
struct Inputs {
  std::vector<Pose> pose[2];
  std::vector<Wrench> h;
};

const Inputs& inputs() {
  static const Inputs in = [] {
    Inputs x;
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < 4096; ++i) {
      for (int s = 0; s < 2; ++s) {
        const PlatformModel& pm = machine().platform[static_cast<std::size_t>(s)];
        Pose p = pm.home;
        p.p += Vec3(0.3 * u(rng), 0.1 * u(rng), 0.2 * u(rng));
        p.Q = rpy_to_matrix(0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng));
        x.pose[s].push_back(p);
      }
      Wrench h;
      h << 20 * u(rng), 20 * u(rng), 60 + 40 * u(rng), 2 * u(rng), 4 * u(rng), 2 * u(rng);
      x.h.push_back(h);
    }
    return x;
  }();
  return in;
}

OtdProblem problem(const Kinematics& k, const Wrench& h) {
  OtdProblem p;
  p.W = k.W_cm;
  p.h = h;
  p.tau_min.setConstant(machine().tension_min_N);
  p.tau_max.setConstant(machine().tension_max_N);
  return p;
}

void BM_IkpAndW(benchmark::State& st) {
  const auto& in = inputs();
  Kinematics k;
  std::size_t i = 0;
  for (auto _ : st) {
    ikp(machine().platform[0], in.pose[0][i++ & 4095], k);
    benchmark::DoNotOptimize(k);
  }
}
BENCHMARK(BM_IkpAndW);

void BM_DkpWarm(benchmark::State& st) {
  const auto& in = inputs();
  const PlatformModel& pm = machine().platform[0];
  std::vector<Lengths> rho(4096);
  for (std::size_t j = 0; j < 4096; ++j) {
    Kinematics k;
    ikp(pm, in.pose[0][j], k);
    rho[j] = k.rho_m;
  }
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t j = i++ & 4095;
    Pose warm = in.pose[0][j];
    warm.p += Vec3(0.002, -0.001, 0.001);  // one period of motion away
    benchmark::DoNotOptimize(dkp(pm, rho[j], warm));
  }
}
BENCHMARK(BM_DkpWarm);

void BM_Otd(benchmark::State& st) {
  const auto& in = inputs();
  std::vector<OtdProblem> ps;
  for (std::size_t j = 0; j < 4096; ++j) {
    Kinematics k;
    ikp(machine().platform[0], in.pose[0][j], k);
    ps.push_back(problem(k, in.h[j]));
  }
  std::size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(solve_otd(ps[i++ & 4095]));
}
BENCHMARK(BM_Otd);

void BM_Interference(benchmark::State& st) {
  const auto& in = inputs();
  Kinematics kl;
  Kinematics kr;
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t j = i++ & 4095;
    ikp(machine().platform[0], in.pose[0][j], kl);
    ikp(machine().platform[1], in.pose[1][j], kr);
    benchmark::DoNotOptimize(pair_interference(machine(), in.pose[0][j], kl, in.pose[1][j], kr));
  }
}
BENCHMARK(BM_Interference);

// One cycle, both platforms: DKP (warm), IKP+W, compensation, interference flags, OTD.
struct CycleState {
  Pose est[2];
  Lengths rho[2][4096];
  CycleState() {
    for (int s = 0; s < 2; ++s) {
      est[s] = inputs().pose[s][0];
      for (std::size_t j = 0; j < 4096; ++j) {
        Kinematics k;
        ikp(machine().platform[static_cast<std::size_t>(s)], inputs().pose[s][j], k);
        rho[s][j] = k.rho_m;
      }
    }
  }
};

double one_cycle(CycleState& cs, std::size_t j) {
  const Machine& m = machine();
  Kinematics k[2];
  double sink = 0.0;
  for (int s = 0; s < 2; ++s) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(s)];
    Pose warm = inputs().pose[s][j];
    warm.p += Vec3(0.002, 0.0, -0.001);
    const DkpResult d = dkp(pm, cs.rho[s][j], warm);
    cs.est[s] = d.pose;
    ikp(pm, d.pose, k[s]);
  }
  const PairInterference pi = pair_interference(m, cs.est[0], k[0], cs.est[1], k[1]);
  for (int s = 0; s < 2; ++s) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(s)];
    const Wrench comp = compensation_cm(weight_wrench_cm(pm), inertia_wrench_cm(pm, cs.est[s].Q, Vec3(0.5, 0.1, 0.2),
                                                                                Vec3(0.1, 0.2, 0.0), Vec3(1, 0, 0)));
    OtdProblem p = problem(k[s], inputs().h[j] + comp);
    const std::uint8_t flags = s == 0 ? pi.left_flags : pi.right_flags;
    for (int c = 0; c < kCables; ++c) {
      if ((flags >> c) & 1U) p.tau_max(c) = p.tau_min(c);
    }
    sink += solve_otd(p).tau(0);
  }
  return sink;
}

void BM_FullCycleBothPlatforms(benchmark::State& st) {
  static CycleState cs;
  std::size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(one_cycle(cs, i++ & 4095));
}
BENCHMARK(BM_FullCycleBothPlatforms);

// Distribution of the full cycle over 1e6 inputs (random poses near home, random light loads,
// random noise on the lengths): median, p99.9 and the worst case, printed as counters.
void BM_FullCycleDistribution1e6(benchmark::State& st) {
  static CycleState cs;
  for (auto _ : st) {
    std::vector<double> us;
    us.reserve(1000000);
    for (std::size_t i = 0; i < 1000000; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(one_cycle(cs, (i * 2654435761U) & 4095));
      us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(us.begin(), us.end());
    st.counters["median_us"] = us[us.size() / 2];
    st.counters["p999_us"] = us[us.size() * 999 / 1000];
    st.counters["max_us"] = us.back();
  }
}
BENCHMARK(BM_FullCycleDistribution1e6)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
