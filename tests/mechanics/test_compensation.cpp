// SPDX-License-Identifier: Apache-2.0
// Compensation (1)-(2) against finite differences of a simulated rigid-body trajectory: the
// cable wrench that moves a free platform along it must be m a_cm - m g (centre of mass by
// differencing its position) and dL/dt (angular momentum about the centre of mass by
// differencing L = Q I Q^T omega).
#include <gtest/gtest.h>

#include <cmath>

#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "oracles.hpp"

using namespace cdli::mech;
using cdli::mech::testing::shipped_machine;

namespace {

struct Traj {
  Vec3 p(double t) const { return Vec3(0.3 * std::sin(2 * t), 0.1 * std::cos(3 * t), 0.7 + 0.2 * std::sin(5 * t)); }
  Vec3 rotvec(double t) const {
    return Vec3(0.2 * std::sin(3 * t), 0.25 * std::sin(2 * t + 1), 0.15 * std::cos(4 * t));
  }
  Mat3 Q(double t) const { return rotvec_exp(rotvec(t)); }
  // omega from the rotation's derivative, by a fine central difference (exact enough here).
  Vec3 omega(double t) const {
    const double h = 1e-6;
    return rotvec_log(Q(t + h) * Q(t - h).transpose()) / (2 * h);
  }
};

}  // namespace

TEST(Compensation, InertiaWrenchMatchesFiniteDifferencesOfTrajectory) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  const Traj tr;
  const double h = 1e-4;
  for (double t = 0.1; t < 2.0; t += 0.137) {
    auto com = [&](double s) { return Vec3(tr.p(s) + tr.Q(s) * pm.com_PF); };
    const Vec3 a_cm_fd = (com(t + h) - 2 * com(t) + com(t - h)) / (h * h);
    auto L = [&](double s) { return Vec3(tr.Q(s) * pm.inertia_cm_PF * tr.Q(s).transpose() * tr.omega(s)); };
    const Vec3 dL_fd = (L(t + h) - L(t - h)) / (2 * h);
    const Vec3 w = tr.omega(t);
    const Vec3 wdot = (tr.omega(t + h) - tr.omega(t - h)) / (2 * h);
    // a_cm by (1) from the acceleration of the F/T origin.
    const Vec3 a_ft = (tr.p(t + h) - 2 * tr.p(t) + tr.p(t - h)) / (h * h);
    const Vec3 a_cm = point_acceleration(a_ft, w, wdot, tr.Q(t), pm.com_PF);
    EXPECT_LT((a_cm - a_cm_fd).norm(), 1e-4 * (1 + a_cm_fd.norm())) << "t = " << t;
    const Wrench hi = inertia_wrench_cm(pm, tr.Q(t), a_cm, w, wdot);
    const Wrench hw = weight_wrench_cm(pm);
    const Wrench cables = compensation_cm(hw, hi);
    Wrench expected;
    expected.head<3>() = pm.mass_kg * (a_cm_fd - Vec3(0, 0, -kGravity_m_s2));
    expected.tail<3>() = dL_fd;  // gravity has no moment about the centre of mass
    EXPECT_LT((cables - expected).cwiseAbs().maxCoeff(), 1e-4 * (1 + expected.cwiseAbs().maxCoeff())) << "t = " << t;
  }
}

TEST(Compensation, WeightWrenchAboutTheFtOriginIsEquation2AsPrinted) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  const Mat3 Q = rpy_to_matrix(0.2, -0.1, 0.3);
  const Wrench ft = weight_wrench_ft(pm, Q);
  // Moving the centre-of-mass form to the F/T origin gives the same wrench.
  const Wrench moved = shift_wrench(weight_wrench_cm(pm), Q * pm.com_PF, Vec3::Zero());
  EXPECT_LT((ft - moved).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(ft(2), -pm.mass_kg * kGravity_m_s2, 1e-12);
}

