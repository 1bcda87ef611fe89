// SPDX-License-Identifier: Apache-2.0
// The per-cycle path allocates nothing: every global operator new and malloc is counted while a
// full kinematic cycle for both platforms runs 300 times (DKP, motion, IMU, compensation, interference,
// OTD with margin, the scaling policy).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <dlfcn.h>

#include "alloc_counter.hpp"
#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/interference.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "oracles.hpp"

using cdli::testing::g_allocs;
using cdli::testing::g_counting;

using namespace cdli::mech;

namespace {

struct Cycle {
  Machine m = cdli::mech::testing::shipped_machine();
  std::array<Pose, 2> pose{m.platform[0].home, m.platform[1].home};
  std::array<MotionEstimator, 2> motion;
  std::array<ImuEstimator, 2> imu;
  double t = 0.0;
  Tensions out[2];

  void run(int k) {
    t += 1e-3;
    std::array<Kinematics, 2> kin;
    for (int s = 0; s < 2; ++s) {
      const PlatformModel& pm = m.platform[static_cast<std::size_t>(s)];
      Pose truth = pm.home;
      truth.p += Vec3(0.2 * std::sin(t), 0.05 * std::sin(2 * t), 0.1 * std::sin(3 * t));
      truth.Q = rpy_to_matrix(0.05 * std::sin(t), 0.1 * std::sin(2 * t), 0.0);
      Kinematics measured;
      ikp(pm, truth, measured);
      const DkpResult d = dkp(pm, measured.rho_m, pose[static_cast<std::size_t>(s)]);
      pose[static_cast<std::size_t>(s)] = d.pose;
      const Motion mo = motion[static_cast<std::size_t>(s)].update(d.pose, t);
      ImuSample is;
      is.specific_force_imu_m_s2 = Vec3(0.1, 0.0, 9.81);
      is.gyro_imu_rad_s = mo.omega_rad_s;
      is.t_s = t;
      const CmMotion cm = imu[static_cast<std::size_t>(s)].update(pm, d.pose.Q, is);
      ikp(pm, d.pose, kin[static_cast<std::size_t>(s)]);
      const Wrench comp = compensation_cm(
          weight_wrench_cm(pm), inertia_wrench_cm(pm, d.pose.Q, cm.a_cm_m_s2, cm.omega_rad_s, cm.omega_dot_rad_s2));
      OtdProblem p;
      p.W = kin[static_cast<std::size_t>(s)].W_cm;
      Wrench h_ft;
      h_ft << 20, 10, -600 - 50 * (k % 7), 3, 40, 1;
      p.h = comp - t_cm(pm, d.pose.Q) * h_ft;
      p.tau_min.setConstant(m.tension_min_N);
      p.tau_max.setConstant(m.tension_max_N);
      p.scale_from_ref = true;
      p.h_ref = compensation_cm(weight_wrench_cm(pm), Wrench::Zero());
      if (k % 5 == 0) p.h *= 50.0;  // exercise the infeasible and scaled paths too
      out[s] = solve_otd(p).tau;
      (void)own_interference(m, pm, d.pose, kin[static_cast<std::size_t>(s)]);
    }
    const PairInterference pi = pair_interference(m, pose[0], kin[0], pose[1], kin[1]);
    (void)pi;
  }
};

}  // namespace

TEST(NoAllocation, FullCycleOfBothPlatformsAllocatesNothing) {
  Cycle c;
  c.run(0);  // warm up (lazy statics, first-touch)
  // Sanity: the counter sees allocations at all.
  g_counting = true;
  void* probe = std::malloc(16);
  void* obj = ::operator new(8);
  g_counting = false;
  std::free(probe);
  ::operator delete(obj);
  const long seen = g_allocs.exchange(0);
#if defined(__SANITIZE_ADDRESS__)
  EXPECT_GE(seen, 1);  // under ASan malloc belongs to the sanitizer: only operator new is counted
#else
  EXPECT_GE(seen, 2);
#endif
  g_counting = true;
  for (int k = 1; k <= 300; ++k) c.run(k);  // every 5th infeasible/scaled: all paths, many poses
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
}
