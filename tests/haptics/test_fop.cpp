// SPDX-License-Identifier: Apache-2.0
// FOP (20)-(23): equilibrium residuals, the stick/slip transition at the cone, the single
// contact (10)-(11), the unbalanced and bad-input cases, and random cases against independent
// solvers (a barrier SOCP for sticking, brute force over active sets for slipping).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "cdli/haptics/fop.hpp"
#include "common.hpp"
#include "oracles.hpp"

using namespace cdli::haptics;
using namespace cdli::haptics::testing;

namespace {

Selection pushing_selection(const Contacts& c, const Wrench& h_a) {
  ContactGeometry g;
  return g.select(c, rigid_floor(), h_a, Mat3::Identity());
}

Wrench wrench_of(const Contacts& c, const std::array<Vec3, kMaxContacts>& G) {
  Wrench h = Wrench::Zero();
  for (int i = 0; i < c.count; ++i) {
    h.head<3>() += G[static_cast<std::size_t>(i)];
    h.tail<3>() += c.points[static_cast<std::size_t>(i)].q_PF.cross(G[static_cast<std::size_t>(i)]);
  }
  return h;
}

void expect_in_cones(const Contacts& c, const FopResult& r, double mu) {
  for (int i = 0; i < c.count; ++i) {
    const Vec3& G = r.gamma_a_PF[static_cast<std::size_t>(i)];
    const Vec3& n = c.points[static_cast<std::size_t>(i)].n_PF;
    const double push = -n.dot(G);
    EXPECT_GE(push, -1e-9);
    EXPECT_LE((G + n * push).norm(), mu * push + 1e-7) << "contact " << i;
  }
}

int env_int(const char* name, int dflt) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atoi(v) : dflt;
}

}  // namespace

TEST(Fop, StandingEquilibriumIsEvenAndExact) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a = Wrench::Zero();
  h_a(2) = -700.0;  // the foot presses down
  const Selection s = pushing_selection(c, h_a);
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  ASSERT_EQ(r.status, FopStatus::kStick);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(r.gamma_a_PF[static_cast<std::size_t>(i)].z(), -175.0, 1e-9);
    EXPECT_NEAR(r.gamma_a_PF[static_cast<std::size_t>(i)].head<2>().norm(), 0.0, 1e-9);
  }
  EXPECT_LT(fop_residual(c, s, h_a, r).norm(), 1e-10 * h_a.norm());
}

TEST(Fop, EquilibriumResidualsWithShearAndMoments) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a;
  h_a << 80.0, -30.0, -650.0, 4.0, -25.0, 3.0;
  const Selection s = pushing_selection(c, h_a);
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  ASSERT_EQ(r.status, FopStatus::kStick);
  EXPECT_LT(r.residual, 1e-9 * h_a.norm());
  EXPECT_LT((s.Pio_PF * (h_a - wrench_of(c, r.gamma_a_PF))).norm(), 1e-9 * h_a.norm());
  expect_in_cones(c, r, 0.6);
}

TEST(Fop, StickSlipTransitionAtTheCone) {
  const double mu = 0.5;
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  for (double ratio : {0.0, 0.25, 0.49, 0.499, 0.501, 0.6, 1.5}) {
    Wrench h_a = Wrench::Zero();
    h_a(0) = 600.0 * ratio;
    h_a(2) = -600.0;
    const Selection s = pushing_selection(c, h_a);
    Fop fop;
    const FopResult r = fop.solve(c, s, mu, h_a);
    const bool should_stick = ratio <= mu;
    EXPECT_EQ(r.status, should_stick ? FopStatus::kStick : FopStatus::kSlip) << "ratio " << ratio;
    EXPECT_LT(r.residual, 1e-8 * h_a.norm()) << "ratio " << ratio;
    const double cos_alpha = 1.0 / std::sqrt(1.0 + mu * mu);
    for (int i = 0; i < 4; ++i) {
      const auto k = static_cast<std::size_t>(i);
      EXPECT_EQ(r.slip[k], !should_stick) << "ratio " << ratio;
      // The flags are the cone condition of (23): -n^T G / |G| >= cos(alpha).
      EXPECT_EQ(r.slip[k], r.cone_cos[k] < cos_alpha - 1e-9) << "ratio " << ratio;
    }
  }
}

