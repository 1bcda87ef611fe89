// SPDX-License-Identifier: Apache-2.0
// OTD against oracles that do not use the null-space reduction: brute-force active sets on the
// full KKT system, and the margin LP by vertex enumeration in tension space. Plus KKT residuals,
// invariances, continuity along a trajectory, and a boundary sweep.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <string>

#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "oracles.hpp"

using namespace cdli::mech;
using cdli::mech::testing::brute_force_margin;
using cdli::mech::testing::brute_force_otd;
using cdli::mech::testing::env_count;
using cdli::mech::testing::shipped_machine;

namespace {

Pose random_pose(std::mt19937_64& rng, const PlatformModel& pm) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Pose p;
  for (int i = 0; i < 3; ++i) p.p(i) = pm.ws.lo(i) + u(rng) * (pm.ws.hi(i) - pm.ws.lo(i));
  const double t = pm.ws_tilt_rad;
  p.Q = rpy_to_matrix((2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t);
  return p;
}

// Random problems: W from the machine at random poses or a random well-conditioned matrix; a
// feasible h from a random tau inside the bounds, half of them pushed out by a random wrench;
// random G and bounds; sometimes one or two cables flagged (tau_max = tau_min).
OtdProblem random_problem(std::mt19937_64& rng, const Machine& m, int kind) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  OtdProblem p;
  if (kind % 2 == 0) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(kind / 2 % 2)];
    Kinematics k;
    ikp(pm, random_pose(rng, pm), k);
    p.W = k.W_cm;
  } else {
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < kCables; ++c) p.W(r, c) = n(rng) * (r < 3 ? 1.0 : 0.2);
    }
  }
  for (int i = 0; i < kCables; ++i) {
    p.tau_min(i) = 100.0 * u(rng);
    p.tau_max(i) = p.tau_min(i) + 50.0 + 1950.0 * u(rng);
    p.g(i) = 0.5 + 1.5 * u(rng);
  }
  const double r = u(rng);
  const int flagged = r < 0.1 ? 1 : (r < 0.15 ? 2 : 0);
  for (int f = 0; f < flagged; ++f) {
    const int c = static_cast<int>(u(rng) * kCables) % kCables;
    p.tau_max(c) = p.tau_min(c);
  }
  Tensions t0;
  for (int i = 0; i < kCables; ++i) t0(i) = p.tau_min(i) + u(rng) * (p.tau_max(i) - p.tau_min(i));
  p.h = p.W * t0;
  if (u(rng) < 0.5) {
    Wrench d;
    for (int i = 0; i < 6; ++i) d(i) = n(rng) * 800.0;
    p.h += d;
  }
  return p;
}

double max_violation(const OtdProblem& p, const Tensions& t) {
  return std::max((p.tau_min - t).maxCoeff(), (t - p.tau_max).maxCoeff());
}

// Sufficient optimality conditions of the convex QP at tau: W tau = h, the bounds, and
// G tau = W^T nu + mu with mu >= 0 on active lower bounds and <= 0 on active upper ones (nu
// fitted on the free cables). False with the reason otherwise.
bool kkt_certificate(const OtdProblem& p, const Tensions& tau, std::string& why) {
  const double tol = otd_feasibility_tol(p);
  const double res = (p.W * tau - p.h).cwiseAbs().maxCoeff();
  if (res > 1e-8 * (1.0 + p.h.cwiseAbs().maxCoeff())) {
    why = "W tau - h = " + std::to_string(res);
    return false;
  }
  if (max_violation(p, tau) > tol) {
    why = "bounds violated by " + std::to_string(max_violation(p, tau));
    return false;
  }
  const Tensions grad = p.g.cwiseProduct(tau);
  std::array<bool, kCables> active{};
  int n_free = 0;
  for (int i = 0; i < kCables; ++i) {
    active[static_cast<std::size_t>(i)] = tau(i) <= p.tau_min(i) + 1e-7 || tau(i) >= p.tau_max(i) - 1e-7;
    n_free += active[static_cast<std::size_t>(i)] ? 0 : 1;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 6> A(n_free, 6);
  Eigen::VectorXd b(n_free);
  int row = 0;
  for (int i = 0; i < kCables; ++i) {
    if (active[static_cast<std::size_t>(i)]) continue;
    A.row(row) = p.W.col(i).transpose();
    b(row++) = grad(i);
  }
  const Eigen::Matrix<double, 6, 1> nu = A.colPivHouseholderQr().solve(b);
  if ((A * nu - b).cwiseAbs().maxCoeff() > 1e-6 * (1.0 + b.cwiseAbs().maxCoeff())) {
    why = "stationarity residual " + std::to_string((A * nu - b).cwiseAbs().maxCoeff());
    return false;
  }
  for (int i = 0; i < kCables; ++i) {
    if (!active[static_cast<std::size_t>(i)]) continue;
    const double mu = grad(i) - p.W.col(i).dot(nu);
    const double slack = 1e-6 * (1.0 + std::fabs(grad(i)));
    if ((tau(i) <= p.tau_min(i) + 1e-7 && mu < -slack) || (tau(i) >= p.tau_max(i) - 1e-7 && mu > slack)) {
      why = "multiplier of cable " + std::to_string(i) + " has the wrong sign: " + std::to_string(mu);
      return false;
    }
  }
  return true;
}

}  // namespace