TEST(Compensation, ImuEstimateOfCentreOfMassAccelerationOnTrajectory) {
  // Simulated IMU at imu_PF: reads R^T (a_imu - g) and R^T omega; the estimator must recover
  // a_cm of the trajectory (finite differences) using the measured sample times.
  const Machine m = shipped_machine();
  PlatformModel pm = m.platform[0];
  pm.imu_rot_PF = rpy_to_matrix(0.0, 0.0, M_PI / 2);  // mounted turned, to exercise the axes
  const Traj tr;
  ImuEstimator est;
  const double h = 1e-4;
  double t = 0.2;
  double worst = 0.0;
  for (int k = 0; k < 300; ++k) {
    auto point = [&](double s, const Vec3& r) { return Vec3(tr.p(s) + tr.Q(s) * r); };
    const Vec3 a_imu = (point(t + h, pm.imu_PF) - 2 * point(t, pm.imu_PF) + point(t - h, pm.imu_PF)) / (h * h);
    const Mat3 R = tr.Q(t) * pm.imu_rot_PF;
    ImuSample s;
    s.specific_force_imu_m_s2 = R.transpose() * (a_imu - Vec3(0, 0, -kGravity_m_s2));
    s.gyro_imu_rad_s = R.transpose() * tr.omega(t);
    s.t_s = t;
    const CmMotion cm = est.update(pm, tr.Q(t), s);
    const Vec3 a_cm_fd = (point(t + h, pm.com_PF) - 2 * point(t, pm.com_PF) + point(t - h, pm.com_PF)) / (h * h);
    if (cm.valid) worst = std::max(worst, (cm.a_cm_m_s2 - a_cm_fd).norm());
    t += 1e-3 * (1.0 + 0.04 * std::sin(k));  // jittered period
  }
  // omega_dot is a backward difference over 1 ms: first order, so a few mm/s^2 here.
  EXPECT_LT(worst, 0.05);
}

TEST(Compensation, ImuEstimate_TheSameSampleAgainWithANoisyOrientationKeepsItsDerivative) {
  // GIVEN a platform turning at a steady omega_dot, sampled every 1 ms
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  ImuEstimator est;
  const Vec3 alpha_imu(2.0, -1.0, 0.5);  // rad/s^2, IMU axes
  const Mat3 Q = rpy_to_matrix(0.01, -0.02, 0.0);
  CmMotion last;
  double t = 0.0;
  for (int k = 0; k < 3; ++k) {
    ImuSample s;
    s.specific_force_imu_m_s2 = Vec3(0.0, 0.0, kGravity_m_s2);
    s.gyro_imu_rad_s = alpha_imu * t;
    s.t_s = t;
    last = est.update(pm, Q, s);
    t += 1e-3;
  }
  ASSERT_TRUE(last.valid);
  const Vec3 oracle = Q * pm.imu_rot_PF * alpha_imu;
  EXPECT_LT((last.omega_dot_rad_s2 - oracle).norm(), 1e-9);
  // WHEN the same sample comes again (no new one this cycle) with the DKP's orientation moved by
  // 1e-6 rad, at its own time and at its time plus one rounding error (what the old cycle-time
  // arithmetic produced)
  ImuSample again;
  again.specific_force_imu_m_s2 = Vec3(0.0, 0.0, kGravity_m_s2);
  again.gyro_imu_rad_s = alpha_imu * (t - 1e-3);
  again.t_s = t - 1e-3;
  const Mat3 Q_noisy = rpy_to_matrix(0.01 + 1e-6, -0.02, 1e-6);
  const CmMotion same = est.update(pm, Q_noisy, again);
  again.t_s = std::nextafter(again.t_s, 1.0);
  const CmMotion later = est.update(pm, Q_noisy, again);
  // THEN the first keeps the derivative; the second differentiates the sample against itself in
  // the IMU's axes, which is zero, not the 1e5 rad/s^2 of a difference of two orientations.
  ASSERT_TRUE(same.valid);
  EXPECT_LT((same.omega_dot_rad_s2 - oracle).norm(), 1e-4);
  ASSERT_TRUE(later.valid);
  EXPECT_LT(later.omega_dot_rad_s2.norm(), 1e-9);
  EXPECT_LT((later.a_cm_m_s2 - same.a_cm_m_s2).norm(), 0.1);
}

TEST(Compensation, ImuEstimate_AnEarlierSampleTimeStartsAgainWithoutADerivative) {
  const Machine m = shipped_machine();
  const PlatformModel& pm = m.platform[0];
  ImuEstimator est;
  ImuSample s;
  s.specific_force_imu_m_s2 = Vec3(0.0, 0.0, kGravity_m_s2);
  s.t_s = 1.0;
  (void)est.update(pm, Mat3::Identity(), s);
  s.t_s = 1.001;
  s.gyro_imu_rad_s = Vec3(0.001, 0.0, 0.0);
  EXPECT_TRUE(est.update(pm, Mat3::Identity(), s).valid);
  s.t_s = 0.5;  // the clock went back
  s.gyro_imu_rad_s = Vec3(3.0, 0.0, 0.0);
  const CmMotion r = est.update(pm, Mat3::Identity(), s);
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.omega_dot_rad_s2.norm(), 0.0);
}
