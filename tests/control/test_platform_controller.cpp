// SPDX-License-Identifier: Apache-2.0
// PlatformController against independent oracles: the pose and twist of a known trajectory
// from its exact cable lengths (round trip), W tau = h_c with a wrench matrix written from the
// geometry, the tension bounds, the scaling policy on an infeasible wrench, no setpoint step at
// a class switch, counted rejections of non-finite inputs, and no allocation over 10^4 cycles.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "cdli/control/platform_controller.hpp"
#include "common.hpp"
#include "core/tension_control.hpp"

using namespace cdli;
using namespace cdli::control;
using namespace cdli::control::testing;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void expect_in_bounds(const Tensions& tau) {
  for (int i = 0; i < kCables; ++i) {
    EXPECT_GE(tau(i), machine().tension_min_N) << "cable " << i;
    EXPECT_LE(tau(i), machine().tension_max_N) << "cable " << i;
  }
}

// Runs `n` cycles at a fixed pose with the foot's action h_a (sensor = G_PF axes here).
const PlatformOutputs& hold_at(PlatformController& pc, const mech::Pose& pose, const Wrench& h_a, int n, double& t) {
  const mech::PlatformModel& pm = pc.model();
  const PlatformOutputs* o = nullptr;
  for (int k = 0; k < n; ++k) {
    t += 1e-3;
    PlatformInputs in = inputs_at(pm, pose, t, 1e-3);
    in.ft_sensor = h_a;
    o = &pc.step(in);
  }
  return *o;
}

}  // namespace

TEST(PlatformController, RoundTrip_PoseTwistAndAccelerationOfAQuadraticTrajectoryUnderJitteredPeriods) {
  // GIVEN a platform moving on p(t) = p0 + v0 t + a t^2 / 2 and turning at a constant rate, and
  // periods jittered by +-5 %; WHEN the cycle sees only the exact cable lengths at the measured
  // times (IMU off); THEN pose, twist and acceleration are those of the trajectory.
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformControllerConfig cfg;
  cfg.imu_acceleration = false;
  PlatformController pc(machine(), 0, cfg);
  const mech::Vec3 v0(0.3, -0.1, 0.2), a(1.5, 0.5, -2.0), w(0.2, -0.3, 0.1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(0.95e-3, 1.05e-3);
  double t = 0.0;
  double worst_p = 0.0, worst_v = 0.0, worst_w = 0.0, worst_a = 0.0;
  for (int k = 0; k < 60; ++k) {
    const double dt = jitter(rng);
    t += dt;
    mech::Pose pose;
    pose.p = pm.home.p + v0 * t + 0.5 * a * t * t;
    pose.Q = mech::rotvec_exp(w * t) * pm.home.Q;
    PlatformInputs in = inputs_at(pm, pose, t, dt);
    in.imu_valid = false;
    const PlatformOutputs& o = pc.step(in);
    ASSERT_EQ(o.dkp_status, mech::DkpStatus::Ok) << "cycle " << k;
    worst_p = std::max(worst_p, (o.pose.p - pose.p).norm() + mech::rotvec_log(o.pose.Q * pose.Q.transpose()).norm());
    if (k < 3) continue;
    EXPECT_EQ(o.flags & kFlagMotionWarmup, 0U);
    worst_v = std::max(worst_v, (o.twist_G.head<3>() - (v0 + a * t)).norm());
    worst_w = std::max(worst_w, (o.twist_G.tail<3>() - w).norm());
    worst_a = std::max(worst_a, (o.accel_G.head<3>() - a).norm());
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_v, 1e-6);
  EXPECT_LT(worst_w, 1e-6);
  EXPECT_LT(worst_a, 1e-3);
  std::printf("[ figure ] round trip: pose %.2e, v %.2e m/s, w %.2e rad/s, a %.2e m/s2\n", worst_p, worst_v, worst_w,
              worst_a);
}

// GIVEN the same kind of trajectory with an IMU whose samples are the exact motion at its
// mounting point (gyro = omega, specific force = a_imu - g in its axes); WHEN the cycle runs with
// the gyro rate and the velocity fusion on THEN the twist's angular part is the gyro's (exactly:
// the DKP's differenced rotation, noisy on the plate's 0.12 m width, is not used) and the fused
// linear velocity is the trajectory's (the IMU's acceleration and the DKP's velocity agree).
TEST(PlatformController, GyroRateAndFusedVelocity_MatchAnExactTrajectoryWithAnImu) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformControllerConfig cfg;
  ASSERT_TRUE(cfg.gyro_rate);
  PlatformController pc(machine(), 0, cfg);
  const mech::Vec3 v0(0.3, -0.1, 0.2), a(1.5, 0.5, -2.0), w(0.2, -0.3, 0.1);
  const mech::Vec3 g(0.0, 0.0, -mech::kGravity_m_s2);
  double t = 0.0, worst_w = 0.0, worst_v = 0.0;
  for (int k = 0; k < 60; ++k) {
    const double dt = 1e-3;
    t += dt;
    mech::Pose pose;
    pose.p = pm.home.p + v0 * t + 0.5 * a * t * t;
    pose.Q = mech::rotvec_exp(w * t) * pm.home.Q;
    PlatformInputs in = inputs_at(pm, pose, t, dt);
    const mech::Vec3 r = pose.Q * pm.imu_PF;  // F/T origin -> IMU
    const mech::Vec3 a_imu = a + w.cross(w.cross(r));
    const mech::Mat3 R = pose.Q * pm.imu_rot_PF;  // IMU axes -> G_g
    in.imu_valid = true;
    in.imu.t_s = t;
    in.imu.gyro_imu_rad_s = R.transpose() * w;
    in.imu.specific_force_imu_m_s2 = R.transpose() * (a_imu - g);
    const PlatformOutputs& o = pc.step(in);
    ASSERT_EQ(o.dkp_status, mech::DkpStatus::Ok) << "cycle " << k;
    if (k < 5) continue;
    EXPECT_EQ(o.flags & kFlagImuInvalid, 0U);
    worst_w = std::max(worst_w, (o.twist_G.tail<3>() - w).norm());
    worst_v = std::max(worst_v, (o.twist_G.head<3>() - (v0 + a * t)).norm());
  }
  EXPECT_LT(worst_w, 1e-9);
  EXPECT_LT(worst_v, 1e-9);
  std::printf("[ figure ] gyro rate: omega %.2e rad/s, fused v %.2e m/s\n", worst_w, worst_v);
}