// The headline oracle: >= 1e5 random feasible and infeasible problems in release (the count is
// CDLI_OTD_ORACLE_CASES, set by ctest per build).
TEST(OtdOracle, MatchesBruteForceActiveSetOnRandomFeasibleAndInfeasibleCases) {
  const Machine m = shipped_machine();
  const long cases = env_count("CDLI_OTD_ORACLE_CASES", 100000);
  std::mt19937_64 rng(42);
  long feasible = 0;
  long infeasible = 0;
  long near_boundary = 0;
  long verdict_mismatch = 0;
  long oracle_worse = 0;
  long oracle_imprecise = 0;
  double worst_dtau = 0.0;
  for (long c = 0; c < cases; ++c) {
    const OtdProblem p = random_problem(rng, m, static_cast<int>(c % 4));
    const OtdResult r = solve_otd(p);
    const double tol = otd_feasibility_tol(p);
    const auto o = brute_force_otd(p.W, p.h, p.tau_min, p.tau_max, p.g, tol);
    // A problem within 1e-6 N of the feasibility boundary may go either way by rounding.
    if (std::fabs(r.margin_N) < 1e-6) {
      ++near_boundary;
      continue;
    }
    const bool ours = r.status == OtdStatus::Ok;
    if (ours != o.feasible) {
      ++verdict_mismatch;
      ADD_FAILURE() << "case " << c << ": otd " << to_string(r.status) << " margin " << r.margin_N << ", oracle "
                    << (o.feasible ? "feasible" : "infeasible") << "\nW=\n"
                    << p.W << "\nh=" << p.h.transpose() << "\nlo=" << p.tau_min.transpose()
                    << "\nhi=" << p.tau_max.transpose() << "\ng=" << p.g.transpose();
      continue;
    }
    if (!ours) {
      ++infeasible;
      EXPECT_LT(r.margin_N, 0.0) << "case " << c;
      continue;
    }
    ++feasible;
    EXPECT_GT(r.margin_N, 0.0) << "case " << c;
    const double d = (r.tau - o.tau).cwiseAbs().maxCoeff();
    if (d > 1e-6) {
      // The QP is strictly convex: a feasible tau cheaper than the oracle's is the optimum and
      // the oracle rejected the right active set (a degenerate KKT sign); count, do not fail.
      const double our_cost = 0.5 * r.tau.dot(p.g.cwiseProduct(r.tau));
      if (max_violation(p, r.tau) <= otd_feasibility_tol(p) && our_cost < o.cost) {
        ++oracle_worse;
        continue;
      }
      // Two cables fixed (tau_min = tau_max, interference) leave a single tau with W tau = h: both
      // solve the same 6x6 system, and the one with the smaller equality residual is the more
      // exact (on the outrigger geometry the oracle's 1e-10 N residual moves tau by 1.6e-6 N).
      int fixed = 0;
      for (int i = 0; i < kCables; ++i) fixed += (p.tau_max(i) - p.tau_min(i)) <= otd_feasibility_tol(p) ? 1 : 0;
      const double res_ours = (p.W * r.tau - p.h).cwiseAbs().maxCoeff();
      const double res_oracle = (p.W * o.tau - p.h).cwiseAbs().maxCoeff();
      if (fixed >= 2 && max_violation(p, r.tau) <= otd_feasibility_tol(p) && res_ours <= res_oracle) {
        ++oracle_imprecise;
        continue;
      }
      ADD_FAILURE() << "case " << c << ": |tau - oracle| = " << d << " N, margin " << r.margin_N << " N, cost "
                    << our_cost << " vs oracle " << o.cost << ", violation " << max_violation(p, r.tau) << "\ntau    "
                    << r.tau.transpose() << "\noracle " << o.tau.transpose() << "\nlo " << p.tau_min.transpose()
                    << "\nhi " << p.tau_max.transpose() << "\ng " << p.g.transpose() << "\nW tau - h "
                    << (p.W * r.tau - p.h).transpose() << "\nW oracle - h " << (p.W * o.tau - p.h).transpose();
    }
    worst_dtau = std::max(worst_dtau, d);
  }
  std::printf(
      "[ oracle ] %ld cases: %ld feasible, %ld infeasible, %ld within 1e-6 N of the boundary, "
      "%ld verdict mismatches, worst |tau - oracle| %.3g N, %ld cases where the oracle's best was "
      "costlier than ours, %ld fully determined cases where ours had the smaller residual\n",
      cases, feasible, infeasible, near_boundary, verdict_mismatch, worst_dtau, oracle_worse, oracle_imprecise);
  // Such cases must stay rare: a systematic gap would be a solver error, not rounding.
  EXPECT_LE(oracle_imprecise, cases / 10000 + 1);
  EXPECT_LE(oracle_worse, cases / 10000 + 1);
  EXPECT_EQ(verdict_mismatch, 0);
  EXPECT_GT(feasible, cases / 5);
  EXPECT_GT(infeasible, cases / 5);
}

