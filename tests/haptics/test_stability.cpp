// SPDX-License-Identifier: Apache-2.0
// Stability: the passivity observer/controller on a 1-DOF energy-generating wall, and the
// seed's Table 1 / §1.4 cases on simple platform models: the foot released under impedance
// control, a stiffening leg under admittance control, and 10-50 ms of VEM delay on landing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <numbers>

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

// GIVEN the foot cycle's passivity caps and a port far in energy deficit WHEN the controller
// damps a spinning plate THEN one period's damping slows each DOF at most to rest, never through
// it: b dT / m <= 1 for the plate's mass and inertia left by the half inertia compensation
// (cdli.yaml: 3 kg, 0.020/0.045/0.055 kg m^2). Explicit oracle: the velocity after the period,
// v (1 - b dT / m), keeps its sign. The generic cap (2000) in pitch is 89 times the limit.
TEST(Passivity, TheFootCyclesDamperCannotReverseThePlateInOnePeriod) {
  const FootCycleConfig cfg;
  Passivity6 pc(cfg.passivity);
  const double dt = 1e-3;
  const std::array<double, 6> m_res{1.5, 1.5, 1.5, 0.010, 0.0225, 0.0275};
  Vec6 v;
  v << 1.0, -1.0, 0.5, 3.0, -3.0, 2.0;
  std::array<bool, 6> active{};
  active.fill(true);
  // A force along the velocity (the port delivers energy), then the same again: the deficit is
  // far beyond what any cap can take in one period.
  (void)pc.impedance(Wrench(1000.0 * v), v, active, dt);
  (void)pc.impedance(Wrench(1000.0 * v), v, active, dt);
  for (int i = 0; i < 6; ++i) {
    const double b = pc.dof(i).last_alpha();
    EXPECT_GT(b, 0.0) << i;
    EXPECT_LE(b * dt / m_res[static_cast<std::size_t>(i)], 1.0) << i;
    const double v_next = v(i) * (1.0 - b * dt / m_res[static_cast<std::size_t>(i)]);
    EXPECT_GE(v_next * v(i), 0.0) << i;
  }
  EXPECT_GT(PassivityConfig{}.alpha_max_rot * dt / m_res[4], 1.0);  // why the foot cycle sets its own
}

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

namespace {

// Table 1, impedance: the foot presses a soft object (5e3 N/m) with 50 N under impedance
// control for 1 s, then lets go within 10 ms. The PI force loop then has nothing to react:
// m s^3 + (1 + Kp) K s + Ki K has no s^2 term and its integrator winds up against a force no
// foot supplies, so the platform rings and flies off. The remedy: G_ch fades out on release
// (integrators bled), the object pushes the platform back to its surface and the passivity
// controller takes out the energy it returns. Returns the late amplitude (half the peak-to-peak
// of z over the last second) and the late speed.
struct ReleaseRun {
  double late_amplitude_m{0.0};
  double late_speed_m_s{0.0};
};

ReleaseRun released_foot(bool remedy, bool with_pc) {
  HybridGains g;
  if (!remedy) g.release_N = 0.0;  // the force loop as before: no release handling
  HybridController hc(g);
  Passivity6 pc;
  const double m = 3.0, K = 5.0e3, dt = 1e-3;
  double z = 0.0, v = 0.0, z_lo = 1e300, z_hi = -1e300, late_v = 0.0;
  std::deque<double> act(2, 0.0);  // 2 ms actuation delay
  for (int k = 0; k < 4000; ++k) {
    const double t = k * dt;
    // The foot presses with 50 N through a leg's damping (200 N·s/m) and lets go at 1 s.
    const double press = std::clamp((1.01 - t) / 0.01, 0.0, 1.0);
    const double foot = press * (-50.0 - 200.0 * v);
    HybridInput in;  // Pi = 0: impedance
    in.h_r_G(2) = z < 0.0 ? -K * z : 0.0;
    in.h_a_G(2) = foot;
    in.twist_err_G(2) = -v;  // the desired twist of a free foot is zero
    Vec6 tw = Vec6::Zero();
    tw(2) = v;
    Wrench h = hc.step(in).h_o_ft_G;
    if (with_pc) h = pc.impedance(h, tw, {false, false, true, false, false, false}, dt);
    act.push_back(h(2));
    const double f = act.front() + foot;  // the cables and the foot
    act.pop_front();
    for (int j = 0; j < 10; ++j) {
      v += f / m * dt * 0.1;
      z += v * dt * 0.1;
    }
    if (k >= 3000) {
      z_lo = std::min(z_lo, z);
      z_hi = std::max(z_hi, z);
      late_v = std::max(late_v, std::abs(v));
    }
  }
  return {0.5 * (z_hi - z_lo), late_v};
}

}  // namespace