TEST(Fop, SingleContactIsTenEleven) {
  ContactSet set = sole_set(rigid_floor(), 0.0, 1);
  set.points[0].q_PF = Vec3(-0.1, 0.0, 0.0);
  const Contacts c = to_contacts(set);
  // The wrench of a point force at q: (10) gives that force back.
  const Vec3 f(20.0, -10.0, -300.0);
  Wrench h_a;
  h_a << f, c.points[0].q_PF.cross(f);
  const Selection s = pushing_selection(c, h_a);
  EXPECT_EQ(s.contact_case, 1);
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  EXPECT_EQ(r.status, FopStatus::kSingle);
  EXPECT_LT((r.gamma_a_PF[0] - f).norm(), 1e-9);
  EXPECT_FALSE(r.slip[0]);
  // (11): a pull gives no contact force.
  Wrench pull = -h_a;
  EXPECT_LT(single_contact_force(c.points[0], pull).norm(), 1e-12);
}

TEST(Fop, CentreOfPressureOutsideTheSupportIsUnbalancedNotACrash) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a = Wrench::Zero();
  h_a(2) = -500.0;
  h_a(4) = -500.0 * 0.3;  // CoP 0.3 m ahead of a 0.13 m half-length: no pushing equilibrium
  const Selection s = pushing_selection(c, h_a);
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  EXPECT_EQ(r.status, FopStatus::kUnbalanced);
  EXPECT_GT(r.residual, 1.0);
  for (int i = 0; i < 4; ++i) {
    const Vec3& G = r.gamma_a_PF[static_cast<std::size_t>(i)];
    EXPECT_TRUE(G.allFinite());
    EXPECT_GE(-G.z(), -1e-9);  // pushes, never pulls
  }
  EXPECT_LE(r.iterations, 3 * fop.config().max_newton);
}

// Recorded in the SIL walk (seed 1, 43.155 s): the toe's 4.7 cm strip of a sole on a stair's
// tread, its normal tilted 0.4 mrad, the foot's centre of pressure 0.15 mm behind the strip's back
// edge. GIVEN no pushing equilibrium THEN the distribution is the closest pushing one (unbalanced
// by a fraction of a N m), not a "slip" that balances the moment through the 0.4 mrad tilt with
// 2000-3600 N of opposed tangential forces (rendered as kinetic friction, they pushed the plate
// 340 N forward and a reel latched). Oracle: the forces of the support's own statics (Sum|G| of
// the order of |f|), and the residual of what is left out.
TEST(Fop, GivenTheCentreOfPressureJustOffAToeStripThenNoHugeOpposedForcesBalanceItThroughTheTilt) {
  Contacts c;
  c.count = 4;
  const double xs[4] = {0.13, 0.13, 0.083558, 0.08275};
  const double ys[4] = {0.05, -0.05, 0.05, -0.05};
  const Vec3 n = Vec3(-0.000381, -0.000119, 1.0).normalized();
  for (int i = 0; i < 4; ++i) {
    auto& p = c.points[static_cast<std::size_t>(i)];
    p.q_PF = Vec3(xs[i], ys[i], 0.0);
    p.n_PF = n;
    p.t_PF = n.cross(Vec3::UnitY()).cross(n).normalized();
    p.penetration_m = 0.0012;
  }
  Wrench h_a;
  h_a << 92.0, 41.2, -703.7, 2.08, 58.43, -4.70;
  const Selection s = pushing_selection(c, h_a);
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  double sum_N = 0.0;
  for (int i = 0; i < 4; ++i) sum_N += r.gamma_a_PF[static_cast<std::size_t>(i)].norm();
  EXPECT_NE(r.status, FopStatus::kStick);
  EXPECT_LE(sum_N, 1.5 * h_a.head<3>().norm()) << to_string(r.status);
  EXPECT_EQ(r.status, FopStatus::kUnbalanced);
  // What is left out is of the order of the moment of 0.15 mm of centre of pressure (0.1 N m;
  // the elastic stage trades its residual against |G|^2 at 1e6), not of newtons.
  EXPECT_LE(r.residual, 2.0);
  std::printf("[ figure   ] %s: sum |G| %.1f N for |f| %.1f N, residual %.3f\n", to_string(r.status), sum_N,
              h_a.head<3>().norm(), r.residual);
  for (int i = 0; i < 4; ++i) {
    const Vec3& G = r.gamma_a_PF[static_cast<std::size_t>(i)];
    EXPECT_GE(-n.dot(G), -1e-9);  // pushes, never pulls
  }
}