TEST(OtdOracle, MarginMatchesTensionSpaceVertexEnumeration) {
  const Machine m = shipped_machine();
  const long cases = env_count("CDLI_OTD_MARGIN_CASES", 5000);
  std::mt19937_64 rng(7);
  double worst = 0.0;
  for (long c = 0; c < cases; ++c) {
    const OtdProblem p = random_problem(rng, m, static_cast<int>(c % 4));
    const OtdResult r = solve_otd(p);
    const double o = brute_force_margin(p.W, p.h, p.tau_min, p.tau_max, otd_feasibility_tol(p));
    ASSERT_TRUE(r.margin_exact) << "case " << c;
    const double d = std::fabs(r.margin_N - o);
    worst = std::max(worst, d);
    EXPECT_LT(d, 1e-6 * (1.0 + std::fabs(o))) << "case " << c << ": margin " << r.margin_N << " vs " << o;
  }
  std::printf("[ oracle ] margin: %ld cases, worst |margin - oracle| %.3g N\n", cases, worst);
}

TEST(OtdKkt, ResidualsAndMultiplierSignsAtTheOptimum) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(3);
  int checked = 0;
  for (int c = 0; c < 3000; ++c) {
    const OtdProblem p = random_problem(rng, m, c % 4);
    const OtdResult r = solve_otd(p);
    if (r.status != OtdStatus::Ok) continue;
    ++checked;
    const double tol = otd_feasibility_tol(p);
    EXPECT_LT((p.W * r.tau - p.h).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + p.h.cwiseAbs().maxCoeff()));
    EXPECT_LE(max_violation(p, r.tau), tol);
    // Stationarity: G tau = W^T nu + mu on the active bounds; fit nu on the free cables.
    Eigen::Matrix<double, kCables, 1> grad = p.g.cwiseProduct(r.tau);
    std::array<bool, kCables> active{};
    int n_free = 0;
    for (int i = 0; i < kCables; ++i) {
      active[static_cast<std::size_t>(i)] = r.tau(i) <= p.tau_min(i) + 1e-7 || r.tau(i) >= p.tau_max(i) - 1e-7;
      n_free += active[static_cast<std::size_t>(i)] ? 0 : 1;
    }
    Eigen::Matrix<double, Eigen::Dynamic, 6> A(n_free, 6);
    Eigen::VectorXd b(n_free);
    int row = 0;
    for (int i = 0; i < kCables; ++i) {
      if (active[static_cast<std::size_t>(i)]) continue;
      A.row(row) = p.W.col(i).transpose();
      b(row++) = grad(i);
    }
    const Eigen::Matrix<double, 6, 1> nu = A.colPivHouseholderQr().solve(b);
    EXPECT_LT((A * nu - b).cwiseAbs().maxCoeff(), 1e-6 * (1.0 + b.cwiseAbs().maxCoeff())) << "case " << c;
    for (int i = 0; i < kCables; ++i) {
      if (!active[static_cast<std::size_t>(i)] || p.tau_max(i) == p.tau_min(i)) continue;
      const double mu = grad(i) - p.W.col(i).dot(nu);  // must push into the box
      if (r.tau(i) <= p.tau_min(i) + 1e-7) {
        EXPECT_GE(mu, -1e-6 * (1.0 + std::fabs(grad(i)))) << "case " << c;
      }
      if (r.tau(i) >= p.tau_max(i) - 1e-7) {
        EXPECT_LE(mu, 1e-6 * (1.0 + std::fabs(grad(i)))) << "case " << c;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(OtdInvariance, ScalingGLeavesTauUnchanged) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(11);
  for (int c = 0; c < 500; ++c) {
    OtdProblem p = random_problem(rng, m, c % 4);
    const OtdResult a = solve_otd(p);
    p.g *= 37.5;
    const OtdResult b = solve_otd(p);
    ASSERT_EQ(a.status, b.status);
    EXPECT_LT((a.tau - b.tau).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_NEAR(a.margin_N, b.margin_N, 1e-7 * (1.0 + std::fabs(a.margin_N)));
  }
}

TEST(OtdInvariance, ScalingWrenchWithBoundsScalesTauAndMargin) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(12);
  for (int c = 0; c < 500; ++c) {
    OtdProblem p = random_problem(rng, m, c % 4);
    const OtdResult a = solve_otd(p);
    const double k = 0.25 + 3.0 * (c % 7) / 7.0;
    p.h *= k;
    p.tau_min *= k;
    p.tau_max *= k;
    const OtdResult b = solve_otd(p);
    ASSERT_EQ(a.status, b.status) << "case " << c;
    if (a.status == OtdStatus::Ok) {
      EXPECT_LT((a.tau * k - b.tau).cwiseAbs().maxCoeff(), 1e-6 * k);
    }
    EXPECT_NEAR(a.margin_N * k, b.margin_N, 1e-6 * k * (1.0 + std::fabs(a.margin_N)));
  }
}

TEST(OtdInvariance, PermutingCablesPermutesTau) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(13);
  std::array<int, kCables> perm{3, 7, 0, 5, 1, 6, 2, 4};
  for (int c = 0; c < 500; ++c) {
    const OtdProblem p = random_problem(rng, m, c % 4);
    OtdProblem q = p;
    for (int i = 0; i < kCables; ++i) {
      const int j = perm[static_cast<std::size_t>(i)];
      q.W.col(i) = p.W.col(j);
      q.tau_min(i) = p.tau_min(j);
      q.tau_max(i) = p.tau_max(j);
      q.g(i) = p.g(j);
    }
    const OtdResult a = solve_otd(p);
    const OtdResult b = solve_otd(q);
    ASSERT_EQ(a.status, b.status);
    for (int i = 0; i < kCables && a.status == OtdStatus::Ok; ++i) {
      EXPECT_NEAR(b.tau(i), a.tau(perm[static_cast<std::size_t>(i)]), 1e-7);
    }
    EXPECT_NEAR(a.margin_N, b.margin_N, 1e-7 * (1.0 + std::fabs(a.margin_N)));
  }
}

