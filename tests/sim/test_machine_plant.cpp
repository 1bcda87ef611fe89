// SPDX-License-Identifier: Apache-2.0
// The 6-DOF plant against independent oracles: static equilibrium with the tensions the
// mechanics' OTD computes (a different code path: the wrench matrix), energy conservation of a
// free, lossless platform, the cable wrench against the wrench matrix W, and the sensors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "cdli/sim/machine_plant.hpp"

using namespace cdli;
using namespace cdli::sim;

namespace {

mech::Machine machine() {
  mech::Machine m;
  const std::string err = mech::load_machine_file(mech::default_config_path(), m);
  EXPECT_EQ(err, "");
  return m;
}

// The static current that holds `tension_N` on a reel (the plant's own static relation).
double holding_current_A(const mech::Machine& m, double tension_N) {
  return tension_N * m.reel.drum_radius_m / (0.9 * m.reel.gear_ratio * m.reel.gear_efficiency);
}

}  // namespace

TEST(MachinePlant, CableWrenchEqualsTheWrenchMatrixTimesTheTensions) {
  const mech::Machine m = machine();
  PlantOptions opt;
  opt.sensor_noise = false;
  MachinePlant plant(m, opt);
  const mech::Pose home = m.platform[0].home;
  plant.reset(0, home, 250.0);
  mech::Kinematics kin;
  mech::ikp(m.platform[0], home, kin);
  mech::Tensions tau;
  for (int j = 0; j < mech::kCables; ++j) tau(j) = plant.tension_N(0, j);
  const mech::Wrench expect = kin.W_cm * tau;
  const mech::Wrench got = plant.cable_wrench_cm(0);
  EXPECT_LT((got - expect).norm(), 1e-6 * expect.norm() + 1e-9);
  for (int j = 0; j < mech::kCables; ++j) EXPECT_NEAR(plant.cable_length_m(0, j), kin.rho_m(j), 1e-12);
}

TEST(MachinePlant, HoldsThePlatformStillUnderOtdTensionsAgainstGravity) {
  // GIVEN the OTD's tensions for the platform weight at home, held by the reels' currents
  const mech::Machine m = machine();
  PlantOptions opt;
  opt.sensor_noise = false;
  MachinePlant plant(m, opt);
  for (int k = 0; k < 2; ++k) {
    const auto& pm = m.platform[static_cast<std::size_t>(k)];
    mech::Kinematics kin;
    mech::ikp(pm, pm.home, kin);
    mech::OtdProblem prob;
    prob.W = kin.W_cm;
    prob.h.setZero();
    prob.h(2) = pm.mass_kg * mech::kGravity_m_s2;  // the cables carry the weight
    prob.tau_min.setConstant(m.tension_min_N + 70.0);
    prob.tau_max.setConstant(m.tension_max_N);
    const mech::OtdResult r = mech::solve_otd(prob);
    ASSERT_EQ(r.status, mech::OtdStatus::Ok);
    plant.reset(k, pm.home, 0.0);
    for (int j = 0; j < mech::kCables; ++j) {
      plant.reel(k, j).reset(plant.cable_length_m(k, j), r.tau(j));
      plant.set_current_A(k, j, holding_current_A(m, r.tau(j)));
    }
  }
  // WHEN 0.5 s pass
  for (int i = 0; i < 5000; ++i) plant.step();
  // THEN it has not moved more than a fraction of a millimetre (stick-slip friction and the
  // current loop only)
  for (int k = 0; k < 2; ++k) {
    const auto& pm = m.platform[static_cast<std::size_t>(k)];
    EXPECT_LT((plant.state(k).p - pm.home.p).norm(), 5e-4) << "platform " << k;
    EXPECT_LT(mech::rotvec_log(plant.state(k).Q * pm.home.Q.transpose()).norm(), 2e-3);
  }
}