TEST(Fop, BadInputIsAValueNotACrash) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a = Wrench::Zero();
  h_a(2) = -500.0;
  const Selection s = pushing_selection(c, h_a);
  h_a(3) = std::numeric_limits<double>::quiet_NaN();
  Fop fop;
  const FopResult r = fop.solve(c, s, 0.6, h_a);
  EXPECT_EQ(r.status, FopStatus::kBadInput);
  EXPECT_EQ(r.count, 0);
}

TEST(Fop, NotPushingMeansNoForces) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a = Wrench::Zero();
  h_a(2) = +50.0;  // the foot lifts
  const Selection s = pushing_selection(c, h_a);
  EXPECT_FALSE(s.pushing);
  Fop fop;
  EXPECT_EQ(fop.solve(c, s, 0.6, h_a).status, FopStatus::kNoContact);
}

TEST(Fop, WarmStartNeedsFewerIterations) {
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  Wrench h_a;
  h_a << 120.0, 60.0, -650.0, 10.0, -30.0, 4.0;
  const Selection s = pushing_selection(c, h_a);
  Fop fop;
  const FopResult cold = fop.solve(c, s, 0.6, h_a);
  h_a(0) += 1.0;
  const FopResult warm = fop.solve(c, s, 0.6, h_a);
  EXPECT_EQ(warm.status, FopStatus::kStick);
  EXPECT_LE(warm.iterations, cold.iterations);
}

