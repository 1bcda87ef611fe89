// SPDX-License-Identifier: Apache-2.0
// IKP against hand-computed values and finite differences; DKP round trips, noise, cold start,
// branch jumps; motion estimates on uneven periods; homing calibration and offset detection.
#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <random>

#include "cdli/mechanics/kinematics.hpp"
#include "cdli/plant/reel_plant.hpp"
#include "oracles.hpp"

using namespace cdli::mech;
using cdli::mech::testing::shipped_machine;

namespace {

// A hand-checkable platform: attachment at the F/T origin offset by whole centimetres, anchors
// on a 3-4-5 triangle.
PlatformModel hand_platform() {
  PlatformModel pm;
  pm.com_PF = Vec3(0.0, 0.0, -0.04);
  for (int i = 0; i < kCables; ++i) {
    pm.attach_PF[static_cast<std::size_t>(i)] = Vec3(0.1 * (i % 2 == 0 ? 1 : -1), 0.05 * (i < 4 ? 1 : -1), 0.0);
    pm.anchor[static_cast<std::size_t>(i)] = Vec3(i, 0.0, 3.0);
  }
  pm.attach_PF[0] = Vec3(0.1, 0.0, 0.0);
  pm.anchor[0] = Vec3(3.1, 0.0, 4.0);  // from (0.1, 0, 0): (3, 0, 4), length 5
  return pm;
}

Pose random_pose(std::mt19937_64& rng, const PlatformModel& pm) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Pose p;
  for (int i = 0; i < 3; ++i) p.p(i) = pm.ws.lo(i) + u(rng) * (pm.ws.hi(i) - pm.ws.lo(i));
  const double t = pm.ws_tilt_rad;
  p.Q = rpy_to_matrix((2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t);
  return p;
}

double rot_err(const Mat3& a, const Mat3& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}

}  // namespace

TEST(Ikp, GoldenValuesComputedByHand) {
  const PlatformModel pm = hand_platform();
  Kinematics k;
  ikp(pm, Pose{}, k);
  // Cable 0: l = (3.1, 0, 4) - (0.1, 0, 0) = (3, 0, 4): rho = 5, u = (0.6, 0, 0.8);
  // moment about the F/T origin b x u = (0.1, 0, 0) x (0.6, 0, 0.8) = (0, -0.08, 0);
  // about the centre of mass (b - r_cm) = (0.1, 0, 0.04): x u = (0, 0.024 - 0.08, 0) = (0, -0.056, 0).
  EXPECT_NEAR(k.rho_m(0), 5.0, 1e-15);
  EXPECT_NEAR(k.u(0, 0), 0.6, 1e-15);
  EXPECT_NEAR(k.u(2, 0), 0.8, 1e-15);
  EXPECT_NEAR(k.W(4, 0), -0.08, 1e-15);
  EXPECT_NEAR(k.W_cm(4, 0), -0.056, 1e-15);
  EXPECT_NEAR(k.W_cm(3, 0), 0.0, 1e-15);
  // Translate by (0, 0, 1) and yaw 90 deg: b -> (0, 0.1, 1); l = (3.1, -0.1, 3), rho = sqrt(19.62).
  Pose p;
  p.p = Vec3(0, 0, 1);
  p.Q = rpy_to_matrix(0, 0, M_PI / 2);
  ikp(pm, p, k);
  EXPECT_NEAR(k.rho_m(0), std::sqrt(3.1 * 3.1 + 0.01 + 9.0), 1e-14);
  EXPECT_NEAR(k.arm(1, 0), 0.1, 1e-15);
}

TEST(Ikp, WrenchMatrixIsMinusTheLengthJacobian) {
  // Principle of virtual work: d rho / d[p; theta] = -W^T (F/T origin), checked by central
  // differences on the shipped geometry.
  const Machine m = shipped_machine();
  std::mt19937_64 rng(5);
  for (int c = 0; c < 50; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose x = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, x, k);
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      Pose a = x;
      Pose b = x;
      if (j < 3) {
        a.p(j) += h;
        b.p(j) -= h;
      } else {
        Vec3 w = Vec3::Zero();
        w(j - 3) = h;
        a.Q = rotvec_exp(w) * x.Q;
        b.Q = rotvec_exp(-w) * x.Q;
      }
      Kinematics ka;
      Kinematics kb;
      ikp(pm, a, ka);
      ikp(pm, b, kb);
      const Lengths fd = (ka.rho_m - kb.rho_m) / (2 * h);
      EXPECT_LT((fd + k.W.row(j).transpose()).cwiseAbs().maxCoeff(), 1e-7);
    }
  }
}

