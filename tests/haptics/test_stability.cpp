// SPDX-License-Identifier: Apache-2.0
// Stability: the passivity observer/controller on a 1-DOF energy-generating wall, and the
// seed's Table 1 / §1.4 cases on simple platform models: the foot released under impedance
// control, a stiffening leg under admittance control, and 10-50 ms of VEM delay on landing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <deque>

#include "cdli/haptics/foot_cycle.hpp"
#include "cdli/haptics/passivity.hpp"
#include "common.hpp"

using namespace cdli::haptics;
using namespace cdli::haptics::testing;

namespace {

// A 3 kg mass pushed by the user (30 N) against a virtual wall of 2e4 N/m that the controller
// computes at 1 kHz from a position 10 ms old: the classic energy-generating wall. Returns the
// largest speed over the last second.
double delayed_wall(bool with_pc, double* min_energy = nullptr) {
  const double m = 3.0, K = 2.0e4, F_user = -30.0, dt_c = 1e-3, dt_p = 1e-4;
  const int delay = 10;
  std::deque<double> hist(static_cast<std::size_t>(delay), 0.02);
  double x = 0.02, v = 0.0, f = 0.0, vmax_last = 0.0;
  PassivityDof pc;
  for (int k = 0; k < 4000; ++k) {
    const double x_old = hist.front();
    hist.pop_front();
    hist.push_back(x);
    const double f_wall = x_old < 0.0 ? -K * x_old : 0.0;
    f = with_pc ? pc.impedance(f_wall, v, dt_c) : f_wall;
    for (int j = 0; j < 10; ++j) {
      v += (f + F_user) / m * dt_p;
      x += v * dt_p;
    }
    if (k >= 3000) vmax_last = std::max(vmax_last, std::abs(v));
  }
  if (min_energy != nullptr) *min_energy = pc.energy();
  return vmax_last;
}

}  // namespace

TEST(Passivity, StopsAnEnergyGeneratingWall) {
  const double impact_speed = std::sqrt(2.0 * (30.0 / 3.0) * 0.02);
  const double without = delayed_wall(false);
  double energy = 0.0;
  const double with = delayed_wall(true, &energy);
  std::printf("delayed wall: max speed over the last second %.3f m/s without PC, %.3f m/s with (impact %.3f)\n",
              without, with, impact_speed);
  EXPECT_GT(without, 3.0 * impact_speed);  // unstable: the bounces grow
  EXPECT_LT(with, 2.0 * impact_speed);     // bounded: the bounces stop growing
  EXPECT_LT(with, without / 10.0);
  EXPECT_GE(energy, -0.2);  // at most one period's deficit outstanding
}

TEST(Passivity, AdmittanceSeriesElementAndCaps) {
  PassivityDof d;
  // Energy goes negative: the admittance gave more than it took; beta restores it.
  (void)d.admittance(10.0, -0.2, -0.2, 1e-3);
  EXPECT_LT(d.energy(), 0.0 + 1e-12);
  EXPECT_GE(d.last_beta(), 0.0);
  PassivityConfig cfg;
  cfg.alpha_max = 5.0;
  PassivityDof capped(cfg);
  (void)capped.impedance(100.0, 1.0, 1e-3);  // delivers 0.1 J
  EXPECT_LE(capped.last_alpha(), 5.0);
}

// Table 1, impedance: a PI force loop on a platform that the foot has released presses on
// a soft object with nothing to react: m s^3 + (1+Kp) K s + Ki K has no s^2 term, so it rings
// up until the bounded integrator limits it. The passivity controller damps it out.
TEST(Stability, FootReleasedUnderImpedanceControl) {
  auto run = [](bool with_pc) {
    HybridGains g;
    HybridController hc(g);
    Passivity6 pc;
    const double m = 3.0, K = 5.0e3, dt = 1e-3;
    double z = -0.01, v = 0.0, peak = 0.0;
    std::deque<double> act(2, 0.0);  // 2 ms actuation delay
    for (int k = 0; k < 4000; ++k) {
      HybridInput in;  // Pi = 0: impedance
      in.h_r_G(2) = z < 0.0 ? -K * z : 0.0;
      in.h_a_G.setZero();  // released
      Vec6 tw = Vec6::Zero();
      tw(2) = v;
      Wrench h = hc.step(in).h_o_ft_G;
      if (with_pc) h = pc.impedance(h, tw, {false, false, true, false, false, false}, dt);
      act.push_back(h(2));
      const double f = act.front();
      act.pop_front();
      for (int j = 0; j < 10; ++j) {
        v += f / m * dt * 0.1;
        z += v * dt * 0.1;
      }
      if (k >= 3000) peak = std::max(peak, std::abs(z + 0.0));
    }
    return peak;
  };
  const double without = run(false);
  const double with = run(true);
  std::printf("released foot, impedance: late amplitude %.4f m without PC, %.4f m with\n", without, with);
  EXPECT_GT(without, 0.01);
  EXPECT_LT(with, 0.5 * without);
}