// Random cases: 2 to 8 contacts with tilted normals, loads built from random forces partly
// outside their cones (so both stick and slip occur), normalised so that |h_a| = 1 and the
// 1e-6 tolerance is relative. Same optimum as the oracles within 1e-6.
TEST(Fop, RandomCasesMatchIndependentSolvers) {
  const int cases = env_int("CDLI_FOP_ORACLE_CASES", 300);
  std::mt19937 rng(20240613);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int sticks = 0, slips = 0;
  for (int k = 0; k < cases; ++k) {
    const int sizes[6] = {2, 3, 4, 4, 6, 8};
    const int m = sizes[k % 6];
    Contacts c;
    c.count = m;
    for (int i = 0; i < m; ++i) {
      auto& p = c.points[static_cast<std::size_t>(i)];
      // Spread on the sole, at least 10 mm apart by construction (a grid with jitter).
      p.q_PF =
          Vec3(-0.12 + 0.24 * (i % 4) / 3.0 + 0.01 * U(rng), (i < 4 ? -0.04 : 0.04) + 0.005 * U(rng), 0.005 * U(rng));
      const bool tilt = (k % 3) == 0;
      p.n_PF = tilt ? Vec3(0.25 * U(rng), 0.25 * U(rng), 1.0).normalized() : Vec3::UnitZ();
      p.t_PF = basis_from_normal(p.n_PF, Vec3::UnitX()).col(0);
    }
    const double mu = 0.3 + 0.7 * (0.5 + 0.5 * U(rng));
    std::array<Vec3, kMaxContacts> G{};
    for (int i = 0; i < m; ++i) {
      const auto& n = c.points[static_cast<std::size_t>(i)].n_PF;
      const Mat3 B = basis_from_normal(n, Vec3::UnitX());
      const double lam = 50.0 + 150.0 * (0.5 + 0.5 * U(rng));
      const double tang = mu * lam * ((k % 2) == 0 ? 1.0 : 2.0) * (0.5 + 0.5 * U(rng));
      const double ang = 3.14159 * U(rng);
      G[static_cast<std::size_t>(i)] = -lam * n + tang * (std::cos(ang) * B.col(0) + std::sin(ang) * B.col(1));
    }
    Wrench h_a = wrench_of(c, G);
    h_a /= h_a.norm();
    GeometryConfig gc;
    gc.push_enter_N = 1e-6;
    gc.push_exit_N = 0.0;
    ContactGeometry geo(gc);
    const Selection s = geo.select(c, rigid_floor(), h_a, Mat3::Identity());
    ASSERT_TRUE(s.pushing);
    Fop fop;
    const FopResult r = fop.solve(c, s, mu, h_a);
    ASSERT_TRUE(r.status == FopStatus::kStick || r.status == FopStatus::kSlip) << "case " << k;
    EXPECT_LT(r.residual, 1e-8) << "case " << k;

    // The oracle's problem from the same definitions: rows of S_o Q_g^T R, S_o Q_g^T h_a.
    const Mat6 QgT = block_rotation(s.Qc).transpose();
    int rows = 0;
    for (int j = 0; j < 6; ++j) rows += s.So_diag(j) > 0.5 ? 1 : 0;
    MatX A = MatX::Zero(rows, 3 * m);
    VecX b = VecX::Zero(rows);
    ConeData cd;
    for (int i = 0; i < m; ++i) {
      Eigen::Matrix<double, 6, 3> R;
      R.topRows<3>().setIdentity();
      R.bottomRows<3>() = skew(c.points[static_cast<std::size_t>(i)].q_PF);
      const Eigen::Matrix<double, 6, 3> QR = QgT * R;
      int row = 0;
      for (int j = 0; j < 6; ++j) {
        if (s.So_diag(j) > 0.5) A.block<1, 3>(row++, 3 * i) = QR.row(j);
      }
      cd.n.push_back(c.points[static_cast<std::size_t>(i)].n_PF);
      cd.mu.push_back(mu);
    }
    {
      const Vec6 hb = QgT * h_a;
      int row = 0;
      for (int j = 0; j < 6; ++j) {
        if (s.So_diag(j) > 0.5) b(row++) = hb(j);
      }
    }
    VecX mine(3 * m);
    for (int i = 0; i < m; ++i) mine.segment<3>(3 * i) = r.gamma_a_PF[static_cast<std::size_t>(i)];
    EXPECT_LT((A * mine - b).norm(), 1e-8) << "case " << k;
    if (r.status == FopStatus::kStick) {
      ++sticks;
      expect_in_cones(c, r, mu);
      const auto ref = socp_barrier(A, b, cd);
      ASSERT_TRUE(ref.has_value()) << "case " << k;
      EXPECT_LT((mine - *ref).cwiseAbs().maxCoeff(), 1e-6) << "case " << k << " m=" << m;
      EXPECT_NEAR(0.5 * mine.squaredNorm(), 0.5 * ref->squaredNorm(), 1e-6) << "case " << k;
    } else {
      ++slips;
      // No sticking solution: the barrier method must not find one either.
      EXPECT_FALSE(socp_barrier(A, b, cd).has_value()) << "case " << k << " iters " << r.iterations << " m " << m;
      const auto ref = halfspace_bruteforce(A, b, cd);
      ASSERT_TRUE(ref.has_value()) << "case " << k;
      EXPECT_LT((mine - *ref).cwiseAbs().maxCoeff(), 1e-6) << "case " << k << " m=" << m;
      for (int i = 0; i < m; ++i) {
        const auto kk = static_cast<std::size_t>(i);
        const double cos_alpha = 1.0 / std::sqrt(1.0 + mu * mu);
        EXPECT_EQ(r.slip[kk], r.cone_cos[kk] < cos_alpha - 1e-9 && r.gamma_a_PF[kk].norm() > 1e-9);
      }
    }
  }
  std::printf("FOP oracle cases: %d stick, %d slip\n", sticks, slips);
  EXPECT_GT(sticks, cases / 10);
  EXPECT_GT(slips, cases / 20);
}