TEST(PlatformController, Otd_SetpointsSolveWtauEqualsHcAndStayInTheBounds_IndependentW) {
  // GIVEN random poses near home and random foot actions in free space; THEN every cycle's
  // tensions satisfy W tau = h_c (W written from the geometry) when the OTD says ok, and
  // W tau = h_ref + s (h_c - h_ref) when it scaled, within 1e-6, and the bounds always.
  const mech::PlatformModel& pm = machine().platform[0];
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int cases = quick() ? 30 : 200;
  int ok = 0, scaled = 0;
  double worst = 0.0;
  for (int c = 0; c < cases; ++c) {
    PlatformController pc(machine(), 0);
    mech::Pose pose;
    pose.p = pm.home.p + mech::Vec3(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    pose.Q = mech::rpy_to_matrix(0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng));
    pc.reset(pose);
    Wrench h_a;
    h_a << 100 * u(rng), 100 * u(rng), -300 + 200 * u(rng), 10 * u(rng), 10 * u(rng), 5 * u(rng);
    double t = 0.0;
    for (int k = 0; k < 5; ++k) {
      const PlatformOutputs& o = hold_at(pc, pose, h_a, 1, t);
      expect_in_bounds(o.tau_N);
      if (!o.tau_fresh) continue;
      const Wrench produced = oracle_W_cm(pm, o.pose) * o.tau_N;
      Wrench target = o.h_c_cm_G;
      if (o.otd_status == mech::OtdStatus::Scaled) {
        const Wrench h_ref = pc.weight_hold_cm();
        target = h_ref + o.otd_scale * (o.h_c_cm_G - h_ref);
        ++scaled;
      } else {
        ASSERT_EQ(o.otd_status, mech::OtdStatus::Ok);
        ++ok;
      }
      const double err = (produced - target).cwiseAbs().maxCoeff();
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-6) << "case " << c << " cycle " << k;
    }
  }
  EXPECT_GT(ok, 0);
  std::printf("[ figure ] %d ok, %d scaled cycles; worst |W tau - h| = %.2e\n", ok, scaled, worst);
}

