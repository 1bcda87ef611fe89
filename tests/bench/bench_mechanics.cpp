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

// OTD alone over 1e6 random inputs, each a new problem built outside the timed region: poses
// anywhere in the workspace box with its full tilt, light loads plus the weight and inertia
// compensation, 10 % with one or two flagged cables, every 20th a heavy push; infeasible
// wrenches are scaled toward the weight hold as the controller does (the costliest path).
// Counters: median, p99.9 and max of one solve in ns (steady_clock around each call, its ~20 ns
// included), the largest LP step count, and the share of scaled/infeasible results.
void BM_OtdDistribution1e6(benchmark::State& st) {
  const Machine& m = machine();
  for (auto _ : st) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    // Touched before the loop: a first-touch page fault every 512 samples would cold the caches of
    // the solve after it, and 0.2 % of the samples would time the kernel, not the solver.
    std::vector<double> ns(1000000, 0.0);
    int max_lp = 0;
    long scaled = 0;
    long infeasible = 0;
    for (std::size_t i = 0; i < 1000000; ++i) {
      const PlatformModel& pm = m.platform[i & 1U];
      Pose pose;
      for (int a = 0; a < 3; ++a) pose.p(a) = pm.ws.lo(a) + u(rng) * (pm.ws.hi(a) - pm.ws.lo(a));
      const double t = pm.ws_tilt_rad;
      pose.Q = rpy_to_matrix((2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t);
      Kinematics k;
      ikp(pm, pose, k);
      Wrench h;
      h << 40 * (u(rng) - 0.5), 40 * (u(rng) - 0.5), 60 + 80 * u(rng), 4 * (u(rng) - 0.5), 8 * (u(rng) - 0.5),
          4 * (u(rng) - 0.5);
      if (i % 20 == 0) h(2) += 1000.0;
      const Wrench w = weight_wrench_cm(pm);
      OtdProblem p = problem(k, h + compensation_cm(w, inertia_wrench_cm(pm, pose.Q, Vec3(u(rng), 0.2, 0.5),
                                                                         Vec3(0.1, 0.2, 0.0), Vec3(1, 0, 0))));
      if (u(rng) < 0.1) {
        p.tau_max(static_cast<int>(u(rng) * kCables) % kCables) = m.tension_min_N;
        if (u(rng) < 0.5) p.tau_max(static_cast<int>(u(rng) * kCables) % kCables) = m.tension_min_N;
        p.tau_max = p.tau_max.cwiseMax(p.tau_min);
      }
      p.scale_from_ref = true;
      p.h_ref = compensation_cm(w, Wrench::Zero());
      const auto t0 = std::chrono::steady_clock::now();
      const OtdResult r = solve_otd(p);
      const auto t1 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(r);
      ns[i] = std::chrono::duration<double, std::nano>(t1 - t0).count();
      max_lp = std::max(max_lp, r.lp_iterations);
      scaled += r.status == OtdStatus::Scaled ? 1 : 0;
      infeasible += r.status == OtdStatus::Infeasible ? 1 : 0;
    }
    std::sort(ns.begin(), ns.end());
    st.counters["median_ns"] = ns[ns.size() / 2];
    st.counters["p999_ns"] = ns[ns.size() * 999 / 1000];
    st.counters["max_ns"] = ns.back();
    st.counters["max_lp_steps"] = max_lp;
    st.counters["scaled_pct"] = 1e-4 * static_cast<double>(scaled);
    st.counters["infeasible_pct"] = 1e-4 * static_cast<double>(infeasible);
  }
}
BENCHMARK(BM_OtdDistribution1e6)->Iterations(1)->Unit(benchmark::kMillisecond);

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
    std::vector<double> us(1000000, 0.0);  // touched before the loop, as above
    for (std::size_t i = 0; i < 1000000; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(one_cycle(cs, (i * 2654435761U) & 4095));
      us[i] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    }
    std::sort(us.begin(), us.end());
    st.counters["median_us"] = us[us.size() / 2];
    st.counters["p999_us"] = us[us.size() * 999 / 1000];
    st.counters["max_us"] = us.back();
  }
}
BENCHMARK(BM_FullCycleDistribution1e6)->Iterations(1)->Unit(benchmark::kMillisecond);

// The same cycle with preemption taken out: each of the 4096 inputs run 64 times, its fastest run
// kept (a preemption cannot make a run faster). The slowest input is the algorithm's CPU-bound worst
// case, so a p99.9 of the distribution above that is far beyond it is the machine, not the code.
void BM_FullCycleSlowestInput(benchmark::State& st) {
  static CycleState cs;
  for (auto _ : st) {
    std::vector<double> best(4096, 1e9);
    for (int r = 0; r < 64; ++r) {
      for (std::size_t j = 0; j < 4096; ++j) {
        const auto t0 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(one_cycle(cs, j));
        best[j] =
            std::min(best[j], std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      }
    }
    std::sort(best.begin(), best.end());
    st.counters["median_us"] = best[best.size() / 2];
    st.counters["p999_us"] = best[best.size() * 999 / 1000];
    st.counters["max_us"] = best.back();
  }
}
BENCHMARK(BM_FullCycleSlowestInput)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
