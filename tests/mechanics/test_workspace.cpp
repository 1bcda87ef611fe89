// SPDX-License-Identifier: Apache-2.0
// The workspace margin (hyperplane shifting, closed-form worst wrench) against brute force: the
// OTD margin at every vertex of the design wrench set. Interference primitives against sampling.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "cdli/mechanics/interference.hpp"
#include "cdli/mechanics/otd.hpp"
#include "cdli/mechanics/workspace.hpp"
#include "oracles.hpp"

using namespace cdli::mech;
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

// Every vertex of the design set (gyroscopic term off: it is a ball, not a polytope); cables in
// `flagged` get tau_max = tau_min, as the OTD is called for an interfering cable.
double vertex_margin(const Machine& m, const PlatformModel& pm, const Pose& pose, const Kinematics& k,
                     const DesignLoad& d, unsigned flagged = 0) {
  Mat6 T = Mat6::Zero();
  T.topLeftCorner<3, 3>() = pose.Q;
  T.bottomRightCorner<3, 3>() = pose.Q;
  T.bottomLeftCorner<3, 3>() = skew(-(pose.Q * pm.com_PF)) * pose.Q;
  const Mat3 I = pose.Q * pm.inertia_cm_PF * pose.Q.transpose();
  double worst = INFINITY;
  for (int v = 0; v < (1 << 12); ++v) {
    auto b = [&](int i) { return ((v >> i) & 1) != 0 ? 1.0 : -1.0; };
    const Wrench uf = foot_wrench_PF(b(0) * d.shear_N, b(1) * d.shear_N, b(2) > 0 ? d.vertical_N : -d.lift_N,
                                     b(3) * d.cop_x_m, b(4) * d.cop_y_m, b(5) * d.free_moment_Nm);
    Wrench h = -(T * uf);
    h(2) += pm.mass_kg * kGravity_m_s2;
    h.head<3>() += Vec3(b(6) * d.inertia_force_N.x(), b(7) * d.inertia_force_N.y(), b(8) * d.inertia_force_N.z());
    h.tail<3>() += I * Vec3(b(9), b(10), b(11)) * d.ang_acc_rad_s2;
    OtdProblem p;
    p.W = k.W_cm;
    p.h = h;
    p.tau_min.setConstant(m.tension_min_N);
    p.tau_max.setConstant(m.tension_max_N);
    for (int i = 0; i < kCables; ++i) {
      if (((flagged >> i) & 1U) != 0U) p.tau_max(i) = m.tension_min_N;
    }
    worst = std::min(worst, solve_otd(p).margin_N);
  }
  return worst;
}

}  // namespace

TEST(Workspace, DesignMarginEqualsWorstOtdMarginOverAllVertices) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(21);
  const long cases = cdli::mech::testing::env_count("CDLI_WS_VERTEX_CASES", 40);
  if (cases == 0) GTEST_SKIP() << "CDLI_WS_VERTEX_CASES=0 (the ASan build): run in release";
  for (long c = 0; c < cases; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose pose = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, pose, k);
    DesignLoad d = design_load(m, pm);
    d.ang_vel_rad_s = 0.0;
    const double scale = 0.05 + 0.95 * static_cast<double>(c % 5) / 4.0;  // feasible and infeasible
    d.vertical_N *= scale;
    d.shear_N *= scale;
    d.lift_N *= scale;
    const CapacityMargin cm = design_margin(m, pm, pose, k, d);
    const double brute = vertex_margin(m, pm, pose, k, d);
    EXPECT_NEAR(cm.margin_N, brute, 1e-6 * (1.0 + std::fabs(brute))) << "case " << c;
    EXPECT_EQ(cm.facets, 56);
  }
}

TEST(Workspace, FlaggedMarginWithoutFlagsEqualsDesignMargin) {
  // GIVEN random poses and design sets; WHEN no cable is flagged; THEN the general facet
  // enumeration (generalised cross products) gives the null-space method's margin.
  const Machine m = shipped_machine();
  std::mt19937_64 rng(24);
  for (int c = 0; c < 200; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose pose = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, pose, k);
    DesignLoad d = design_load(m, pm);
    const double scale = 0.05 + 0.95 * static_cast<double>(c % 5) / 4.0;
    d.vertical_N *= scale;
    d.shear_N *= scale;
    const CapacityMargin a = design_margin(m, pm, pose, k, d);
    const CapacityMargin b = design_margin_flagged(m, pm, pose, k, d, 0);
    EXPECT_NEAR(a.margin_N, b.margin_N, 1e-7 * (1.0 + std::fabs(a.margin_N))) << "case " << c;
    EXPECT_EQ(a.facets, b.facets);
  }
}