TEST(PlatformController, InfeasibleWrench_IsScaledTowardTheWeightHoldFlaggedAndNeverClipped) {
  // GIVEN a lateral push of 2 kN in free space (beyond what the cables can balance at home);
  // THEN the status is scaled, flagged, 0 <= s < 1, and W tau is exactly the scaled wrench.
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  Wrench h_a;
  h_a << 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0;
  double t = 0.0;
  const PlatformOutputs& o = hold_at(pc, pm.home, h_a, 5, t);
  ASSERT_EQ(o.otd_status, mech::OtdStatus::Scaled);
  EXPECT_NE(o.flags & kFlagOtdScaled, 0U);
  EXPECT_TRUE(o.tau_fresh);
  EXPECT_GE(o.otd_scale, 0.0);
  EXPECT_LT(o.otd_scale, 1.0);
  EXPECT_GT(pc.counters().otd_scaled, 0U);
  const Wrench h_ref = pc.weight_hold_cm();
  const Wrench target = h_ref + o.otd_scale * (o.h_c_cm_G - h_ref);
  EXPECT_LT((oracle_W_cm(pm, o.pose) * o.tau_N - target).cwiseAbs().maxCoeff(), 1e-6);
  expect_in_bounds(o.tau_N);
  // The unscaled wrench is out of reach: a clipped tau would not produce it either.
  EXPECT_GT((oracle_W_cm(pm, o.pose) * o.tau_N - o.h_c_cm_G).norm(), 100.0);
}

TEST(PlatformController, ClassSwitch_NullForceToAdmittanceOnAFloorArrivingAtZeroDepthMakesNoSetpointStepAbove50N) {
  // GIVEN a foot pushing 300 N on a platform at rest, first in free space (null force), then a
  // rigid floor arrives at (almost) zero depth, as a landing foot meets it (admittance in z and
  // the tilts); THEN no cycle changes a setpoint by more than 50 N (issue 7 section 7), across
  // the switch and after it. (A set that arrives already 1 mm deep renders K b = 400 N at once:
  // that is the floor's reaction, not the switch.)
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  Wrench h_a;
  h_a << 0.0, 0.0, -300.0, 0.0, 0.0, 0.0;
  double t = 0.0;
  Tensions prev = hold_at(pc, pm.home, h_a, 10, t).tau_N;
  double worst = 0.0;
  bool switched = false;
  for (int k = 0; k < 300; ++k) {
    t += 1e-3;
    PlatformInputs in = inputs_at(pm, pm.home, t, 1e-3);
    in.ft_sensor = h_a;
    haptics::ContactSet s = floor_set(0, static_cast<std::uint32_t>(k), t, 1e-5);
    if (k >= 50 && k % 10 == 0) in.contact_set = &s;
    const PlatformOutputs& o = pc.step(in);
    if (o.classes[2] == haptics::ControlClass::kAdmittance) switched = true;
    worst = std::max(worst, (o.tau_N - prev).cwiseAbs().maxCoeff());
    prev = o.tau_N;
    expect_in_bounds(o.tau_N);
  }
  EXPECT_TRUE(switched);
  EXPECT_LE(worst, 50.0);
  std::printf("[ figure ] largest setpoint step over the class switch: %.2f N\n", worst);
}

TEST(PlatformController, NaNInTheFtReading_IsACountedRejectionAndTheLastGoodWrenchIsRendered) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  Wrench h_a;
  h_a << 10.0, -5.0, -200.0, 1.0, 2.0, 0.5;
  double t = 0.0;
  (void)hold_at(pc, pm.home, h_a, 5, t);
  Wrench bad = h_a;
  bad(2) = kNaN;
  const PlatformOutputs& o = hold_at(pc, pm.home, bad, 5, t);
  EXPECT_EQ(pc.counters().ft_rejected, 5U);
  EXPECT_NE(o.flags & kFlagFtRejected, 0U);
  EXPECT_TRUE(o.h_a_PF.isApprox(h_a));
  EXPECT_TRUE(o.tau_N.allFinite());
  EXPECT_TRUE(o.h_c_cm_G.allFinite());
  expect_in_bounds(o.tau_N);
}