TEST(Ikp, TcmMovesTheSensorWrenchToTheCentreOfMass) {
  const Machine m = shipped_machine();
  PlatformModel pm = m.platform[0];
  pm.ft_rot_PF = rpy_to_matrix(0.1, -0.2, 0.3);  // a sensor mounted rotated, to exercise it
  pm.ft_origin_PF = Vec3(0.01, -0.02, 0.005);
  const Mat3 Q = rpy_to_matrix(0.2, 0.1, -0.3);
  Wrench h_ft;
  h_ft << 10, -20, -700, 5, 30, -2;
  // Oracle: the force applied at the sensor origin, moments summed about the centre of mass.
  const Vec3 f = Q * pm.ft_rot_PF * h_ft.head<3>();
  const Vec3 mo = Q * pm.ft_rot_PF * h_ft.tail<3>();
  const Vec3 r = Q * (pm.ft_origin_PF - pm.com_PF);
  const Wrench h = t_cm(pm, Q) * h_ft;
  EXPECT_LT((h.head<3>() - f).norm(), 1e-12);
  EXPECT_LT((h.tail<3>() - (mo + r.cross(f))).norm(), 1e-12);
}

TEST(Dkp, RoundTripFromIkpWithin1e9Metre) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(8);
  double worst_p = 0.0;
  double worst_r = 0.0;
  int worst_it = 0;
  for (int c = 0; c < 1000; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose truth = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, truth, k);
    Pose warm = truth;  // a warm start 1 ms away: 3 mm and 0.5 deg off
    warm.p += Vec3(0.003, -0.002, 0.001);
    warm.Q = rotvec_exp(Vec3(0.005, 0.004, -0.006)) * truth.Q;
    const DkpResult r = dkp(pm, k.rho_m, warm);
    ASSERT_EQ(r.status, DkpStatus::Ok) << to_string(r.status);
    worst_p = std::max(worst_p, (r.pose.p - truth.p).norm());
    worst_r = std::max(worst_r, rot_err(r.pose.Q, truth.Q));
    worst_it = std::max(worst_it, r.iterations);
  }
  std::printf("[ dkp ] round trip: worst %.3g m, %.3g rad, %d iterations\n", worst_p, worst_r, worst_it);
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
}

// GIVEN the lengths of a pose with one or two of them stale by 5 mm (a reel not heard for a few
// cycles while the platform moves) WHEN those cables are left out THEN the DKP still finds the
// pose to 1e-9 from the 6-7 others (IKP round trip), while using them all is millimetres off.
TEST(Dkp, StaleLengthsLeftOutStillGiveThePoseFromTheOthers) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(21);
  double worst_masked = 0.0;
  double worst_unmasked = 1e9;
  for (int c = 0; c < 200; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose truth = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, truth, k);
    Lengths rho = k.rho_m;
    const int a = c % kCables;
    const int b = (a + 1 + (c / kCables) % (kCables - 1)) % kCables;  // never a
    rho(a) += 0.005;
    DkpOptions opt;
    opt.ignored_cables = static_cast<std::uint8_t>(1U << a);
    if (c % 2 == 1) {
      rho(b) -= 0.005;
      opt.ignored_cables = static_cast<std::uint8_t>(opt.ignored_cables | (1U << b));
    }
    const DkpResult masked = dkp(pm, rho, truth, opt);
    ASSERT_EQ(masked.status, DkpStatus::Ok) << to_string(masked.status) << " case " << c;
    worst_masked = std::max(worst_masked, (masked.pose.p - truth.p).norm() + rot_err(masked.pose.Q, truth.Q));
    const DkpResult all = dkp(pm, rho, truth);
    worst_unmasked = std::min(worst_unmasked, (all.pose.p - truth.p).norm() + rot_err(all.pose.Q, truth.Q));
  }
  EXPECT_LT(worst_masked, 1e-9);
  EXPECT_GT(worst_unmasked, 1e-4);  // the oracle: the stale lengths do move the 8-cable pose
}