// The right platform is the left one mirrored in y (cable i to cable i): the mirrored pose with
// the mirrored wrench (forces: S f, moments: -S m for S = diag(1, -1, 1)) needs the same tau.
TEST(OtdInvariance, MirrorSymmetryBetweenLeftAndRightPlatforms) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Mat3 S = Vec3(1.0, -1.0, 1.0).asDiagonal();
  int ok = 0;
  for (int c = 0; c < 500; ++c) {
    const PlatformModel& L = m.platform[0];
    Pose pl = random_pose(rng, L);
    Pose pr;
    pr.p = S * pl.p;
    pr.Q = S * pl.Q * S;
    if (!((pr.p.array() >= m.platform[1].ws.lo.array()).all() && (pr.p.array() <= m.platform[1].ws.hi.array()).all())) {
      continue;
    }
    Kinematics kl;
    Kinematics kr;
    ikp(L, pl, kl);
    ikp(m.platform[1], pr, kr);
    OtdProblem a;
    a.W = kl.W_cm;
    a.tau_min.setConstant(m.tension_min_N);
    a.tau_max.setConstant(m.tension_max_N);
    for (int i = 0; i < 6; ++i) a.h(i) = (i < 3 ? 20.0 : 2.0) * u(rng);
    a.h(2) += 60.0;
    OtdProblem b = a;
    b.W = kr.W_cm;
    b.h.head<3>() = S * a.h.head<3>();
    b.h.tail<3>() = -(S * a.h.tail<3>());
    const OtdResult ra = solve_otd(a);
    const OtdResult rb = solve_otd(b);
    ASSERT_EQ(ra.status, rb.status);
    EXPECT_NEAR(ra.margin_N, rb.margin_N, 1e-6);
    if (ra.status == OtdStatus::Ok) {
      ++ok;
      EXPECT_LT((ra.tau - rb.tau).cwiseAbs().maxCoeff(), 1e-6);
    }
  }
  EXPECT_GT(ok, 10);
}