TEST(PlatformController, FtSpikeBeyondTheLimit_IsNotRenderedAndFlagged) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  Wrench h_a;
  h_a << 0.0, 0.0, -200.0, 0.0, 0.0, 0.0;
  double t = 0.0;
  (void)hold_at(pc, pm.home, h_a, 5, t);
  Wrench spike = h_a;
  spike(2) = -2600.0;
  const PlatformOutputs& o = hold_at(pc, pm.home, spike, 1, t);
  EXPECT_NE(o.flags & kFlagFtOverLimit, 0U);
  EXPECT_EQ(pc.counters().ft_over_limit, 1U);
  EXPECT_TRUE(o.h_a_PF.isApprox(h_a));
}

TEST(PlatformController, NaNOrBadCountInAContactSet_IsACountedRejectionAndTheOutputStaysSafe) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  double t = 0.0;
  (void)hold_at(pc, pm.home, Wrench::Zero(), 5, t);
  haptics::ContactSet nan_set = floor_set(0, 1, t, 0.001);
  nan_set.points[2].penetration_m = kNaN;
  haptics::ContactSet many = floor_set(0, 2, t, 0.001);
  many.count = 9;
  haptics::ContactSet bad_normal = floor_set(0, 3, t, 0.001);
  bad_normal.points[0].n_PF = haptics::Vec3(0.0, 0.0, 2.0);
  for (const haptics::ContactSet* s : {&nan_set, &many, &bad_normal}) {
    t += 1e-3;
    PlatformInputs in = inputs_at(pm, pm.home, t, 1e-3);
    in.contact_set = s;
    const PlatformOutputs& o = pc.step(in);
    EXPECT_NE(o.flags & kFlagContactRejected, 0U);
    EXPECT_EQ(o.contact_case, 0);  // the rejected set was not used
    EXPECT_TRUE(o.tau_N.allFinite());
    expect_in_bounds(o.tau_N);
  }
  EXPECT_EQ(pc.counters().contact_rejected, 3U);
}

TEST(PlatformController, DkpFailureOrBranchJump_HoldsTheLastGoodPoseAndFlags) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  double t = 0.0;
  const mech::Pose good = hold_at(pc, pm.home, Wrench::Zero(), 5, t).pose;
  // A NaN length: bad input.
  t += 1e-3;
  PlatformInputs in = inputs_at(pm, pm.home, t, 1e-3);
  in.reels[3].length_m = kNaN;
  const PlatformOutputs& o1 = pc.step(in);
  EXPECT_NE(o1.flags & kFlagDkpFailed, 0U);
  EXPECT_TRUE(o1.pose.p.isApprox(good.p));
  EXPECT_TRUE(o1.tau_N.allFinite());
  // Lengths of a pose 0.2 m away: converges too far from the warm start for one period.
  mech::Pose far = pm.home;
  far.p.x() += 0.2;
  t += 1e-3;
  const PlatformOutputs& o2 = pc.step(inputs_at(pm, far, t, 1e-3));
  EXPECT_NE(o2.flags & (kFlagDkpBranchJump | kFlagDkpFailed), 0U);
  EXPECT_TRUE(o2.pose.p.isApprox(good.p));
  EXPECT_EQ(pc.counters().dkp_fail_run, 2U);
  // Good lengths again: accepted at once.
  const PlatformOutputs& o3 = hold_at(pc, pm.home, Wrench::Zero(), 1, t);
  EXPECT_EQ(o3.dkp_status, mech::DkpStatus::Ok);
  EXPECT_EQ(pc.counters().dkp_fail_run, 0U);
}