TEST(Dkp, MoreThanTwoCablesLeftOutIsBadInput) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Kinematics k;
  ikp(pm, pm.home, k);
  DkpOptions opt;
  opt.ignored_cables = 0x07U;
  EXPECT_EQ(dkp(pm, k.rho_m, pm.home, opt).status, DkpStatus::BadInput);
}

TEST(Dkp, LengthNoiseOf01MillimetreGivesSubMillimetrePose) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 1e-4);
  double sum_p = 0.0;
  double worst_p = 0.0;
  double worst_r = 0.0;
  const int n = 2000;
  for (int c = 0; c < n; ++c) {
    const PlatformModel& pm = m.platform[0];
    const Pose truth = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, truth, k);
    Lengths rho = k.rho_m;
    for (int i = 0; i < kCables; ++i) rho(i) += noise(rng);
    const DkpResult r = dkp(pm, rho, truth);
    ASSERT_EQ(r.status, DkpStatus::Ok);
    const double e = (r.pose.p - truth.p).norm();
    sum_p += e;
    worst_p = std::max(worst_p, e);
    worst_r = std::max(worst_r, rot_err(r.pose.Q, truth.Q));
  }
  std::printf("[ dkp ] 0.1 mm noise: mean position error %.3g mm, worst %.3g mm, worst rotation %.3g deg\n",
              1e3 * sum_p / n, 1e3 * worst_p, worst_r * 180 / M_PI);
  EXPECT_LT(worst_p, 2e-3);
  EXPECT_LT(worst_r, 2.0 * M_PI / 180);
}

TEST(Dkp, ColdStartFromWorkspaceCentreReachesFarPose) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(10);
  int worst_it = 0;
  int single_start_failures = 0;
  DkpOptions one;
  one.max_iterations = 60;
  one.max_jump_m = 10.0;
  one.max_jump_rad = 10.0;
  for (int c = 0; c < 300; ++c) {
    const PlatformModel& pm = m.platform[static_cast<std::size_t>(c % 2)];
    const Pose truth = random_pose(rng, pm);
    Kinematics k;
    ikp(pm, truth, k);
    const Pose centre{(pm.ws.lo + pm.ws.hi) / 2, Mat3::Identity()};
    single_start_failures += dkp(pm, k.rho_m, centre, one).status == DkpStatus::Ok ? 0 : 1;
    const DkpResult r = dkp_cold(pm, k.rho_m);
    ASSERT_EQ(r.status, DkpStatus::Ok) << "case " << c;
    EXPECT_LT((r.pose.p - truth.p).norm(), 1e-9);
    EXPECT_LT(rot_err(r.pose.Q, truth.Q), 1e-9);
    worst_it = std::max(worst_it, r.iterations);
  }
  std::printf("[ dkp ] cold start: worst %d iterations; the centre alone failed %d of 300 (local minima)\n", worst_it,
              single_start_failures);
}

TEST(Dkp, JumpToAnotherPoseIsReportedAsBranchJump) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Pose far = pm.home;
  far.p += Vec3(0.5, 0.1, 0.3);
  Kinematics k;
  ikp(pm, far, k);
  DkpOptions o;
  o.max_iterations = 60;
  const DkpResult r = dkp(pm, k.rho_m, pm.home, o);  // warm start half a metre away
  EXPECT_EQ(r.status, DkpStatus::BranchJump);
}

TEST(Dkp, IterationBoundIsReportedNotExceeded) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Pose far = pm.home;
  far.p += Vec3(0.8, -0.2, 0.6);
  far.Q = rpy_to_matrix(0.25, -0.25, 0.25);
  Kinematics k;
  ikp(pm, far, k);
  DkpOptions o;
  o.max_iterations = 2;
  const DkpResult r = dkp(pm, k.rho_m, pm.home, o);
  EXPECT_EQ(r.status, DkpStatus::NotConverged);
  EXPECT_EQ(r.iterations, 2);
}

TEST(Dkp, NonFiniteOrNonPositiveLengthsAreBadInput) {
  const Machine m = shipped_machine();
  Lengths rho = Lengths::Constant(2.0);
  rho(3) = NAN;
  EXPECT_EQ(dkp(m.platform[0], rho, m.platform[0].home).status, DkpStatus::BadInput);
  rho(3) = -1.0;
  EXPECT_EQ(dkp(m.platform[0], rho, m.platform[0].home).status, DkpStatus::BadInput);
}