// Along a smooth 1 kHz trajectory of pose and wrench the optimum moves continuously: the step
// |d tau| stays a small multiple of the wrench step (no jumps between polygon edges).
TEST(OtdContinuity, BoundedTensionStepAlongSmoothTrajectory) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  const double dt = 1e-3;
  Tensions prev = Tensions::Zero();
  double worst_step = 0.0;
  int solved = 0;
  for (int k = 0; k <= 2000; ++k) {
    const double t = k * dt;
    Pose pose;
    pose.p =
        (pm.ws.lo + pm.ws.hi) / 2 + Vec3(0.4 * std::sin(2.0 * t), 0.1 * std::sin(3.0 * t), 0.2 * std::sin(1.3 * t));
    pose.Q = rpy_to_matrix(0.03 * std::sin(1.7 * t), 0.04 * std::sin(2.3 * t), 0.03 * std::sin(0.9 * t));
    Kinematics kin;
    ikp(pm, pose, kin);
    OtdProblem p;
    p.W = kin.W_cm;
    p.tau_min.setConstant(m.tension_min_N);
    p.tau_max.setConstant(m.tension_max_N);
    // A light gait-like load (the shipped anchors hold little more, docs/mechanics.md).
    p.h << 20.0 * std::sin(4.0 * t), 10.0 * std::cos(5.0 * t), 30.0 + 60.0 * (1.0 - std::cos(6.28 * t)),
        1.0 * std::sin(3.0 * t), 3.0 * std::sin(6.28 * t), 1.0 * std::cos(2.0 * t);
    const OtdResult r = solve_otd(p);
    ASSERT_EQ(r.status, OtdStatus::Ok) << "t = " << t << " margin " << r.margin_N;
    if (solved > 0) worst_step = std::max(worst_step, (r.tau - prev).cwiseAbs().maxCoeff());
    prev = r.tau;
    ++solved;
  }
  std::printf("[ continuity ] worst |d tau| per 1 ms step: %.3f N\n", worst_step);
  // The wrench changes by at most ~0.4 N per step here; the tension step stays within 10 N.
  EXPECT_LT(worst_step, 10.0);
}

TEST(OtdBoundary, SweepAcrossTheFeasibilityBoundaryNeverProducesNaN) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Kinematics kin;
  ikp(pm, pm.home, kin);
  OtdProblem p;
  p.W = kin.W_cm;
  p.tau_min.setConstant(m.tension_min_N);
  p.tau_max.setConstant(m.tension_max_N);
  p.scale_from_ref = true;
  p.h_ref << 0, 0, pm.mass_kg * kGravity_m_s2, 0, 0, 0;
  int flips = 0;
  OtdStatus last = OtdStatus::Ok;
  for (int dir = 0; dir < 12; ++dir) {
    Wrench d = Wrench::Zero();
    d(dir % 6) = dir < 6 ? 1.0 : -1.0;
    for (int k = 0; k <= 4000; ++k) {
      p.h = p.h_ref + d * (k * (dir % 6 < 3 ? 2.0 : 0.2));
      const OtdResult r = solve_otd(p);
      ASSERT_TRUE(r.tau.allFinite());
      ASSERT_TRUE(std::isfinite(r.margin_N));
      ASSERT_TRUE(r.h_used.allFinite());
      ASSERT_NE(r.status, OtdStatus::BadInput);
      ASSERT_LE(max_violation(p, r.tau), otd_feasibility_tol(p))
          << to_string(r.status) << " scale " << r.scale << " k " << k << " dir " << dir;
      if (r.status == OtdStatus::Scaled) {
        // Scaled toward the weight: the wrench it holds is exactly on the scaled line.
        EXPECT_LT((p.W * r.tau - r.h_used).cwiseAbs().maxCoeff(), 1e-6);
        EXPECT_LT(r.scale, 1.0 + 1e-12);
        EXPECT_NEAR(r.margin_N < 0.0 ? 1.0 : 0.0, 1.0, 0.0);
      }
      flips += r.status != last ? 1 : 0;
      last = r.status;
    }
  }
  EXPECT_GT(flips, 0);  // the sweep did cross the boundary
}

TEST(OtdPolicy, InfeasibleWithoutReferenceIsFlaggedNotClipped) {
  const Machine m = shipped_machine();
  Kinematics kin;
  ikp(m.platform[0], m.platform[0].home, kin);
  OtdProblem p;
  p.W = kin.W_cm;
  p.tau_min.setConstant(m.tension_min_N);
  p.tau_max.setConstant(m.tension_max_N);
  p.h << 0, 0, -1e5, 0, 0, 0;  // 100 kN down: far beyond the cables
  const OtdResult r = solve_otd(p);
  EXPECT_EQ(r.status, OtdStatus::Infeasible);
  EXPECT_LT(r.margin_N, 0.0);
  EXPECT_EQ(r.tau, p.tau_min);  // the documented placeholder, never a clipped solution
}