TEST(PlatformController, SoftWallPushesBackNearTheWorkspaceEdgeAndOutsideIsFlagged) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  mech::Pose near = pm.home;
  near.p.z() = pm.ws.lo.z() + 0.02;  // 3 cm into the 5 cm wall
  pc.reset(near);
  double t = 0.0;
  const PlatformOutputs& o = hold_at(pc, near, Wrench::Zero(), 5, t);
  EXPECT_NE(o.flags & kFlagSoftWall, 0U);
  EXPECT_EQ(o.flags & kFlagOutOfWorkspace, 0U);
  EXPECT_NEAR(o.h_o_cm_G.z(), 2.0e4 * 0.03, 2.0e4 * 0.03 * 0.1);  // hand: k * depth, pushing up
  mech::Pose out = near;
  out.p.z() = pm.ws.lo.z() - 0.002;
  const PlatformOutputs& o2 = hold_at(pc, out, Wrench::Zero(), 1, t);
  EXPECT_NE(o2.flags & kFlagOutOfWorkspace, 0U);
}

TEST(PlatformController, TiltEndStop_CancelsTheOutwardMomentInsideTheWallAndLetsGoWhenItTurnsInward) {
  // GIVEN a platform pitched 13 deg (inside the tilt wall, which starts 0.05 rad inside 15 deg)
  // and a foot turning it outward with 40 N m; WHEN the end stop has ramped in; THEN the moment
  // left on the platform (cables plus foot, about the centre of mass) is the wall's spring alone,
  // by hand -300 N m/rad x depth, pointing inward. A reference controller with the stop disabled
  // (the hybrid law does not see the limits, so both see the same law) still turns outward.
  // WHEN the foot turns inward; THEN the stop lets go and both controllers agree again.
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformControllerConfig on;
  on.park_until_loaded = false;  // a pure moment loads no force: the haptic law from the start
  PlatformController pc(machine(), 0, on);
  PlatformControllerConfig off = on;
  off.limits.wall_stop_rate_per_s = 0.0;
  PlatformController ref(machine(), 0, off);
  const LimitsConfig& L = PlatformControllerConfig{}.limits;
  const double pitch = 13.0 * M_PI / 180.0;
  mech::Pose pose = pm.home;
  pose.Q = mech::rotvec_exp(mech::Vec3(0.0, pitch, 0.0)) * pm.home.Q;
  const double depth = mech::rotvec_log(pose.Q).y() - (pm.ws_tilt_rad - L.wall_width_rad);
  ASSERT_GT(depth, 0.0);
  pc.reset(pose);
  ref.reset(pose);
  Wrench push;
  push << 0.0, 0.0, 0.0, 0.0, 40.0, 0.0;  // a pure moment: the same about every point
  double t = 0.0, t_ref = 0.0;
  const double first = hold_at(pc, pose, push, 1, t).h_o_cm_G(4) + 40.0;
  (void)hold_at(ref, pose, push, 1, t_ref);
  const PlatformOutputs& o = hold_at(pc, pose, push, 19, t);
  const PlatformOutputs& r = hold_at(ref, pose, push, 19, t_ref);
  EXPECT_NE(o.flags & kFlagSoftWall, 0U);
  EXPECT_EQ(o.flags & kFlagOutOfWorkspace, 0U);
  EXPECT_NEAR(o.h_o_cm_G(4) + 40.0, -L.wall_stiffness_Nm_rad * depth, 1e-6);
  EXPECT_GT(r.h_o_cm_G(4) + 40.0, 0.0) << "without the stop the platform turns outward";
  EXPECT_GT(first, o.h_o_cm_G(4) + 40.0) << "the stop ramps in, it does not step";
  for (int i = 0; i < 6; ++i) {
    if (i != 4) {
      EXPECT_NEAR(o.h_o_cm_G(i), r.h_o_cm_G(i), 1e-9) << "axis " << i;
    }
  }
  Wrench back;
  back << 0.0, 0.0, 0.0, 0.0, -20.0, 0.0;
  const PlatformOutputs& o2 = hold_at(pc, pose, back, 10, t);
  const PlatformOutputs& r2 = hold_at(ref, pose, back, 10, t_ref);
  EXPECT_NEAR(o2.h_o_cm_G(4), r2.h_o_cm_G(4), 1e-9);
}