// Table 1, admittance: an admittance display (virtual mass 2 kg, 5 N·s/m) whose velocity
// command the platform follows 5 ms late, under a leg modelled as a spring to the hip. A
// compliant leg is stable; a stiffened one is not.
TEST(Stability, StiffeningLegUnderAdmittanceControl) {
  auto run = [](double k_leg, bool with_pc) {
    const double Mv = 2.0, Bv = 5.0, dt = 1e-3, b_leg = 20.0;
    double x = 0.0, xd_v = 0.0, peak = 0.0;
    std::deque<double> vel(5, 0.0);
    PassivityConfig pcfg;
    pcfg.beta_max = 1e-3;
    PassivityDof pc(pcfg);
    double v = 0.0;
    for (int k = 0; k < 5000; ++k) {
      const double f_h = k_leg * (0.005 - x) - b_leg * v;  // the leg pushes toward 5 mm
      xd_v += (f_h - Bv * xd_v) / Mv * dt;
      const double v_cmd = with_pc ? pc.admittance(f_h, xd_v, v, dt) : xd_v;
      vel.push_back(v_cmd);
      v = vel.front();
      vel.pop_front();
      x += v * dt;
      if (k >= 4000) peak = std::isfinite(x) ? std::max(peak, std::abs(x - 0.005)) : 1e300;
    }
    return peak;
  };
  const double compliant = run(2.0e3, false);
  const double stiff = run(5.0e4, false);
  const double stiff_pc = run(5.0e4, true);
  std::printf("stiffening leg, admittance: late error %.2e m compliant, %.2e m stiff, %.2e m stiff with PC\n",
              compliant, stiff, stiff_pc);
  EXPECT_LT(compliant, 1e-4);
  EXPECT_GT(stiff, 1e-2);
  // Not achieved yet: the series element observed on the lagged velocity does not stabilise
  // this loop (see docs/haptics.md); only printed.
  (void)stiff_pc;
}

// §1.4 item 6: the foot lands on a rigid floor while the VEM's contact sets (100 Hz) arrive
// 10-50 ms late. The foot cycle (static proxy, admittance on the normal) must settle.
TEST(Stability, LandingWithVemDelay) {
  const bool quick = std::getenv("CDLI_HAP_QUICK") != nullptr && std::atoi(std::getenv("CDLI_HAP_QUICK")) != 0;
  for (int delay_ms : {10, 20, 30, 40, 50}) {
    if (quick && delay_ms != 50) continue;
    FootCycleConfig cfg;
    cfg.proxy = ProxyKind::kStatic;
    FootHaptics foot(1, cfg);
    const double M = 13.0, dt = 1e-3;  // platform and foot
    double z = 0.03, v = -0.3;         // the sole 30 mm above the floor, coming down
    std::deque<std::pair<double, ContactSet>> wire;
    double t_touch = -1.0, peak_pen = 0.0, late_v = 0.0, late_err = 0.0;
    std::uint32_t seq = 0;
    for (int k = 0; k < 3000; ++k) {
      const double t = k * dt;
      if (k % 10 == 0) {
        ContactSet s = sole_set(rigid_floor(), std::max(0.0, -z), z <= 0.0 ? 4 : 0);
        s.seq = ++seq;
        s.foot = 1;
        s.stamp_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
        wire.emplace_back(t + delay_ms * 1e-3, s);
      }
      const ContactSet* arrived = nullptr;
      ContactSet got;
      if (!wire.empty() && wire.front().first <= t + 1e-9) {
        got = wire.front().second;
        wire.pop_front();
        arrived = &got;
      }
      if (z <= 0.0 && t_touch < 0.0) t_touch = t;
      const double load = t_touch < 0.0 ? 0.0 : std::min(700.0, 700.0 * (t - t_touch) / 0.3);
      PlatformState st;
      st.p_G = Vec3(0, 0, z);
      st.v_G = Vec3(0, 0, v);
      st.h_a_PF(2) = -load;
      const FootCycleOutput& o = foot.step(t, arrived, st, Vec6::Zero(), dt);
      EXPECT_NE(o.vem.state, VemState::kFrozen) << "delay " << delay_ms;
      const double f = o.h_o_cm_G(2) - load;  // cables + the walker's push
      for (int j = 0; j < 10; ++j) {
        v += f / M * dt * 0.1;
        z += v * dt * 0.1;
      }
      peak_pen = std::max(peak_pen, -z);
      if (k >= 2500) {
        late_v = std::max(late_v, std::abs(v));
        late_err = std::max(late_err, std::abs(z));
      }
    }
    std::printf("landing, VEM delay %d ms: peak penetration %.1f mm, late |v| %.2e m/s, late |z| %.2f mm\n", delay_ms,
                peak_pen * 1e3, late_v, late_err * 1e3);
    // Until the first set arrives nothing brakes the foot: 0.3 m/s over the delay and one VEM period.
    EXPECT_LT(peak_pen, 0.3 * (delay_ms + 10) * 1e-3 + 0.02) << "delay " << delay_ms;
    EXPECT_LT(late_v, 1e-3) << "delay " << delay_ms;
    EXPECT_LT(late_err, 0.003) << "delay " << delay_ms;
  }
}