TEST(OtdPolicy, ScaledWrenchIsTheLargestFeasibleFraction) {
  const Machine m = shipped_machine();
  Kinematics kin;
  ikp(m.platform[0], m.platform[0].home, kin);
  OtdProblem p;
  p.W = kin.W_cm;
  p.tau_min.setConstant(m.tension_min_N);
  p.tau_max.setConstant(m.tension_max_N);
  p.h_ref << 0, 0, 29.4, 0, 0, 0;
  p.h << 4000, 0, 5000, 0, 0, 0;
  p.scale_from_ref = true;
  const OtdResult r = solve_otd(p);
  ASSERT_EQ(r.status, OtdStatus::Scaled);
  ASSERT_GT(r.scale, 0.0);
  ASSERT_LT(r.scale, 1.0);
  // Oracle: bisection on the brute-force verdict.
  double lo = 0.0;
  double hi = 1.0;
  for (int i = 0; i < 40; ++i) {
    const double s = 0.5 * (lo + hi);
    const auto o = brute_force_otd(p.W, p.h_ref + s * (p.h - p.h_ref), p.tau_min, p.tau_max, p.g, 1e-9);
    (o.feasible ? lo : hi) = s;
  }
  EXPECT_NEAR(r.scale, lo, 1e-6);
}

TEST(OtdInterference, FlaggedCableSitsAtTauMin) {
  const Machine m = shipped_machine();
  Kinematics kin;
  ikp(m.platform[0], m.platform[0].home, kin);
  OtdProblem p;
  p.W = kin.W_cm;
  p.tau_min.setConstant(m.tension_min_N);
  p.tau_max.setConstant(m.tension_max_N);
  p.h << 0, 0, 200, 0, 0, 0;
  for (int c = 0; c < kCables; ++c) {
    OtdProblem q = p;
    q.tau_max(c) = q.tau_min(c);
    const OtdResult r = solve_otd(q);
    const auto o = brute_force_otd(q.W, q.h, q.tau_min, q.tau_max, q.g, otd_feasibility_tol(q));
    ASSERT_EQ(r.status == OtdStatus::Ok, o.feasible) << "cable " << c;
    if (!o.feasible) continue;
    EXPECT_EQ(r.tau(c), m.tension_min_N);
    EXPECT_LT((r.tau - o.tau).cwiseAbs().maxCoeff(), 1e-6) << "cable " << c;
  }
}

TEST(OtdInput, NonFiniteOrInvertedBoundsAreBadInput) {
  OtdProblem p;
  p.W.setIdentity();
  p.tau_max.setConstant(10.0);
  p.h(0) = NAN;
  EXPECT_EQ(solve_otd(p).status, OtdStatus::BadInput);
  p.h(0) = 0.0;
  p.tau_max(3) = -1.0;
  EXPECT_EQ(solve_otd(p).status, OtdStatus::BadInput);
  p.tau_max(3) = 10.0;
  p.g(2) = 0.0;
  EXPECT_EQ(solve_otd(p).status, OtdStatus::BadInput);
}

TEST(OtdInput, SingularWrenchMatrixIsInfeasible) {
  OtdProblem p;
  p.W.setZero();
  for (int c = 0; c < kCables; ++c) p.W(0, c) = 1.0;  // rank 1
  p.tau_min.setConstant(1.0);
  p.tau_max.setConstant(10.0);
  const OtdResult r = solve_otd(p);
  EXPECT_EQ(r.status, OtdStatus::Infeasible);
  EXPECT_TRUE(r.tau.allFinite());
}

// Two independent constructions of the feasible set agree: the dual active set's verdict (the
// solver's status) and the polygon cut out by Sutherland-Hodgman clipping (the diagnostic
// vertex count) on random feasible and infeasible problems; the bounded polygon has >= 3
// vertices, a segment 2 and a point 1 (flagged cables).
TEST(OtdPolygon, ClippedPolygonIsNonEmptyExactlyWhenTheSolverFindsTheOptimum) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(21);
  int ok = 0;
  int infeasible = 0;
  for (int c = 0; c < 4000; ++c) {
    OtdProblem p = random_problem(rng, m, c % 4);
    const OtdResult fast = solve_otd(p);
    p.count_polygon_vertices = true;
    const OtdResult r = solve_otd(p);
    EXPECT_EQ(fast.polygon_vertices, -1);  // not counted on the per-cycle path
    ASSERT_EQ(fast.status, r.status);
    EXPECT_EQ(fast.tau, r.tau);
    if (std::fabs(r.margin_N) < 1e-6) continue;  // either way by rounding
    if (r.status == OtdStatus::Ok) {
      ++ok;
      int fixed = 0;
      for (int i = 0; i < kCables; ++i) fixed += p.tau_max(i) == p.tau_min(i) ? 1 : 0;
      EXPECT_GE(r.polygon_vertices, fixed == 0 ? 3 : (fixed == 1 ? 2 : 1)) << "case " << c;
    } else {
      ++infeasible;
      EXPECT_EQ(r.polygon_vertices, 0) << "case " << c << " margin " << r.margin_N;
    }
  }
  EXPECT_GT(ok, 1000);
  EXPECT_GT(infeasible, 1000);
}