TEST(Calibration, HomingAtTheFixtureReproducesTheLengths) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[1];
  Counts at_home;
  for (int i = 0; i < kCables; ++i) at_home(i) = 1000 * (i + 1) - 37;  // arbitrary power-up counts
  const Calibration cal = home_calibration(pm, m.reel, at_home);
  EXPECT_NEAR(cal.m_per_count, 2.0 * M_PI * 0.03 / (16384.0 * 5.0), 1e-15);
  Kinematics k;
  ikp(pm, pm.home, k);
  EXPECT_LT((lengths_from_counts(cal, at_home) - k.rho_m).cwiseAbs().maxCoeff(), 1e-12);
  const DkpResult r = dkp(pm, lengths_from_counts(cal, at_home), pm.home);
  EXPECT_EQ(r.status, DkpStatus::Ok);
}

// A wrong offset on any one cable (a slipped homing, a swapped reel) must show in the DKP
// residual, not be absorbed into a slightly wrong pose: 8 lengths for 6 DOF leave 2 redundant.
TEST(Calibration, WrongOffsetOnAnyCableIsDetectedByTheResidual) {
  const Machine m = shipped_machine();
  std::mt19937_64 rng(15);
  double min_ratio = INFINITY;
  for (const PlatformModel& pm : m.platform) {
    for (int c = 0; c < 100; ++c) {
      const Pose truth = c == 0 ? pm.home : random_pose(rng, pm);
      Kinematics k;
      ikp(pm, truth, k);
      for (int i = 0; i < kCables; ++i) {
        for (double err : {-0.01, 0.01}) {  // 10 mm: a few counts would be noise, this is a fault
          Lengths rho = k.rho_m;
          rho(i) += err;
          const DkpResult r = dkp(pm, rho, truth);
          min_ratio = std::min(min_ratio, r.residual_max_m / std::fabs(err));
          // Inconsistent, or not even converging: either way not Ok and the residual says so.
          EXPECT_NE(r.status, DkpStatus::Ok) << pm.name << " cable " << i << " pose " << c;
          EXPECT_GT(r.residual_max_m, DkpOptions{}.residual_tol_m) << pm.name << " cable " << i << " pose " << c;
        }
      }
    }
  }
  std::printf("[ calibration ] a single-cable offset e shows as a residual >= %.2f e\n", min_ratio);
}

TEST(Motion, UsesTheMeasuredPeriodAndIsExactOnQuadratics) {
  // p(t) = p0 + v0 t + a t^2 / 2 sampled with +-5 % jitter: exact with measured times, wrong
  // with the nominal 1 ms.
  const Vec3 p0(0.1, 0.2, 0.7);
  const Vec3 v0(0.5, -0.2, 0.1);
  const Vec3 a(3.0, 1.0, -2.0);
  const Vec3 w(0.4, -0.3, 0.2);  // constant angular velocity
  std::mt19937_64 rng(16);
  std::uniform_real_distribution<double> jit(-0.05e-3, 0.05e-3);
  MotionEstimator est;
  MotionEstimator nominal;
  double t = 0.0;
  double worst_v = 0.0;
  double worst_a = 0.0;
  double worst_w = 0.0;
  double nominal_a = 0.0;
  for (int k = 0; k < 200; ++k) {
    Pose x;
    x.p = p0 + v0 * t + 0.5 * a * t * t;
    x.Q = rotvec_exp(w * t);
    const Motion mm = est.update(x, t);
    const Motion mn = nominal.update(x, k * 1e-3);
    if (mm.valid) {
      worst_v = std::max(worst_v, (mm.v_m_s - (v0 + a * t)).norm());
      worst_a = std::max(worst_a, (mm.a_m_s2 - a).norm());
      worst_w = std::max(worst_w, (mm.omega_rad_s - w).norm());
      nominal_a = std::max(nominal_a, (mn.a_m_s2 - a).norm());
    }
    t += 1e-3 + jit(rng);
  }
  EXPECT_LT(worst_v, 1e-9);
  EXPECT_LT(worst_a, 1e-5);
  EXPECT_LT(worst_w, 1e-9);
  EXPECT_GT(nominal_a, 1.0);  // the nominal period is visibly wrong
}