TEST(MachinePlant, FreeLosslessPlatformConservesEnergy) {
  // GIVEN no gravity, frictionless reels, undamped cables, no current: a free platform on its
  // springs, given a push
  const mech::Machine m = machine();
  PlantOptions opt;
  opt.gravity = false;
  opt.reel_friction = false;
  opt.cable_damping = false;
  opt.sensor_noise = false;
  MachinePlant plant(m, opt);
  plant.reset(0, m.platform[0].home, 200.0);
  for (int j = 0; j < mech::kCables; ++j) plant.set_current_A(0, j, holding_current_A(m, 200.0));
  mech::Wrench push = mech::Wrench::Zero();
  push << 150.0, -80.0, 200.0, 5.0, -3.0, 2.0;
  plant.set_foot_wrench(0, push);
  for (int i = 0; i < 20; ++i) plant.step();  // 2 ms of push
  plant.set_foot_wrench(0, mech::Wrench::Zero());
  for (int j = 0; j < mech::kCables; ++j) plant.set_current_A(0, j, 0.0);
  for (int i = 0; i < 200; ++i) plant.step();  // the current loop settles to zero
  const double e0 = plant.energy_J(0);
  double lo = e0, hi = e0;
  // WHEN it swings for 1 s
  for (int i = 0; i < 10000; ++i) {
    plant.step();
    lo = std::min(lo, plant.energy_J(0));
    hi = std::max(hi, plant.energy_J(0));
  }
  // THEN its energy stays within 0.5 % (symplectic: bounded oscillation, no drift)
  std::printf("[ figure   ] free platform energy %.4f J, relative range over 1 s at 10 kHz: %.2e\n", e0,
              (hi - lo) / e0);
  EXPECT_GT(e0, 0.1);
  EXPECT_LT((hi - lo) / e0, 5e-3) << "E0 " << e0 << " J, range " << lo << " .. " << hi;
  EXPECT_GT(plant.state(0).v_cm.norm() + plant.state(0).w.norm(), 1e-4) << "it does move";
  // The orientation stays a rotation (the per-step re-orthonormalisation).
  const mech::Mat3& Q = plant.state(0).Q;
  EXPECT_LT((Q.transpose() * Q - mech::Mat3::Identity()).norm(), 1e-12);
  EXPECT_NEAR(Q.determinant(), 1.0, 1e-12);
}

TEST(MachinePlant, FtSensorReadsTheFootWrenchInItsAxesWithTheStatedNoise) {
  const mech::Machine m = machine();
  PlantOptions opt;
  MachinePlant plant(m, opt);
  mech::Wrench foot = mech::Wrench::Zero();
  foot << 10.0, -20.0, -700.0, 3.0, 4.0, 1.0;
  plant.set_foot_wrench(0, foot);
  const mech::Mat3 R = (plant.state(0).Q * m.platform[0].ft_rot_PF).transpose();
  double sq_f = 0.0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const mech::Wrench w = plant.ft_wrench_sensor(0);
    const mech::Vec3 ef = w.head<3>() - R * foot.head<3>();
    sq_f += ef.squaredNorm() / 3.0;
  }
  EXPECT_NEAR(std::sqrt(sq_f / n), 0.5, 0.05);
}

TEST(MachinePlant, ImuAtRestReadsOneGUpward) {
  const mech::Machine m = machine();
  PlantOptions opt;
  opt.sensor_noise = false;
  MachinePlant plant(m, opt);
  const ImuSample s = plant.imu(0);
  const mech::Vec3 up_imu = (plant.state(0).Q * m.platform[0].imu_rot_PF).transpose() * mech::Vec3::UnitZ();
  EXPECT_NEAR((s.specific_force_mps2 - mech::kGravity_m_s2 * up_imu).norm(), 0.0, 1e-9);
  EXPECT_NEAR(s.rate_radps.norm(), 0.0, 1e-12);
}

TEST(MachinePlant, SameSeedGivesBitIdenticalRuns) {
  const mech::Machine m = machine();
  PlantOptions opt;
  opt.seed = 42U;
  MachinePlant a(m, opt);
  MachinePlant b(m, opt);
  for (int i = 0; i < 2000; ++i) {
    a.step();
    b.step();
  }
  EXPECT_EQ(a.state(1).p, b.state(1).p);
  EXPECT_EQ(a.reel(1, 3).adc_counts(), b.reel(1, 3).adc_counts());
  EXPECT_EQ(a.ft_wrench_sensor(0), b.ft_wrench_sensor(0));
}