// Shrinking every bound by s (tau_min + s, tau_max - s) moves the largest eps by exactly s, so
// the margin must be eps* - s: positive inside, zero where the polygon is a single point (the
// max-margin tension itself, which must be returned and match the oracle), negative beyond.
TEST(OtdMargin, ShrinkingTheBoundsBySShiftsTheMarginBySUpToTheSinglePointPolygonAndBeyond) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(22);
  int point_polygons = 0;
  for (int c = 0; c < 300; ++c) {
    OtdProblem p = random_problem(rng, m, c % 4);
    for (int i = 0; i < kCables; ++i) p.tau_max(i) = std::max(p.tau_max(i), p.tau_min(i) + 50.0);  // no flags
    const OtdResult r0 = solve_otd(p);
    // Cables narrower than 2 eps* would become fixed (or inverted) when shrunk: not this case.
    if (!(r0.margin_N > 1.0) || (p.tau_max - p.tau_min).minCoeff() < 2.0 * r0.margin_N + 1.0) continue;
    for (const double f : {0.5, 1.0, 1.0 + 1e-3}) {
      const double s = f * r0.margin_N;
      OtdProblem q = p;
      q.tau_min.array() += s;
      q.tau_max.array() -= s;
      const OtdResult r = solve_otd(q);
      EXPECT_NEAR(r.margin_N, r0.margin_N - s, 1e-6 * (1.0 + r0.margin_N)) << "case " << c << " f " << f;
      EXPECT_TRUE(r.margin_exact);
      if (f < 1.0) {
        EXPECT_EQ(r.status, OtdStatus::Ok);
      } else if (f > 1.0) {
        EXPECT_EQ(r.status, OtdStatus::Infeasible) << "case " << c;
        EXPECT_EQ(r.tau, q.tau_min);
      } else {
        // The single-point polygon: within the feasibility tolerance, so solved, and that point
        // is the only feasible tension: the oracle (active sets on all 8 tensions) agrees.
        ++point_polygons;
        ASSERT_EQ(r.status, OtdStatus::Ok) << "case " << c;
        EXPECT_LE(max_violation(q, r.tau), otd_feasibility_tol(q));
        EXPECT_LT((q.W * r.tau - q.h).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + q.h.cwiseAbs().maxCoeff()));
        const auto o = brute_force_otd(q.W, q.h, q.tau_min, q.tau_max, q.g, 1e-7);
        if (o.feasible) {
          EXPECT_LT((r.tau - o.tau).cwiseAbs().maxCoeff(), 1e-4) << "case " << c;
        }
      }
    }
  }
  EXPECT_GT(point_polygons, 50);
}

// A nearly singular W: rank 5 plus a perturbation. Below the conditioning threshold (1e-10 of
// the largest pivot) the pose counts as singular (infeasible, margin -inf); a merely
// ill-conditioned W (1e-6) is still solved exactly, as the brute-force oracle says.
TEST(OtdInput, NearlySingularWrenchMatrixIsSingularBelowTheThresholdAndExactAbove) {
  std::mt19937_64 rng(23);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solved = 0;
  for (int c = 0; c < 200; ++c) {
    OtdProblem p;
    for (int r = 0; r < 6; ++r) {
      for (int i = 0; i < kCables; ++i) p.W(r, i) = n(rng);
    }
    // Row 5 a combination of rows 0..4: rank 5, then perturbed by delta.
    const double delta = c % 2 == 0 ? 1e-14 : 1e-6;
    Eigen::Matrix<double, 1, kCables> pert;
    for (int i = 0; i < kCables; ++i) pert(i) = n(rng);
    p.W.row(5) = 0.3 * p.W.row(0) - 0.7 * p.W.row(2) + 0.2 * p.W.row(4) + delta * pert;
    p.tau_min.setConstant(10.0);
    p.tau_max.setConstant(1000.0);
    Tensions t0;
    for (int i = 0; i < kCables; ++i) t0(i) = 10.0 + 990.0 * u(rng);
    p.h = p.W * t0;
    const OtdResult r = solve_otd(p);
    if (c % 2 == 0) {
      EXPECT_EQ(r.status, OtdStatus::Infeasible) << "case " << c;
      EXPECT_EQ(r.margin_N, -kInf);
      EXPECT_TRUE(r.tau.allFinite());
      continue;
    }
    ASSERT_NE(r.status, OtdStatus::BadInput);
    if (std::fabs(r.margin_N) < 1e-6) continue;
    // The oracle's own 16 x 16 KKT elimination loses digits here (its W tau - h is 1e-8, ours
    // 1e-12, and now and then it misses the feasible set), so a solution is certified directly:
    // W tau = h, the bounds and the KKT signs; an infeasible verdict must agree with the oracle.
    if (r.status == OtdStatus::Ok) {
      ++solved;
      EXPECT_GT(r.margin_N, 0.0);
      std::string why;
      EXPECT_TRUE(kkt_certificate(p, r.tau, why)) << "case " << c << ": " << why;
    } else {
      EXPECT_LT(r.margin_N, 0.0);
      EXPECT_FALSE(brute_force_otd(p.W, p.h, p.tau_min, p.tau_max, p.g, otd_feasibility_tol(p)).feasible)
          << "case " << c << " margin " << r.margin_N;
    }
  }
  EXPECT_GT(solved, 50);
}