TEST(Stability, FootReleasedUnderImpedanceControl) {
  const ReleaseRun before = released_foot(false, false);
  const ReleaseRun pc_only = released_foot(false, true);
  const ReleaseRun fade_only = released_foot(true, false);
  const ReleaseRun both = released_foot(true, true);
  std::printf(
      "released foot, impedance: late amplitude %.2e m (speed %.2e m/s) as before, %.2e m with the PC alone, "
      "%.2e m with the release fade alone, %.2e m (speed %.2e m/s) with both\n",
      before.late_amplitude_m, before.late_speed_m_s, pc_only.late_amplitude_m, fade_only.late_amplitude_m,
      both.late_amplitude_m, both.late_speed_m_s);
  EXPECT_GT(before.late_amplitude_m, 0.05);  // the instability of Table 1
  // At rest within 5 mm (a platform floating near the object's surface), nearly still.
  EXPECT_LT(both.late_amplitude_m, 0.005);
  EXPECT_LT(both.late_speed_m_s, 0.005);
}

namespace {

struct LegRun {
  double late_err_m{0.0};  // max |x - hip| over the last second
  double min_energy_J{0.0};
  double late_energy_J{0.0};
  double max_alpha{0.0};
};

LegRun stiffening_leg(double k_leg, bool with_pc, bool sway) {
  const double dt = 1e-3, b_leg = 20.0, lag_s = 5e-3;
  Admittance1 adm;  // 2 kg, 5 N·s/m
  PassivityDof pc;
  std::deque<double> vel(static_cast<std::size_t>(std::lround(lag_s / dt)), 0.0);
  double x = 0.0, v = 0.0;
  LegRun r;
  const int n = 5000;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const double ramp = std::clamp((t - 0.5) / 0.5, 0.0, 1.0);
    const double k_now = 2.0e3 + ramp * (k_leg - 2.0e3);
    const double a_sway = sway ? 0.001 : 0.0, w_sway = 2.0 * std::numbers::pi * 2.0;
    const double hip = 0.005 + a_sway * std::sin(w_sway * t);
    const double hip_v = a_sway * w_sway * std::cos(w_sway * t);
    const double f_h = k_now * (hip - x) + b_leg * (hip_v - v);  // the leg's force on the platform
    const double alpha = with_pc ? pc.admittance_damping(f_h, adm.v_m_s, v, dt) : 0.0;
    r.max_alpha = std::max(r.max_alpha, alpha);
    vel.push_back(adm.step(f_h, alpha, dt));
    v = vel.front();
    vel.pop_front();
    x += v * dt;
    if (!std::isfinite(x) || std::abs(x) > 1.0) {  // diverged: the platform left its workspace
      r.late_err_m = 1.0;
      break;
    }
    if (k >= n - 1000) r.late_err_m = std::max(r.late_err_m, std::abs(x - hip));
    r.min_energy_J = std::min(r.min_energy_J, pc.energy());
  }
  r.late_energy_J = pc.energy();
  return r;
}

}  // namespace