TEST(Workspace, FlaggedMarginEqualsWorstOtdMarginWithFlaggedCablesAtTauMin) {
  // The oracle: the OTD (tau_max = tau_min on the flagged cables) at every vertex of the design
  // set; one and two flagged cables (7 and 6 free: a parallelotope), feasible and infeasible.
  const Machine m = shipped_machine();
  std::mt19937_64 rng(25);
  std::uniform_int_distribution<int> pick(0, kCables - 1);
  const long cases = cdli::mech::testing::env_count("CDLI_WS_VERTEX_CASES", 40);
  if (cases == 0) GTEST_SKIP() << "CDLI_WS_VERTEX_CASES=0";
  int feasible = 0;
  for (long c = 0; c < cases; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose pose = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, pose, k);
    DesignLoad d = design_load(m, pm);
    d.ang_vel_rad_s = 0.0;
    const double scale = 0.02 + 0.5 * static_cast<double>(c % 4) / 3.0;
    d.vertical_N *= scale;
    d.shear_N *= scale;
    d.lift_N *= scale;
    d.free_moment_Nm *= scale;
    unsigned flags = 1U << static_cast<unsigned>(pick(rng));
    if (c % 2 == 1) flags |= 1U << static_cast<unsigned>(pick(rng));  // sometimes the same: one flag
    const CapacityMargin cm = design_margin_flagged(m, pm, pose, k, d, static_cast<std::uint8_t>(flags));
    const double brute = vertex_margin(m, pm, pose, k, d, flags);
    ASSERT_FALSE(cm.singular) << "case " << c;
    EXPECT_NEAR(cm.margin_N, brute, 1e-6 * (1.0 + std::fabs(brute))) << "case " << c << " flags " << flags;
    if (brute >= 0.0) ++feasible;
  }
  std::printf("flagged margin vs OTD at all vertices: %ld cases, %d feasible\n", cases, feasible);
  if (cases >= 20) {
    EXPECT_GT(feasible, 0);  // both verdicts are exercised
    EXPECT_LT(feasible, cases);
  }
}

TEST(Workspace, FlaggedMarginWithFewerThanSixFreeCablesIsSingular) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Kinematics k;
  ikp(pm, pm.home, k);
  const CapacityMargin cm = design_margin_flagged(m, pm, pm.home, k, design_load(m, pm), 0b00000111);
  EXPECT_TRUE(cm.singular);
  EXPECT_EQ(cm.margin_N, -kInf);
}

TEST(Interference, SegmentDistanceMatchesDenseSampling) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int c = 0; c < 300; ++c) {
    const Vec3 p0(u(rng), u(rng), u(rng));
    const Vec3 p1 = c % 10 == 0 ? p0 : Vec3(u(rng), u(rng), u(rng));  // degenerate too
    const Vec3 q0(u(rng), u(rng), u(rng));
    const Vec3 q1 = c % 7 == 0 ? q0 + (p1 - p0) * 0.5 : Vec3(u(rng), u(rng), u(rng));  // parallel too
    double best = INFINITY;
    const int n = 400;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        best = std::min(best, (p0 + (p1 - p0) * (1.0 * i / n) - q0 - (q1 - q0) * (1.0 * j / n)).norm());
      }
    }
    const double d = std::sqrt(segment_distance2(p0, p1, q0, q1));
    EXPECT_LE(d, best + 1e-12);
    EXPECT_GT(d, best - 6e-3);  // sampling resolution
  }
}

TEST(Interference, SegmentBoxTestMatchesPointSampling) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Aabb box{Vec3(-0.2, -0.1, -0.05), Vec3(0.2, 0.1, 0.05)};
  for (int c = 0; c < 2000; ++c) {
    Pose pose;
    pose.p = Vec3(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    pose.Q = rpy_to_matrix(u(rng), u(rng), u(rng));
    const Vec3 a(0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng));
    const Vec3 b(0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng));
    bool sampled = false;
    for (int i = 0; i <= 2000 && !sampled; ++i) {
      const Vec3 q = pose.Q.transpose() * (a + (b - a) * (i / 2000.0) - pose.p);
      sampled = (q.array() >= box.lo.array()).all() && (q.array() <= box.hi.array()).all();
    }
    const bool exact = segment_hits_box(a, b, pose, box, 0.0, 0.0);
    if (sampled) {
      EXPECT_TRUE(exact) << "case " << c;  // sampling can only miss grazing hits
    }
  }
}

TEST(Interference, CableThroughTheOtherPlatformIsFlagged) {
  const Machine m = shipped_machine();
  const PlatformModel& L = m.platform[0];
  Pose left = L.home;
  Kinematics kl;
  ikp(L, left, kl);
  // Put the right platform's box on the first left cable, a third of the way to its anchor.
  const Vec3 a = left.p + kl.arm.col(0);
  const Vec3 mid = a + (L.anchor[0] - a) / 3.0;
  Pose right;
  right.p = mid;
  Kinematics kr;
  ikp(m.platform[1], right, kr);
  const PairInterference pi = pair_interference(m, left, kl, right, kr);
  EXPECT_NE(pi.left_flags & 1U, 0U);
}

TEST(Interference, ShippedHomePosesAreInterferenceFree) {
  const Machine m = shipped_machine();
  for (const PlatformModel& pm : m.platform) {
    Kinematics k;
    ikp(pm, pm.home, k);
    const OwnInterference o = own_interference(m, pm, pm.home, k);
    EXPECT_FALSE(o.any()) << pm.name;
  }
  Kinematics kl;
  Kinematics kr;
  ikp(m.platform[0], m.platform[0].home, kl);
  ikp(m.platform[1], m.platform[1].home, kr);
  const PairInterference pi = pair_interference(m, m.platform[0].home, kl, m.platform[1].home, kr);
  EXPECT_FALSE(pi.any());
  EXPECT_GE(pi.gap_m, m.min_platform_gap_m);
}