// Two cables with nearly the same wrench column (1e-9 apart) give nearly parallel half-planes;
// their vertices are ill-conditioned but the optimum must still match the oracle.
TEST(OtdOracle, NearlyParallelHalfPlanesMatchTheOracle) {
  std::mt19937_64 rng(24);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int feasible = 0;
  for (int c = 0; c < 400; ++c) {
    OtdProblem p;
    for (int r = 0; r < 6; ++r) {
      for (int i = 0; i < kCables; ++i) p.W(r, i) = n(rng);
    }
    for (int r = 0; r < 6; ++r) p.W(r, 1) = p.W(r, 0) * (1.0 + 1e-9 * n(rng));
    for (int i = 0; i < kCables; ++i) {
      p.tau_min(i) = 50.0 * u(rng);
      p.tau_max(i) = p.tau_min(i) + 100.0 + 900.0 * u(rng);
    }
    Tensions t0;
    for (int i = 0; i < kCables; ++i) t0(i) = p.tau_min(i) + u(rng) * (p.tau_max(i) - p.tau_min(i));
    p.h = p.W * t0;
    if (c % 2 == 1) {
      for (int i = 0; i < 6; ++i) p.h(i) += 300.0 * n(rng);
    }
    const OtdResult r = solve_otd(p);
    const auto o = brute_force_otd(p.W, p.h, p.tau_min, p.tau_max, p.g, otd_feasibility_tol(p));
    ASSERT_TRUE(r.tau.allFinite());
    if (std::fabs(r.margin_N) < 1e-6) continue;
    ASSERT_EQ(r.status == OtdStatus::Ok, o.feasible) << "case " << c << " margin " << r.margin_N;
    if (!o.feasible) continue;
    ++feasible;
    // Cables 0 and 1 pull alike: only their sum is well determined by W tau = h, the split
    // comes from the cost; compare the costs and the sum tightly, each tension loosely.
    EXPECT_NEAR(0.5 * r.tau.dot(p.g.cwiseProduct(r.tau)), o.cost, 1e-6 * (1.0 + o.cost)) << "case " << c;
    EXPECT_LT((r.tau - o.tau).cwiseAbs().maxCoeff(), 1e-3) << "case " << c;
  }
  EXPECT_GT(feasible, 50);
}

// An exactly rank-deficient W whose elimination leaves exact zeros (small-integer entries, two
// equal wrench rows): the remaining column is zero on every unpicked cable, so the pivot search
// must report singular rather than fall back on an already picked cable.
TEST(OtdInput, ExactlyRankDeficientIntegerWrenchMatrixIsSingular) {
  OtdProblem p;
  p.W << 1, 0, 0, 0, 0, 0, 1, -1,  //
      1, 0, 0, 0, 0, 0, 1, -1,     // = row 0
      0, 0, 1, 0, 0, 0, 1, -1,     //
      0, 0, 0, 1, 0, 0, 1, -1,     //
      0, 0, 0, 0, 1, 0, 1, -1,     //
      0, 0, 0, 0, 0, 1, 1, -1;
  p.tau_min.setConstant(30.0);
  p.tau_max.setConstant(2000.0);
  p.h.setConstant(10.0);
  const OtdResult r = solve_otd(p);
  EXPECT_EQ(r.status, OtdStatus::Infeasible);
  EXPECT_EQ(r.margin_N, -kInf);
  EXPECT_EQ(r.tau, p.tau_min);
  // The same matrix with its rows in another order, and with the duplicate scaled.
  OtdProblem q = p;
  q.W.row(0).swap(q.W.row(5));
  q.W.row(1) *= -3.0;
  EXPECT_EQ(solve_otd(q).status, OtdStatus::Infeasible);
}