TEST(PlatformController, TiltEndStop_EngagesBeforeTheWallOnAFastTurnNotOnASlowOne) {
  // GIVEN a platform turning in pitch toward the limit, still 0.7 deg short of the wall; WHEN it
  // turns at 4 rad/s (the live walk's toe-off) the stop engages (it looks 15 ms ahead: 3.4 deg);
  // at 0.2 rad/s it does not.
  const mech::PlatformModel& pm = machine().platform[0];
  const LimitsConfig& L = PlatformControllerConfig{}.limits;
  const double end_rad = pm.ws_tilt_rad - L.wall_width_rad - 0.7 * M_PI / 180.0;
  Wrench push;
  push << 0.0, 0.0, 0.0, 0.0, 10.0, 0.0;
  PlatformControllerConfig cfg;
  cfg.park_until_loaded = false;
  for (const double rate : {4.0, 0.2}) {
    PlatformController pc(machine(), 0, cfg);
    const int n = 20;
    double t = 0.0;
    std::uint32_t flags = 0;
    for (int k = 0; k <= n; ++k) {
      mech::Pose pose = pm.home;
      pose.Q = mech::rotvec_exp(mech::Vec3(0.0, end_rad - rate * 1e-3 * (n - k), 0.0)) * pm.home.Q;
      if (k == 0) pc.reset(pose);
      t += 1e-3;
      PlatformInputs in = inputs_at(pm, pose, t, 1e-3);
      in.ft_sensor = push;
      in.imu_valid = false;  // the twist from the poses alone
      flags = pc.step(in).flags;
    }
    if (rate > 1.0) {
      EXPECT_NE(flags & kFlagSoftWall, 0U) << rate << " rad/s";
    } else {
      EXPECT_EQ(flags & kFlagSoftWall, 0U) << rate << " rad/s";
    }
  }
}

TEST(PlatformController, Parked_HoldsTheResetPoseUntilAFootFirstLoadsItThenNeverAgain) {
  // GIVEN a platform reset at home with nothing on it; WHEN it sits 2 mm and 0.01 rad off the
  // home pose; THEN the output is the hold's PD toward home, by hand kp x error (still platform,
  // moments at the F/T origin moved to the centre of mass by the helper). WHEN a foot loads it
  // with 30 N; THEN it is no longer parked, and stays so when the load goes (the swing).
  const mech::PlatformModel& pm = machine().platform[0];
  const PlatformControllerConfig cfg;
  PlatformController pc(machine(), 0);
  pc.reset(pm.home);
  mech::Pose off = pm.home;
  off.p.x() += 0.002;
  off.Q = mech::rotvec_exp(mech::Vec3(0.01, 0.0, 0.0)) * pm.home.Q;
  double t = 0.0;
  const PlatformOutputs& o = hold_at(pc, off, Wrench::Zero(), 5, t);
  EXPECT_TRUE(pc.parked());
  EXPECT_NE(o.flags & kFlagParked, 0U);
  Wrench pd_ft;
  pd_ft.head<3>() = cfg.hold_kp_N_m * (pm.home.p - off.p);
  pd_ft.tail<3>() = cfg.hold_kp_Nm_rad * mech::rotvec_log(pm.home.Q * off.Q.transpose());
  const Wrench pd_cm = haptics::wrench_ft_to_cm(pd_ft, off.Q, pm.com_PF);
  EXPECT_NEAR(o.h_o_cm_G.x(), -60.0, 1e-6);  // 3e4 N/m x 2 mm, back toward home
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(o.h_o_cm_G(i), pd_cm(i), 1e-6) << "axis " << i;
  Wrench load;
  load << 0.0, 0.0, -30.0, 0.0, 0.0, 0.0;
  const PlatformOutputs& o2 = hold_at(pc, off, load, 1, t);
  EXPECT_FALSE(pc.parked());
  EXPECT_EQ(o2.flags & kFlagParked, 0U);
  const PlatformOutputs& o3 = hold_at(pc, off, Wrench::Zero(), 5, t);
  EXPECT_FALSE(pc.parked());
  EXPECT_EQ(o3.flags & kFlagParked, 0U);
  pc.reset(pm.home);
  EXPECT_TRUE(pc.parked()) << "a reset parks it again";
}