TEST(Stability, StiffeningLegUnderAdmittanceControl) {
  // GIVEN a quiet hip: without the PC a compliant leg settles and a stiffened one diverges; with
  // it, both stiffened legs (50 and 200 kN/m) decay to rest.
  const LegRun compliant = stiffening_leg(2.0e3, false, false);
  const LegRun stiff = stiffening_leg(5.0e4, false, false);
  const LegRun stiff_pc = stiffening_leg(5.0e4, true, false);
  const LegRun stiffer_pc = stiffening_leg(2.0e5, true, false);
  // GIVEN a swaying hip (a persistent excitation): without the PC the stiff leg diverges; with it
  // the motion stays bounded near the hip (a PC limit cycle of about a millimetre: the damper
  // switches in and out as the observed energy crosses zero).
  const LegRun sway = stiffening_leg(5.0e4, false, true);
  const LegRun sway_pc = stiffening_leg(5.0e4, true, true);
  const LegRun sway_compliant_pc = stiffening_leg(2.0e3, true, true);
  std::printf(
      "stiffening leg, admittance, 5 ms lag, late |x - hip|: quiet hip %.1e m compliant, %.1e m at 50 kN/m; with PC "
      "%.1e m at 50 kN/m (min E %.3f J), %.1e m at 200 kN/m (min E %.3f J); swaying hip %.1e m without PC, "
      "%.1e m with (min E %.3f J), compliant with PC %.1e m\n",
      compliant.late_err_m, stiff.late_err_m, stiff_pc.late_err_m, stiff_pc.min_energy_J, stiffer_pc.late_err_m,
      stiffer_pc.min_energy_J, sway.late_err_m, sway_pc.late_err_m, sway_pc.min_energy_J, sway_compliant_pc.late_err_m);
  EXPECT_LT(compliant.late_err_m, 1e-6);
  EXPECT_GE(stiff.late_err_m, 1.0);  // left the workspace
  EXPECT_GE(sway.late_err_m, 1.0);
  EXPECT_LT(stiff_pc.late_err_m, 1e-6);
  EXPECT_LT(stiffer_pc.late_err_m, 1e-6);
  EXPECT_LT(sway_pc.late_err_m, 2e-3);
  EXPECT_LT(sway_compliant_pc.late_err_m, 2e-3);
  // The observed energy stays close to zero: the deficit is what the loop generates within one
  // lag before the model's damping shows at the port (2.5 J is the 200 kN/m leg's 5 mm preload).
  EXPECT_GE(stiff_pc.min_energy_J, -0.05);
  EXPECT_GE(sway_pc.min_energy_J, -0.05);
  EXPECT_GE(stiffer_pc.min_energy_J, -1.0);
  EXPECT_GE(stiff_pc.late_energy_J, -0.01);
  EXPECT_GE(sway_pc.late_energy_J, -0.01);
  EXPECT_GT(stiff_pc.max_alpha, 0.0);  // the PC did act
}

// The H&R series element on the same loop: it acts through the lag too, so it cannot stabilise a
// lagged admittance display (why admittance_damping exists); on a collocated port it is passive.
TEST(Passivity, SeriesElementRestoresACollocatedAdmittancePort) {
  PassivityDof d;
  // The port gave 0.1 J back (force against motion for 10 ms): the series term must absorb the
  // deficit within the next period, f * beta * f * dT = -E.
  for (int k = 0; k < 10; ++k) (void)d.admittance(-100.0, 0.1, 0.1, 1e-3);
  const double e = d.energy();
  ASSERT_LT(e, 0.0);
  const double v = d.admittance(-100.0, 0.1, 0.1, 1e-3);
  const double e_before = d.energy();
  EXPECT_NEAR(d.last_beta() * 100.0 * 100.0 * 1e-3, -e_before, 1e-9);
  EXPECT_NEAR(v, 0.1 + d.last_beta() * -100.0, 1e-12);
}

// §1.4 item 6: the foot lands on a rigid floor while the VEM's contact sets (100 Hz) arrive
// 10-50 ms late. The foot cycle (static proxy, admittance on the normal) must settle: judged
// over 3.5-4 s (with 50 ms its slowest mode decays about tenfold a second: 1.5e-3 m/s over
// 2.5-3 s, 1.5e-4 over 3.5-4, 2e-6 over 5.5-6).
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
    for (int k = 0; k < 4000; ++k) {
      const double t = k * dt;
      if (k % 10 == 0) {
        // As the VEM sends them: from its contact margin (10 mm) on, the gap as a negative depth.
        ContactSet s = sole_set(rigid_floor(), -z, z <= 0.01 ? 4 : 0);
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
      if (k >= 3500) {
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