TEST(Motion, NonIncreasingTimeRestartsInsteadOfDividingByZero) {
  MotionEstimator est;
  Pose x;
  (void)est.update(x, 1.0);
  (void)est.update(x, 1.001);
  const Motion m = est.update(x, 1.001);
  EXPECT_FALSE(m.valid);
  EXPECT_TRUE(m.v_m_s.allFinite());
}

// Hooke on a 2 m paid-out cable at 1500 N with EA = 150 kN: 2 * (1 + 0.01) = 2.02 m.
TEST(Stretch, HandValueRoundTripAndSlackOrNonFiniteTensionAsZero) {
  const Machine m = shipped_machine();
  Lengths x = Lengths::Constant(2.0);
  Lengths t = Lengths::Constant(1500.0);
  t(1) = -5.0;  // slack
  t(2) = std::numeric_limits<double>::quiet_NaN();
  t(3) = 0.0;
  const Lengths d = stretched_lengths(m.reel, x, t);
  EXPECT_NEAR(d(0), 2.02, 1e-12);
  EXPECT_DOUBLE_EQ(d(1), 2.0);
  EXPECT_DOUBLE_EQ(d(2), 2.0);
  EXPECT_DOUBLE_EQ(d(3), 2.0);
  EXPECT_LT((paid_out_lengths(m.reel, d, t) - x).cwiseAbs().maxCoeff(), 1e-15);
}

// The plant's cable (common/src/plant, T = EA (d - x) / x) is an independent model of the same
// physics: a reel reset with its far end at d under T pays out x, and x stretched under T is d.
TEST(Stretch, AgreesWithThePlantCableModel) {
  const Machine m = shipped_machine();
  cdli::plant::ReelPlantParams pp;
  pp.cable_EA_N = m.reel.cable_EA_N;
  for (const double d : {0.7, 1.9, 3.4}) {
    for (const double tension : {30.0, 640.0, 2000.0}) {
      cdli::plant::ReelPlant reel(pp);
      reel.reset(d, tension);
      const Lengths got =
          stretched_lengths(m.reel, Lengths::Constant(reel.paid_out_m()), Lengths::Constant(reel.tension_N()));
      EXPECT_NEAR(got(0), d, 1e-9) << "d " << d << " T " << tension;
    }
  }
}

// GIVEN a platform held by stretched cables WHEN the DKP takes the paid-out (encoder) lengths it is
// centimetres off; THEN with the stretch correction it is exact again, and homing under tension
// reproduces the geometric lengths.
TEST(Stretch, DkpNeedsTheCorrectionAndHomingUnderTensionIsExact) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  Pose truth = pm.home;
  truth.p += Vec3(0.2, -0.05, 0.1);
  Kinematics k;
  ikp(pm, truth, k);
  Lengths t;
  for (int i = 0; i < kCables; ++i) t(i) = 300.0 + 200.0 * i;  // 300 .. 1700 N
  const Lengths x = paid_out_lengths(m.reel, k.rho_m, t);
  const DkpResult raw = dkp(pm, x, truth);
  const DkpResult fixed = dkp(pm, stretched_lengths(m.reel, x, t), truth);
  const double raw_err = raw.status == DkpStatus::BadInput ? 1.0 : (raw.pose.p - truth.p).norm() + raw.residual_max_m;
  std::printf("[ stretch ] uncorrected: %.2f mm pose error + residual (%s); corrected: %.3g m\n", raw_err * 1e3,
              to_string(raw.status), (fixed.pose.p - truth.p).norm());
  EXPECT_GT(raw_err, 2e-3);
  ASSERT_EQ(fixed.status, DkpStatus::Ok);
  EXPECT_LT((fixed.pose.p - truth.p).norm(), 1e-9);
  EXPECT_LT(rot_err(fixed.pose.Q, truth.Q), 1e-9);

  Kinematics kh;
  ikp(pm, pm.home, kh);
  const Lengths t_home = Lengths::Constant(60.0);
  const Lengths x_home = paid_out_lengths(m.reel, kh.rho_m, t_home);
  Counts at_home;
  for (int i = 0; i < kCables; ++i) at_home(i) = 4000 * i - 123;
  const Calibration cal = home_calibration(pm, m.reel, at_home, t_home);
  const Lengths paid = lengths_from_counts(cal, at_home);
  EXPECT_LT((paid - x_home).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((stretched_lengths(m.reel, paid, t_home) - kh.rho_m).cwiseAbs().maxCoeff(), 1e-12);
}