TEST(PlatformController, SafetyHold_BlendsInWithoutAStepAndHoldsAgainstTheFoot) {
  // GIVEN a free foot pushing 200 N down; WHEN the safety hold engages; THEN h_o moves to the
  // PD-plus-feed-forward law without a jump: its z force approaches +200 N (the cables carry
  // the push) at a static pose, with steps bounded by the 20 ms blend.
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformController pc(machine(), 0);
  Wrench h_a;
  h_a << 0.0, 0.0, -200.0, 0.0, 0.0, 0.0;
  double t = 0.0;
  Wrench prev = hold_at(pc, pm.home, h_a, 20, t).h_o_cm_G;
  const double start_z = prev.z();  // the free-space law against the push: -(kp_free + k_h) 200 N
  pc.set_hold(true);
  double worst = 0.0;
  for (int k = 0; k < 40; ++k) {
    const PlatformOutputs& o = hold_at(pc, pm.home, h_a, 1, t);
    EXPECT_NE(o.flags & kFlagHolding, 0U);
    worst = std::max(worst, (o.h_o_cm_G - prev).cwiseAbs().maxCoeff());
    prev = o.h_o_cm_G;
  }
  EXPECT_NEAR(prev.z(), 200.0, 1e-6);
  // A 20-cycle linear blend moves 5 % of the way per cycle; 1 % more for the PD's own change.
  EXPECT_LT(worst, 0.06 * std::abs(prev.z() - start_z));
}

TEST(PlatformController, TenThousandCyclesAllocateNothing) {
  const mech::PlatformModel& pm = machine().platform[1];
  PlatformController pc(machine(), 1);
  const int n = quick() ? 2000 : 10000;
  haptics::ContactSet s = floor_set(1, 0, 0.0, 0.001);
  double t = 0.0;
  g_counting = true;
  for (int k = 0; k < n; ++k) {
    t += 1e-3;
    mech::Pose pose = pm.home;
    pose.p.z() += 0.01 * std::sin(1e-3 * k);
    PlatformInputs in = inputs_at(pm, pose, t, 1e-3);
    in.ft_sensor << 30.0 * std::sin(0.01 * k), 0.0, -400.0 - 200.0 * std::sin(0.003 * k), 0.0, 0.0, 0.0;
    s.seq = static_cast<std::uint32_t>(k);
    s.stamp_ns = static_cast<std::int64_t>(t * 1e9);
    if (k % 10 == 0 && k < 3 * n / 4) in.contact_set = &s;  // then the VEM falls silent
    if (k == n / 2) in.ft_sensor(0) = kNaN;
    (void)pc.step(in);
  }
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(pc.counters().cycles, static_cast<std::uint64_t>(n));
}

// GIVEN a platform moving at 0.5 m/s WHEN every reel's status goes stale for 10 cycles (their
// lengths frozen, the platform moving on: a stall of all the board processes) and then fresh
// lengths arrive THEN no cycle reports the 5 mm of the gap as one period's motion (5 m/s): the
// blind cycles and the warm-up after them give no twist, and once warm it is the motion's again.
TEST(PlatformController, AllReelsStaleThenFresh_GivesNoVelocitySpikeAcrossTheGap) {
  const mech::PlatformModel& pm = machine().platform[0];
  PlatformControllerConfig cfg;
  cfg.imu_acceleration = false;
  PlatformController pc(machine(), 0, cfg);
  const mech::Vec3 v(0.5, 0.0, 0.0);
  double t = 0.0;
  PlatformInputs frozen;
  double worst = 0.0;
  bool warm_again = false;
  for (int k = 0; k < 40; ++k) {
    t += 1e-3;
    mech::Pose pose = pm.home;
    pose.p += v * t;
    PlatformInputs in = inputs_at(pm, pose, t, 1e-3);
    in.imu_valid = false;
    if (k == 10) frozen = in;
    if (k >= 10 && k < 20) {
      // The statuses of cycle 10, aging.
      in.reels = frozen.reels;
      for (ReelInput& r : in.reels) r.valid = false;
    }
    const PlatformOutputs& o = pc.step(in);
    const double speed = o.twist_G.head<3>().norm();
    if (k >= 10) worst = std::max(worst, speed);
    if (k >= 25) {
      EXPECT_EQ(o.flags & kFlagMotionWarmup, 0U) << "cycle " << k;
      EXPECT_NEAR(speed, 0.5, 1e-6) << "cycle " << k;
      warm_again = true;
    }
  }
  EXPECT_TRUE(warm_again);
  EXPECT_LT(worst, 0.5 + 1e-6);  // never the gap's 5 mm in 1 ms
}

// GIVEN the shipped gains WHEN matched to the MCU's reels (the reference) or faster ones THEN
// nothing changes; WHEN matched to the Linux boards' 1 kHz reels (324 rad/s) THEN the rotational
// admittance's crossover scales with theirs (kp r^2, kd r, ki r^3: by hand) and nothing else;
// a bandwidth that is not a positive number changes nothing.
TEST(MatchReelBandwidth, TheRotationalAdmittanceScalesWithTheReelsCrossoverAndTheOtdMarginWidensNothingElse) {
  const PlatformControllerConfig ref{};
  PlatformControllerConfig same = ref;
  match_reel_bandwidth(same, kReferenceReelBandwidth_rad_s);
  match_reel_bandwidth(same, 2.0 * kReferenceReelBandwidth_rad_s);
  match_reel_bandwidth(same, std::numeric_limits<double>::quiet_NaN());
  match_reel_bandwidth(same, 0.0);
  EXPECT_EQ(same.haptics.gains.kp_pos, ref.haptics.gains.kp_pos);
  EXPECT_EQ(same.haptics.gains.kd_pos, ref.haptics.gains.kd_pos);
  EXPECT_EQ(same.haptics.gains.ki_pos, ref.haptics.gains.ki_pos);
  EXPECT_EQ(same.otd_margin_N, ref.otd_margin_N);
  PlatformControllerConfig slow = ref;
  const double bw = 324.1;
  const double r = bw / (2.0 * 3.141592653589793 * 70.0);
  match_reel_bandwidth(slow, bw);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(slow.haptics.gains.kp_pos(i), ref.haptics.gains.kp_pos(i));
    EXPECT_DOUBLE_EQ(slow.haptics.gains.kd_pos(i), ref.haptics.gains.kd_pos(i));
    EXPECT_DOUBLE_EQ(slow.haptics.gains.ki_pos(i), ref.haptics.gains.ki_pos(i));
    EXPECT_NEAR(slow.haptics.gains.kp_pos(3 + i), ref.haptics.gains.kp_pos(3 + i) * r * r, 1e-9);
    EXPECT_NEAR(slow.haptics.gains.kd_pos(3 + i), ref.haptics.gains.kd_pos(3 + i) * r, 1e-12);
    EXPECT_NEAR(slow.haptics.gains.ki_pos(3 + i), ref.haptics.gains.ki_pos(3 + i) * r * r * r, 1e-9);
  }
  // The crossover sqrt(kp / I) on any inertia scales by r.
  EXPECT_NEAR(std::sqrt(slow.haptics.gains.kp_pos(4) / ref.haptics.gains.kp_pos(4)), r, 1e-12);
  EXPECT_EQ(slow.hold_kd_Nm_s_rad, ref.hold_kd_Nm_s_rad);  // the hold is not the admittance
  // The OTD's margin: doubled at the 1 kHz reels' bandwidth (the firmware's own figure), halfway
  // between at the midpoint, and no more than doubled on slower reels.
  EXPECT_NEAR(fw::tension_bandwidth_rad_s(1000.0F), kMarginDoubledBandwidth_rad_s, 1.0);
  EXPECT_NEAR(slow.otd_margin_N, 2.0 * ref.otd_margin_N, 0.2);
  PlatformControllerConfig mid = ref;
  match_reel_bandwidth(mid, 0.5 * (kReferenceReelBandwidth_rad_s + kMarginDoubledBandwidth_rad_s));
  EXPECT_NEAR(mid.otd_margin_N, 1.5 * ref.otd_margin_N, 1e-9);
  PlatformControllerConfig slower = ref;
  match_reel_bandwidth(slower, 100.0);
  EXPECT_DOUBLE_EQ(slower.otd_margin_N, 2.0 * ref.otd_margin_N);
}
