// SPDX-License-Identifier: Apache-2.0
// The walker and its gait sources: the looped file (period and stance times against the raw
// 600 Hz rows), the parametric gait (impulse = body weight x stride time, stance and swing from
// the cadence), the swing trajectory on a kinematic "perfect platform" (flat floor and a 0.15 m
// stair), the stance wrench against a hand rotation, the leg impedance against K x error and
// finite differences, transitions, a foot with no ground under it, bad inputs, determinism and
// an allocation-free step.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/sim/gait_source.hpp"
#include "cdli/sim/walker.hpp"

using cdli::testing::g_allocs;
using cdli::testing::g_counting;

using namespace cdli::sim;
using cdli::mech::Mat3;
using cdli::mech::Pose;
using cdli::mech::Vec3;
using cdli::mech::Wrench;

namespace {

constexpr double kG = 9.80665;
constexpr double kGround = 0.6;  // the floor's lab height: world_from_lab = translation(0, 0, -0.6)

bool quick() {
  const char* q = std::getenv("CDLI_WALKER_QUICK");
  return q != nullptr && std::atoi(q) != 0;
}

GaitSource file_source() {
  std::string err;
  GaitFileOptions o;
  o.path = CDLI_GAIT_FILE;
  auto g = GaitSource::from_file(o, err);
  EXPECT_TRUE(g) << err;
  return *g;
}

GaitSource param_source(double v = 1.2, double cadence = 110.0) {
  std::string err;
  ParametricGaitParams p;
  p.speed_m_s = v;
  p.cadence_steps_min = cadence;
  auto g = GaitSource::parametric(p, err);
  EXPECT_TRUE(g) << err;
  return *g;
}

// Heel strikes of the raw file (600 Hz rows), the oracle for the loop: times where the
// vertical force (column `col`) rises through 20 N * 72.6 / 67.
std::vector<double> raw_strikes(const std::string& col, std::vector<double>* offs = nullptr) {
  std::ifstream f(CDLI_GAIT_FILE);
  std::string line;
  while (std::getline(f, line) && line != "endheader") {
  }
  std::getline(f, line);
  std::istringstream hs(line);
  std::vector<std::string> names;
  std::string n;
  while (hs >> n) names.push_back(n);
  std::size_t c = 0;
  while (c < names.size() && names[c] != col) ++c;
  std::vector<double> on;
  double prev = 0.0;
  bool first = true;
  double t_prev = 0.0;
  while (std::getline(f, line)) {
    std::istringstream ls(line);
    std::vector<double> v;
    double x = 0.0;
    while (ls >> x) v.push_back(x);
    const double fz = v[c];
    const double thr = 20.0 * 72.6 / 67.0;
    // A rise in the first 10 ms is the file's start, not a heel strike.
    if (!first && prev <= thr && fz > thr && v[0] > 0.01) on.push_back(v[0]);
    if (!first && prev > thr && fz <= thr && offs != nullptr) offs->push_back(t_prev);
    prev = fz;
    t_prev = v[0];
    first = false;
  }
  return on;
}

// A kinematic "perfect platform": in swing it is where the walker wants the foot; in stance the
// belt (the washout) carries it back at speed v and the avatar transform advances by as much.
struct PerfectRig {
  GaitSource gait;
  Walker walker;
  double v;
  std::array<PlatformKinematics, 2> pk{};
  Eigen::Isometry3d wfl{Eigen::Isometry3d::Identity()};
  TerrainHeight terrain;
  double t{0.0};
  double dt{1e-3};
  // The share of the belt's speed at which a stance foot is carried back (1: it stays on its
  // spot in the world; less: it drifts forward toward the next riser, as the SIL's does).
  double carry{1.0};

  PerfectRig(GaitSource g, WalkerConfig cfg, TerrainHeight th)
      : gait(g), walker(cfg, std::move(g)), v(gait.speed_m_s()), terrain(std::move(th)) {
    wfl.translation() = Vec3(0.0, 0.0, -kGround);
    const double u0 = gait.double_support_start_s();
    for (int k = 0; k < 2; ++k) {
      const GaitPhase ph = gait.phase(k, u0);
      const double land_x = cfg.hip_G.x() + 0.5 * v * gait.stance_s(k);
      pk[static_cast<std::size_t>(k)].pose.p = Vec3(land_x - v * ph.since_s, cfg.foot_y_G[static_cast<std::size_t>(k)],
                                                    kGround + terrain(land_x - v * ph.since_s, 0.0));
    }
  }
  WalkerOutput step() {
    const WalkerOutput o = walker.step(t, pk, wfl, terrain, dt);
    for (std::size_t k = 0; k < 2; ++k) {
      PlatformKinematics& p = pk[k];
      if (o.foot[k].stance) {
        p.pose.p.x() -= carry * v * dt;
        p.pose.p.z() = o.foot[k].ground_z_G;
        p.v_G = Vec3(-carry * v, 0.0, 0.0);
        p.w_G.setZero();
      } else {
        p.pose = o.foot[k].desired;
        p.v_G = o.foot[k].v_desired_G;
        p.w_G = o.foot[k].w_desired_G;
      }
    }
    wfl.translation().x() += v * dt;
    t += dt;
    return o;
  }
};

double flat(double, double) {
  return 0.0;
}

}  // namespace

// ---------------------------------------------------------------- gait sources

TEST(GaitSource, FileLoopPeriodAndStancesMatchTheRawRows) {
  const GaitSource g = file_source();
  // Oracle: the raw rows' heel strikes. Right: no prefix; left: "1_".
  std::vector<double> off_r, off_l;
  const auto on_r = raw_strikes("ground_force_vy", &off_r);
  const auto on_l = raw_strikes("1_ground_force_vy", &off_l);
  ASSERT_GE(on_r.size(), 2U);
  ASSERT_GE(on_l.size(), 2U);
  const double period = 0.5 * ((on_r[1] - on_r[0]) + (on_l[1] - on_l[0]));
  EXPECT_NEAR(g.period_s(), period, 0.011);  // the 100 Hz grid
  // Complete stances: right from on_r[0] to the toe-off after it, left from on_l[0].
  double toe_r = 0.0, toe_l = 0.0;
  for (double t : off_r) {
    if (t > on_r[0]) {
      toe_r = t;
      break;
    }
  }
  for (double t : off_l) {
    if (t > on_l[0]) {
      toe_l = t;
      break;
    }
  }
  EXPECT_NEAR(g.stance_s(1), toe_r - on_r[0], 0.025);
  EXPECT_NEAR(g.stance_s(0), toe_l - on_l[0], 0.025);
  // The relative phase of the feet: left strikes (on_l[0] - on_r[0]) after right, mod T.
  const double rel = std::fmod(g.stance_on_s(0) - g.stance_on_s(1) + 2.0 * g.period_s(), g.period_s());
  EXPECT_NEAR(rel, on_l[0] - on_r[0], 0.025);
  // The gait is the subject's body weight over a stride (an independent physical check of the
  // data and the loop): impulse of both feet = 67 kg g T within 2 %.
  double imp = 0.0;
  const double dt = 1e-3;
  for (double u = 0.0; u < g.period_s(); u += dt) imp += (g.vertical_N(0, u) + g.vertical_N(1, u)) * dt;
  EXPECT_NEAR(imp / (67.0 * kG * g.period_s()), 1.0, 0.02);
  EXPECT_NEAR(g.cadence_steps_min(), 120.0 / period, 1.0);
  EXPECT_GT(g.speed_m_s(), 0.4);  // the treadmill belt
  EXPECT_LT(g.speed_m_s(), 0.8);
}

TEST(GaitSource, LoopedFileIsContinuousOver60s) {
  const GaitSource g = file_source();
  // The file's own largest wrench change per ms, on the unlooped converted data.
  std::string err;
  auto table = cdli::haptics::gait::load_mot(CDLI_GAIT_FILE, err);
  ASSERT_TRUE(table) << err;
  double own = 0.0;
  for (const auto& cols : {cdli::haptics::gait::left_foot_columns(), cdli::haptics::gait::right_foot_columns()}) {
    const auto c = cdli::haptics::gait::convert(*table, cols, {}, err);
    ASSERT_TRUE(c) << err;
    for (std::size_t i = 1; i < c->samples.size(); ++i) {
      own = std::max(own, (c->samples[i].h_a_PF - c->samples[i - 1].h_a_PF).norm() / 10.0);  // per ms at 100 Hz
    }
  }
  const double dt = 1e-3;
  for (int f = 0; f < 2; ++f) {
    Wrench prev = g.h_a_PF(f, 0.0);
    GaitPhase prev_ph = g.phase(f, 0.0);
    int strikes = 0;
    double max_step = 0.0;
    const int n = 60000;
    for (int i = 1; i <= n; ++i) {
      const double u = i * dt;
      const Wrench h = g.h_a_PF(f, u);
      max_step = std::max(max_step, (h - prev).norm());
      const GaitPhase ph = g.phase(f, u);
      if (ph.stance == prev_ph.stance) {
        ASSERT_NEAR(ph.since_s - prev_ph.since_s, dt, 1e-6) << "foot " << f << " u " << u;
      } else {
        ASSERT_LT(ph.since_s, dt + 1e-9);
        if (ph.stance) ++strikes;
        // The wrench is zero at both ends of a stance.
        EXPECT_LT(h.norm(), own + 1e-9) << u;
      }
      prev = h;
      prev_ph = ph;
    }
    EXPECT_LE(max_step, own * (1.0 + 1e-9)) << "foot " << f;
    EXPECT_NEAR(strikes, 60.0 / g.period_s(), 1.0);
  }
}

TEST(GaitSource, FileOptionsAndErrorsAreClear) {
  std::string err;
  GaitFileOptions o;
  o.path = "/nonexistent/walk.mot";
  EXPECT_FALSE(GaitSource::from_file(o, err));
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
  // The file cut at 1.0 s: the left foot has no complete stance in it.
  std::ifstream f(CDLI_GAIT_FILE);
  std::string line, cut;
  int rows = 0;
  bool data = false;
  while (std::getline(f, line)) {
    if (data && std::stod(line.substr(0, line.find('\t'))) > 1.0) break;
    if (data) ++rows;
    if (line.rfind("time", 0) == 0) data = true;
    cut += line + "\n";
  }
  cut.replace(cut.find("nRows=1501"), 10, "nRows=" + std::to_string(rows));
  const std::string path = ::testing::TempDir() + "cut.mot";
  std::ofstream(path) << cut;
  o.path = path;
  EXPECT_FALSE(GaitSource::from_file(o, err));
  EXPECT_NE(err.find("left foot has no complete stance"), std::string::npos) << err;
  // A column map that swaps the feet: the loop's stances swap with them.
  const std::string map = ::testing::TempDir() + "swap.map";
  std::ofstream(map) << "left.force = ground_force_vx ground_force_vy ground_force_vz\n"
                        "left.cop = ground_force_px ground_force_py ground_force_pz\n"
                        "left.torque = ground_torque_x ground_torque_y ground_torque_z\n"
                        "right.force = 1_ground_force_vx 1_ground_force_vy 1_ground_force_vz\n"
                        "right.cop = 1_ground_force_px 1_ground_force_py 1_ground_force_pz\n"
                        "right.torque = 1_ground_torque_x 1_ground_torque_y 1_ground_torque_z\n";
  o.path = CDLI_GAIT_FILE;
  o.column_map_path = map;
  const auto swapped = GaitSource::from_file(o, err);
  ASSERT_TRUE(swapped) << err;
  const GaitSource g = file_source();
  EXPECT_EQ(swapped->stance_s(0), g.stance_s(1));
  EXPECT_EQ(swapped->stance_s(1), g.stance_s(0));
  o.column_map_path = "/nonexistent.map";
  EXPECT_FALSE(GaitSource::from_file(o, err));
  EXPECT_NE(err.find("/nonexistent.map: cannot open"), std::string::npos) << err;
}

TEST(ParametricGait, VerticalImpulsePerStrideIsBodyWeightTimesStrideTime) {
  for (const double v : {0.8, 1.2, 1.5}) {
    for (const double cad : {90.0, 110.0, 125.0}) {
      for (const double m : {50.0, 67.0, 100.0}) {
        std::string err;
        ParametricGaitParams p;
        p.speed_m_s = v;
        p.cadence_steps_min = cad;
        p.body_mass_kg = m;
        const auto g = GaitSource::parametric(p, err);
        ASSERT_TRUE(g) << err;
        const double T = 120.0 / cad;
        EXPECT_NEAR(g->period_s(), T, 1e-3);
        double imp = 0.0, peak = 0.0, shear_max = 0.0, shear_min = 0.0, both = 0.0;
        const double dt = 1e-4;
        for (double u = 0.0; u < g->period_s(); u += dt) {
          const double l = g->vertical_N(0, u), r = g->vertical_N(1, u);
          imp += (l + r) * dt;  // rectangle rule on 0.1 ms: an independent quadrature of the samples
          peak = std::max({peak, l, r});
          const double fx = -g->h_a_PF(1, u)(0);  // ground on the foot, forward
          shear_max = std::max(shear_max, fx);
          shear_min = std::min(shear_min, fx);
          if (l > 0.0 && r > 0.0) both += dt;
        }
        const double bw = m * kG;
        EXPECT_NEAR(imp, bw * g->period_s(), 0.02 * bw * g->period_s()) << v << " " << cad << " " << m;
        EXPECT_GT(peak, 1.1 * bw);
        EXPECT_LT(peak, 1.2 * bw);
        EXPECT_NEAR(shear_max, 0.2 * bw, 0.01 * bw);   // propulsion
        EXPECT_NEAR(shear_min, -0.2 * bw, 0.01 * bw);  // braking
        EXPECT_NEAR(both / T, 0.2, 0.01);              // double support
        // Stance and swing from the cadence: 0.6 and 0.4 of the stride.
        EXPECT_NEAR(g->stance_s(0), 0.6 * T, 2.5e-3);
        EXPECT_NEAR(g->stance_s(1), 0.6 * T, 2.5e-3);
        EXPECT_NEAR(g->phase(0, g->stance_on_s(0) + 0.6 * T + 0.01).duration_s, 0.4 * T, 2.5e-3);
        EXPECT_NEAR(g->step_length_m(), v * 60.0 / cad, 1e-3 * v);
      }
    }
  }
}

TEST(ParametricGait, CopRollsHeelToToeAndBrakingPrecedesPropulsion) {
  const GaitSource g = param_source(1.2, 110.0);
  for (int f = 0; f < 2; ++f) {
    const double on = g.stance_on_s(f);
    const double d = g.stance_s(f);
    double prev_x = -1.0;
    for (int i = 1; i < 20; ++i) {
      const double u = on + d * i / 20.0;
      const Wrench h = g.h_a_PF(f, u);
      // A force at r = (x, 0, 0) has M_y = -x F_z: the CoP from the wrench alone.
      const double x = -h(4) / h(2);
      EXPECT_GT(x, prev_x) << i;
      prev_x = x;
      EXPECT_GT(x, -0.095);
      EXPECT_LT(x, 0.105);
      const double fx = -h(0);
      if (i < 10) {
        EXPECT_LT(fx, 0.0) << i;  // braking
      }
      if (i > 10) {
        EXPECT_GT(fx, 0.0) << i;  // propulsion
      }
      // The free moment: M_z less the CoP's x F_y (h is the negative of both).
      EXPECT_LE(std::abs(-h(5) + x * h(1)), 3.0 + 1e-9);
    }
  }
}

TEST(ParametricGait, BadParametersAreClearErrors) {
  std::string err;
  ParametricGaitParams p;
  p.cadence_steps_min = 0.0;
  EXPECT_FALSE(GaitSource::parametric(p, err));
  EXPECT_NE(err.find("cadence"), std::string::npos) << err;
  p = {};
  p.speed_m_s = std::nan("");
  EXPECT_FALSE(GaitSource::parametric(p, err));
  p = {};
  p.double_support = 0.6;
  EXPECT_FALSE(GaitSource::parametric(p, err));
  EXPECT_NE(err.find("double_support"), std::string::npos) << err;
}

// ---------------------------------------------------------------- the walker

TEST(Walker, SwingLiftsAdvancesAndLandsOnTheFlatFloor) {
  WalkerConfig cfg;
  PerfectRig rig(file_source(), cfg, flat);
  const double T = rig.gait.period_s();
  struct SwingRec {
    double x0{0}, x1{0}, z_max{-1e9}, z_land{0}, world_x0{0}, world_x1{0};
  };
  std::array<std::vector<SwingRec>, 2> swings;
  std::array<bool, 2> in_swing{false, false};
  const int n = static_cast<int>(std::lround(5.0 * T / rig.dt));
  for (int i = 0; i < n; ++i) {
    const auto pk_before = rig.pk;
    const double wx_before = rig.wfl.translation().x();
    const WalkerOutput o = rig.step();
    for (std::size_t k = 0; k < 2; ++k) {
      const bool sw = !o.foot[k].stance;
      if (sw && !in_swing[k]) {
        swings[k].push_back({});
        swings[k].back().x0 = pk_before[k].pose.p.x();
        swings[k].back().world_x0 = pk_before[k].pose.p.x() + wx_before;
      }
      if (sw) swings[k].back().z_max = std::max(swings[k].back().z_max, rig.pk[k].pose.p.z());
      if (!sw && in_swing[k]) {
        swings[k].back().x1 = pk_before[k].pose.p.x();
        swings[k].back().z_land = pk_before[k].pose.p.z();
        swings[k].back().world_x1 = pk_before[k].pose.p.x() + wx_before;
      }
      in_swing[k] = sw;
    }
  }
  for (std::size_t k = 0; k < 2; ++k) {
    ASSERT_GE(swings[k].size(), 4U);
    const double stance = rig.gait.stance_s(static_cast<int>(k));
    const double v = rig.v;
    for (std::size_t s = 1; s + 1 < swings[k].size(); ++s) {  // complete swings after the first
      const SwingRec& r = swings[k][s];
      // Hand numbers: lands at hip + v stance / 2 on the ground, lifts off v stance behind it.
      EXPECT_NEAR(r.x1, cfg.hip_G.x() + 0.5 * v * stance, 2e-3) << k << " " << s;
      EXPECT_NEAR(r.x1 - r.x0, v * stance, 4e-3) << k << " " << s;
      EXPECT_NEAR(r.z_land, kGround, 1e-6);
      EXPECT_NEAR(r.z_max, kGround + cfg.clearance_m, 1e-6);
      // In the world a swing advances the foot by a stride: one step of each foot.
      EXPECT_NEAR(r.world_x1 - r.world_x0, v * T, 4e-3) << k << " " << s;
      EXPECT_NEAR(r.world_x1 - r.world_x0, 2.0 * rig.gait.step_length_m(), 4e-3);
    }
  }
}

TEST(Walker, SwingClimbsAStairOf15cm) {
  WalkerConfig cfg;
  const GaitSource g = file_source();
  // Put the stair edge 0.15 m before where the right foot's first swing lands in the world.
  const double v = g.speed_m_s();
  const double u0 = g.double_support_start_s();
  const GaitPhase ph = g.phase(1, u0);  // right foot: just struck; its next landing is one stride later
  const double land_world = (cfg.hip_G.x() + 0.5 * v * g.stance_s(1)) + v * (g.period_s() - ph.since_s);
  const double edge = land_world - 0.15;
  const double rise = 0.15;
  auto stair = [edge, rise](double x, double) { return x >= edge ? rise : 0.0; };
  PerfectRig rig(g, cfg, stair);
  std::array<std::vector<double>, 2> landings;
  std::array<bool, 2> in_swing{false, false};
  double worst_clear = 1e9;
  const int n = static_cast<int>(std::lround(4.0 * g.period_s() / rig.dt));
  for (int i = 0; i < n; ++i) {
    const auto pk_before = rig.pk;
    const WalkerOutput o = rig.step();
    for (std::size_t k = 0; k < 2; ++k) {
      const bool sw = !o.foot[k].stance;
      if (!sw && in_swing[k]) landings[k].push_back(pk_before[k].pose.p.z());
      in_swing[k] = sw;
      // The sole never enters the step: where any part of the foot box (+-0.13 m) is over the
      // step, the sole is at or above it.
      if (sw) {
        const double xw = rig.pk[k].pose.p.x() + rig.wfl.translation().x();
        if (xw + 0.13 >= edge) worst_clear = std::min(worst_clear, rig.pk[k].pose.p.z() - (kGround + rise));
      }
    }
  }
  ASSERT_GE(landings[1].size(), 2U);
  ASSERT_GE(landings[0].size(), 2U);
  EXPECT_NEAR(landings[1][0], kGround + rise, 1e-3);  // the right foot steps up first
  EXPECT_NEAR(landings[1][1], kGround + rise, 1e-3);
  EXPECT_NEAR(landings[0].back(), kGround + rise, 1e-3);  // and the left follows
  EXPECT_GE(worst_clear, -1e-6);
}

// GIVEN the demo's stairs and stance feet that drift toward the next riser (carried back at 97 %
// of the belt's speed, so that a toe lifts off a few cm from the riser) WHEN the walker climbs
// THEN the planned sole never comes within 1 cm of a riser below its top: the swing is held back
// until it has risen; the same walk without the plan (riser_margin_m < 0) does (the oracle that
// the drift does bring the toes to the risers).
TEST(Walker, GivenAToeLiftingOffNearARiserThenTheSwingClearsTheNosingBeforeAdvancing) {
  auto stair = [](double x, double) { return 0.15 * std::clamp(std::floor(x / 0.6), 0.0, 40.0); };
  auto near_misses = [&](const WalkerConfig& cfg, double& worst_gap_m, double& peak_acc) {
    PerfectRig rig(file_source(), cfg, stair);
    rig.carry = 0.97;
    int n_bad = 0;
    worst_gap_m = 1e9;
    peak_acc = 0.0;
    std::array<Vec3, 2> v_prev{};
    std::array<bool, 2> was_swing{false, false};
    std::array<double, 2> toe0{};
    const int n = static_cast<int>(std::lround(8.0 / rig.dt));
    for (int i = 0; i < n; ++i) {
      const WalkerOutput o = rig.step();
      for (std::size_t k = 0; k < 2; ++k) {
        const bool sw = !o.foot[k].stance;
        const double xw = rig.pk[k].pose.p.x() + rig.wfl.translation().x();
        if (sw && was_swing[k]) {
          peak_acc = std::max(peak_acc, (o.foot[k].v_desired_G - v_prev[k]).head<2>().norm() / rig.dt);
        }
        if (sw && !was_swing[k]) toe0[k] = xw + 0.13;
        v_prev[k] = o.foot[k].v_desired_G;
        was_swing[k] = sw;
        if (!sw) continue;
        // The sole in the world (the lab floor is at kGround) and the ground ahead of where its
        // toe lifted off, up to 1 cm beyond the toe: any of it above the sole is a riser the toe
        // is at or under.
        const double z_sole = rig.pk[k].pose.p.z() - kGround;
        for (int j = 0; j <= 10; ++j) {
          const double x = xw + 0.13 - 0.09 + 0.01 * j;
          if (x > toe0[k] && stair(x, 0.0) > z_sole + 1e-9) {
            ++n_bad;
            worst_gap_m = std::min(worst_gap_m, x - (xw + 0.13));
            break;
          }
        }
      }
    }
    return n_bad;
  };
  WalkerConfig planned;
  WalkerConfig unplanned;
  unplanned.riser_margin_m = -1.0;
  double gap_p = 0.0;
  double gap_u = 0.0;
  double acc_p = 0.0;
  double acc_u = 0.0;
  const int bad_p = near_misses(planned, gap_p, acc_p);
  const int bad_u = near_misses(unplanned, gap_u, acc_u);
  EXPECT_GT(bad_u, 0);
  EXPECT_EQ(bad_p, 0);
  // Held back and put off, the advance is quicker: its peak acceleration grows with
  // 1 / (0.92 - advance start)^2, and the hold's bump adds its own (docs/gait.md). Measured here:
  // 60 against 35 m/s^2; a bound that catches a plan gone wild.
  EXPECT_LE(acc_p, 2.0 * acc_u);
  std::printf(
      "[ figure   ] toe within 1 cm of a riser below its top: %d ms without the plan (nearest %.3f m "
      "past the toe), %d with; peak swing acceleration %.1f vs %.1f m/s^2\n",
      bad_u, gap_u, bad_p, acc_p, acc_u);
}

TEST(Walker, StanceWrenchIsTheGaitWrenchRotatedByThePlatform) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  cfg.start_ramp_s = 0.0;
  cfg.transition_s = 0.0;
  Walker w(cfg, g);
  // Hand rotation: Rz(10 deg) Ry(-3 deg) Rx(5 deg), written out element by element.
  const double a = 5.0 * M_PI / 180.0, b = -3.0 * M_PI / 180.0, c = 10.0 * M_PI / 180.0;
  Mat3 Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  Ry << std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b);
  Rz << std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c), 0, 0, 0, 1;
  const Mat3 Q = Rz * Ry * Rx;
  std::array<PlatformKinematics, 2> pk{};
  for (auto& p : pk) {
    p.pose.p = Vec3(0.1, 0.0, kGround);
    p.pose.Q = Q;
  }
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation() = Vec3(3.0, 0.5, -kGround);
  int checked = 0;
  for (int i = 0; i < 1200; ++i) {
    const double t = i * 1e-3;
    const WalkerOutput o = w.step(t, pk, wfl, flat, 1e-3);
    for (int k = 0; k < 2; ++k) {
      if (!o.foot[static_cast<std::size_t>(k)].stance) continue;
      const double u = g.double_support_start_s() + t;
      const Wrench h = g.h_a_PF(k, u);
      Wrench want;
      want << Q * h.head<3>(), Q * h.tail<3>();
      const Wrench& got = o.foot[static_cast<std::size_t>(k)].wrench_G;
      ASSERT_LT((got - want).norm(), 1e-9 * (1.0 + want.norm())) << "t " << t << " foot " << k;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

// GIVEN a stance foot whose platform is h above the ground it expects WHEN the walker steps
// THEN its wrench is the gait's scaled by the leg's unloading, 1 - K (h - tol) / push clamped to
// [0, 1] (by hand): full on the ground and within the tolerance, zero once the leg is extended
// past its preload, so a foot thrown off the floor does not push the platform back down.
TEST(Walker, AStanceLegUnloadsWhenTheSoleIsAboveTheGround) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  cfg.start_ramp_s = 0.0;
  cfg.transition_s = 0.0;
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation() = Vec3(0.0, 0.0, -kGround);
  for (double h : {0.0, 0.002, 0.004, 0.01, 0.05}) {
    Walker w(cfg, g);
    std::array<PlatformKinematics, 2> pk{};
    for (auto& p : pk) p.pose.p = Vec3(0.1, 0.0, kGround + h);
    int checked = 0, unloaded = 0;
    for (int i = 0; i < 1200; ++i) {
      const double t = i * 1e-3;
      const WalkerOutput o = w.step(t, pk, wfl, flat, 1e-3);
      for (int k = 0; k < 2; ++k) {
        const FootOutput& f = o.foot[static_cast<std::size_t>(k)];
        if (!f.stance) continue;
        const Wrench gait = g.h_a_PF(k, g.double_support_start_s() + t);
        const double push = std::max(-gait(2), 1.0);
        const double c = std::clamp(1.0 - cfg.leg_K_N_m * std::max(h - cfg.leg_contact_tol_m, 0.0) / push, 0.0, 1.0);
        ASSERT_LT((f.wrench_G - c * gait).norm(), 1e-9 * (1.0 + gait.norm())) << "h " << h << " t " << t;
        EXPECT_NEAR(f.leg_contact, c, 1e-12);
        ++checked;
        if (c < 1.0) ++unloaded;
      }
    }
    EXPECT_GT(checked, 1000);
    if (h <= cfg.leg_contact_tol_m) {
      EXPECT_EQ(unloaded, 0) << h;
    }
    if (h >= 0.05) {
      EXPECT_EQ(unloaded, checked) << h;  // 30 kN/m x 48 mm is above any gait force
    }
  }
}

// GIVEN a level stance sole across the top of a 10 deg slope (a convex kink 5 cm ahead of its
// centre) WHEN the walker steps THEN the ground it expects is the plateau's, where the sole's
// front rests on the kink (by hand: the centre's ground is 5 cm x tan 10 deg lower), and a sole
// standing there has its full gait wrench: the leg does not unload over the lower centre.
TEST(Walker, ASoleAcrossAConvexKinkRestsOnItsHighestGround) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  cfg.start_ramp_s = 0.0;
  cfg.transition_s = 0.0;
  const double a = 10.0 * M_PI / 180.0, H = 0.1, kink = 0.15;
  auto top = [=](double x, double) { return x < kink ? H + std::tan(a) * (x - kink) : H; };
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation() = Vec3(0.0, 0.0, -kGround);
  Walker w(cfg, g);
  std::array<PlatformKinematics, 2> pk{};
  for (auto& p : pk) p.pose.p = Vec3(0.1, 0.0, kGround + H);
  int checked = 0;
  for (int i = 0; i < 1200; ++i) {
    const double t = i * 1e-3;
    const WalkerOutput o = w.step(t, pk, wfl, top, 1e-3);
    for (int k = 0; k < 2; ++k) {
      const FootOutput& f = o.foot[static_cast<std::size_t>(k)];
      if (!f.stance) continue;
      EXPECT_NEAR(f.ground_z_G, kGround + H, 1e-9);
      EXPECT_EQ(f.leg_contact, 1.0);
      const Wrench gait = g.h_a_PF(k, g.double_support_start_s() + t);
      ASSERT_LT((f.wrench_G - gait).norm(), 1e-9 * (1.0 + gait.norm())) << t;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(H - top(0.1, 0.0), 0.05 * std::tan(a) - 1e-12);  // the centre's own ground is lower
}

// GIVEN a stance sole on a stair's tread whose toe has drifted 3 cm over the next riser (the
// platform carried back slower than the world moves; recorded in the SIL walk) THEN its expected
// ground is still its tread, not the next step 0.15 m up: the support rule does not lift the
// loaded plate toward it, and the gait's wrench is applied. The same sole landing (in swing) is
// planned on the highest ground under it, as before.
TEST(Walker, AStanceSoleWhoseToeDriftsOverTheNextRiserKeepsItsTreadAsItsGround) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  cfg.start_ramp_s = 0.0;
  cfg.transition_s = 0.0;
  const double riser_x = 0.1 + 0.13 - 0.03;  // the sole's toe (x + 0.13) 3 cm past it
  auto stairs = [=](double x, double) { return x < riser_x ? 0.15 : 0.30; };
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation() = Vec3(0.0, 0.0, -kGround);
  Walker w(cfg, g);
  std::array<PlatformKinematics, 2> pk{};
  for (auto& p : pk) p.pose.p = Vec3(0.1, 0.0, kGround + 0.15);
  int checked = 0;
  for (int i = 0; i < 1200; ++i) {
    const double t = i * 1e-3;
    const WalkerOutput o = w.step(t, pk, wfl, stairs, 1e-3);
    for (int k = 0; k < 2; ++k) {
      const FootOutput& f = o.foot[static_cast<std::size_t>(k)];
      if (!f.stance || f.phase_since_s < 2e-3) continue;
      EXPECT_NEAR(f.ground_z_G, kGround + 0.15, 1e-9) << t;
      EXPECT_EQ(f.support, 1.0) << t;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

namespace {
// The swing's last desired orientation before each landing of either foot, over `periods`, with
// the landing's world x.
struct Landing {
  Mat3 Q;
  double world_x;
};
std::vector<Landing> landing_orientations(const TerrainHeight& terrain, double periods,
                                          const WalkerConfig& cfg = WalkerConfig{}) {
  PerfectRig rig(file_source(), cfg, terrain);
  std::vector<Landing> out;
  std::array<Landing, 2> last{Landing{Mat3::Identity(), 0.0}, Landing{Mat3::Identity(), 0.0}};
  std::array<bool, 2> in_swing{false, false};
  const int n = static_cast<int>(std::lround(periods * rig.gait.period_s() / rig.dt));
  for (int i = 0; i < n; ++i) {
    const WalkerOutput o = rig.step();
    for (std::size_t k = 0; k < 2; ++k) {
      const bool sw = !o.foot[k].stance;
      if (sw) last[k] = Landing{o.foot[k].desired.Q, rig.pk[k].pose.p.x() + rig.wfl.translation().x()};
      if (!sw && in_swing[k]) out.push_back(last[k]);
      in_swing[k] = sw;
    }
  }
  return out;
}
}  // namespace

// GIVEN a 4 deg incline WHEN the feet swing THEN each lands flat on it: the sole's normal is the
// incline's, (-sin 4 deg, 0, cos 4 deg), by hand. GIVEN a stair edge under the landing sole (a
// height step, not an incline) THEN the foot lands level.
TEST(Walker, TheSoleLandsFlatOnASlopeAndLevelOverAStairEdge) {
  const double a = 4.0 * M_PI / 180.0;
  const auto slope = landing_orientations([a](double x, double) { return std::tan(a) * x; }, 4.0);
  ASSERT_GE(slope.size(), 4U);
  const Vec3 n(-std::sin(a), 0.0, std::cos(a));
  for (const Landing& l : slope) EXPECT_LT(std::acos(std::min(1.0, l.Q.col(2).dot(n))), 1e-3);
  // Stairs of 0.15 m every 0.3 m: a 0.26 m sole spans at most one edge; some landings straddle one
  // (footholds off: a 0.3 m tread has no room for the sole and its margins anyway).
  auto stair = [](double x, double) { return 0.15 * std::floor(x / 0.3); };
  WalkerConfig no_footholds;
  no_footholds.foothold_max_shift_m = 0.0;
  const auto stairs = landing_orientations(stair, 6.0, no_footholds);
  ASSERT_GE(stairs.size(), 4U);
  int straddling = 0;
  for (const Landing& l : stairs) {
    EXPECT_GT(l.Q.col(2).z(), 1.0 - 1e-9) << l.world_x;
    if (stair(l.world_x + 0.13, 0.0) != stair(l.world_x - 0.13, 0.0)) ++straddling;
  }
  EXPECT_GT(straddling, 0);
}

// GIVEN the demo's stairs (0.15 m rise, 0.60 m treads) WHEN the walker climbs them THEN every sole
// lands on one tread, the whole 0.26 m of it, as a person places a foot on stairs; the same walk
// without footholds lands across a nosing (the oracle that the stairs do test the rule).
TEST(Walker, OnStairsEverySoleLandsOnOneTreadNotAcrossANosing) {
  auto stair = [](double x, double) { return 0.15 * std::clamp(std::floor(x / 0.6), 0.0, 40.0); };
  auto straddles = [&](const std::vector<Landing>& ls) {
    int n = 0;
    for (const Landing& l : ls) n += stair(l.world_x + 0.13, 0.0) != stair(l.world_x - 0.13, 0.0) ? 1 : 0;
    return n;
  };
  WalkerConfig off;
  off.foothold_max_shift_m = 0.0;
  const auto plain = landing_orientations(stair, 8.0, off);
  const auto placed = landing_orientations(stair, 8.0);
  ASSERT_GE(placed.size(), 10U);
  EXPECT_GT(straddles(plain), 0);
  EXPECT_EQ(straddles(placed), 0);
  std::printf("[ figure   ] %zu landings on 0.6 m treads: %d across a nosing without footholds, %d with\n",
              placed.size(), straddles(plain), straddles(placed));
}

TEST(Walker, LegImpedanceIsStiffnessTimesError) {
  const Vec3 K(3000, 2000, 1000), D(150, 100, 50), Kr(60, 40, 20), Dr(2, 3, 4);
  PlatformKinematics act;
  act.pose.p = Vec3(0.2, 0.1, 0.7);
  act.v_G = Vec3(0.5, -0.2, 0.1);
  act.w_G = Vec3(0.3, 0.0, -0.1);
  Pose des;
  des.p = act.pose.p + Vec3(0.01, -0.02, 0.03);
  des.Q = Eigen::AngleAxisd(0.1, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 v_d(0.4, 0.0, 0.0), w_d(0.0, 0.0, 0.0);
  const Wrench w = Walker::impedance(K, D, Kr, Dr, des, v_d, w_d, act);
  // Hand numbers: 3000*0.01 + 150*(-0.1) = 15; 2000*(-0.02) + 100*0.2 = -20; 1000*0.03 - 50*0.1 = 25.
  EXPECT_NEAR(w(0), 15.0, 1e-9);
  EXPECT_NEAR(w(1), -20.0, 1e-9);
  EXPECT_NEAR(w(2), 25.0, 1e-9);
  // 0.1 rad about z: 20*0.1 + 4*0.1 = 2.4; about x: -2*0.3.
  EXPECT_NEAR(w(3), -0.6, 1e-9);
  EXPECT_NEAR(w(4), 0.0, 1e-9);
  EXPECT_NEAR(w(5), 2.4, 1e-9);
  // Finite differences: d(force)/d(position) = -K, d(moment)/d(small rotation) = -Kr.
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    PlatformKinematics p1 = act, p2 = act;
    p1.pose.p(i) += h;
    p2.pose.p(i) -= h;
    const Wrench dF =
        (Walker::impedance(K, D, Kr, Dr, des, v_d, w_d, p1) - Walker::impedance(K, D, Kr, Dr, des, v_d, w_d, p2)) /
        (2 * h);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(dF(j), i == j ? -K(i) : 0.0, 1e-4);
    Pose d0 = des;
    d0.Q = Mat3::Identity();
    PlatformKinematics r1 = act, r2 = act;
    r1.pose.Q = cdli::mech::rotvec_exp(Vec3::Unit(i) * h);
    r2.pose.Q = cdli::mech::rotvec_exp(-Vec3::Unit(i) * h);
    const Wrench dM =
        (Walker::impedance(K, D, Kr, Dr, d0, v_d, w_d, r1) - Walker::impedance(K, D, Kr, Dr, d0, v_d, w_d, r2)) /
        (2 * h);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(dM(3 + j), i == j ? -Kr(i) : 0.0, 1e-4);
  }
}

TEST(Walker, TransitionsHaveNoWrenchStepAboveTheGaitFilesOwn) {
  // A second walker drives a platform that follows the perfect rig through a critically damped
  // 8 Hz second-order lag (continuous velocity, as a real platform), so its swing impedance
  // works against a real tracking error.
  const GaitSource g = file_source();
  WalkerConfig cfg;
  // The lagged platform is above the ground after a landing; the leg's unloading there (its own
  // stiffness times the platform's speed per step) is tested on its own below.
  cfg.leg_K_N_m = 0.0;
  Walker w(cfg, g);
  PerfectRig rig(g, cfg, flat);
  const double dt = 1e-3;
  double own = 0.0;
  for (int f = 0; f < 2; ++f) {
    Wrench prev = g.h_a_PF(f, 0.0);
    for (double u = dt; u < g.period_s(); u += dt) {
      own = std::max(own, (g.h_a_PF(f, u) - prev).norm());
      prev = g.h_a_PF(f, u);
    }
  }
  std::array<PlatformKinematics, 2> lag = rig.pk;
  const double om = 2.0 * M_PI * 8.0;
  std::array<Wrench, 2> prev{Wrench::Zero(), Wrench::Zero()};
  double worst = 0.0, worst_switch = 0.0, swing_max = 0.0;
  std::array<bool, 2> prev_stance{true, true};
  const int n = static_cast<int>(std::lround(4.0 * g.period_s() / dt));
  for (int i = 0; i < n; ++i) {
    const WalkerOutput o = w.step(rig.t, lag, rig.wfl, flat, dt);
    (void)rig.step();
    for (std::size_t k = 0; k < 2; ++k) {
      const Vec3 acc = om * om * (rig.pk[k].pose.p - lag[k].pose.p) - 2.0 * om * lag[k].v_G;
      lag[k].v_G += acc * dt;
      lag[k].pose.p += lag[k].v_G * dt;
      lag[k].pose.Q = rig.pk[k].pose.Q;
      lag[k].w_G = rig.pk[k].w_G;
    }
    if (rig.t > cfg.start_ramp_s + 0.01) {
      for (std::size_t k = 0; k < 2; ++k) {
        const double d = (o.foot[k].wrench_G - prev[k]).norm();
        worst = std::max(worst, d);
        if (o.foot[k].stance != prev_stance[k]) worst_switch = std::max(worst_switch, d);
        if (!o.foot[k].stance) swing_max = std::max(swing_max, o.foot[k].wrench_G.head<3>().norm());
      }
    }
    for (std::size_t k = 0; k < 2; ++k) {
      prev[k] = o.foot[k].wrench_G;
      prev_stance[k] = o.foot[k].stance;
    }
  }
  EXPECT_GT(swing_max, 20.0);  // the lag makes a real swing force
  EXPECT_LE(worst_switch, own * (1.0 + 1e-9));
  EXPECT_LE(worst, own * (1.0 + 1e-9));  // in stance the gait itself sets the largest step
}

TEST(Walker, LoopedWalkHasContinuousPhasesOver60s) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  PerfectRig rig(g, cfg, flat);
  const double dur = quick() ? 10.0 : 60.0;
  const int n = static_cast<int>(std::lround(dur / rig.dt));
  std::array<int, 2> strikes{0, 0};
  std::array<bool, 2> prev{true, true};
  std::array<double, 2> since{0.0, 0.0};
  double max_z = 0.0, min_z = 1e9;
  for (int i = 0; i < n; ++i) {
    const WalkerOutput o = rig.step();
    ASSERT_FALSE(o.bad_input);
    for (std::size_t k = 0; k < 2; ++k) {
      const FootOutput& f = o.foot[k];
      ASSERT_TRUE(f.wrench_G.allFinite());
      if (i > 0) {
        if (f.stance == prev[k]) {
          ASSERT_NEAR(f.phase_since_s - since[k], rig.dt, 1e-6) << "t " << rig.t;
        } else {
          ASSERT_LT(f.phase_since_s, rig.dt + 1e-9);
          if (f.stance) ++strikes[k];
        }
      }
      prev[k] = f.stance;
      since[k] = f.phase_since_s;
      max_z = std::max(max_z, rig.pk[k].pose.p.z());
      min_z = std::min(min_z, rig.pk[k].pose.p.z());
    }
  }
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(strikes[static_cast<std::size_t>(k)], dur / g.period_s(), 1.0);
  // Every stride the same: the feet stay between the floor and the swing apex, and the avatar
  // advanced at the gait's speed.
  EXPECT_NEAR(min_z, kGround, 1e-6);
  EXPECT_NEAR(max_z, kGround + cfg.clearance_m, 1e-6);
  EXPECT_NEAR(rig.walker.step(rig.t, rig.pk, rig.wfl, flat, rig.dt).intended_advance_m, g.speed_m_s() * rig.t, 1e-9);
}

TEST(Walker, AFootWithNothingUnderItDoesNotPushThePlatformAway) {
  // A free 3 kg platform (gravity, no cables, no ground) under the stance wrench: with the
  // support rule it is caught near the expected ground; without it (sink_start huge) it is
  // pushed down by the body weight and falls far. Semi-implicit Euler at 1 kHz.
  const GaitSource g = file_source();
  auto fall = [&](bool rule) {
    WalkerConfig cfg;
    cfg.start_ramp_s = 0.0;
    if (!rule) cfg.sink_start_m = cfg.sink_full_m = 1e9;
    Walker w(cfg, g);
    std::array<PlatformKinematics, 2> pk{};
    pk[0].pose.p = Vec3(0.1, 0.1, kGround);
    pk[1].pose.p = Vec3(0.3, -0.1, kGround);
    Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
    wfl.translation().z() = -kGround;
    double deepest = 0.0;
    const double m = 3.0, dt = 1e-3;
    // The right foot's stance from its heel strike (t = 0): 0.8 s with nothing under it.
    for (int i = 0; i < 750; ++i) {
      const WalkerOutput o = w.step(i * dt, pk, wfl, flat, dt);
      EXPECT_TRUE(o.foot[1].stance);
      const double fz = o.foot[1].wrench_G(2) - m * kG;
      pk[1].v_G.z() += fz / m * dt;
      pk[1].pose.p.z() += pk[1].v_G.z() * dt;
      deepest = std::max(deepest, kGround - pk[1].pose.p.z());
    }
    return deepest;
  };
  const double with_rule = fall(true);
  const double without = fall(false);
  EXPECT_LT(with_rule, 0.2);   // caught within sink_full + the overshoot
  EXPECT_GT(with_rule, 0.05);  // it does sink: the rule starts at sink_start
  EXPECT_GT(without, 10.0);
}

TEST(Walker, BadInputsGiveAZeroWrenchAndAFlag) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  Walker w(cfg, g);
  std::array<PlatformKinematics, 2> pk{};
  pk[0].pose.p = Vec3(0.1, 0.1, kGround);
  pk[1].pose.p = Vec3(0.3, -0.1, kGround);
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation().z() = -kGround;
  (void)w.step(0.6, pk, wfl, flat, 1e-3);
  const double nan = std::nan("");
  // NaN position of foot 0: its wrench is zero and flagged, foot 1 carries on.
  auto bad = pk;
  bad[0].pose.p.x() = nan;
  WalkerOutput o = w.step(0.601, bad, wfl, flat, 1e-3);
  EXPECT_TRUE(o.bad_input);
  EXPECT_TRUE(o.foot[0].bad_input);
  EXPECT_EQ(o.foot[0].wrench_G, Wrench::Zero());
  EXPECT_FALSE(o.foot[1].bad_input);
  EXPECT_TRUE(o.foot[1].wrench_G.allFinite());
  EXPECT_GT(o.foot[1].wrench_G.norm(), 100.0);
  // Not a rotation; a NaN twist.
  bad = pk;
  bad[1].pose.Q(0, 0) = 2.0;
  bad[0].w_G.y() = nan;
  o = w.step(0.602, bad, wfl, flat, 1e-3);
  EXPECT_TRUE(o.foot[0].bad_input && o.foot[1].bad_input);
  EXPECT_EQ(o.foot[0].wrench_G, Wrench::Zero());
  EXPECT_EQ(o.foot[1].wrench_G, Wrench::Zero());
  // A NaN transform, a NaN time, a zero dt, an empty terrain: both feet zero.
  Eigen::Isometry3d bad_wfl = wfl;
  bad_wfl.translation().x() = nan;
  for (int c = 0; c < 4; ++c) {
    o = c == 0   ? w.step(0.603, pk, bad_wfl, flat, 1e-3)
        : c == 1 ? w.step(nan, pk, wfl, flat, 1e-3)
        : c == 2 ? w.step(0.603, pk, wfl, flat, 0.0)
                 : w.step(0.603, pk, wfl, TerrainHeight{}, 1e-3);
    EXPECT_TRUE(o.bad_input) << c;
    EXPECT_EQ(o.foot[0].wrench_G, Wrench::Zero()) << c;
    EXPECT_EQ(o.foot[1].wrench_G, Wrench::Zero()) << c;
  }
  EXPECT_EQ(w.rejected_inputs(), 6U);
  // A terrain that answers NaN: the last good ground is held and said so.
  o = w.step(
      0.604, pk, wfl, [](double, double) { return std::nan(""); }, 1e-3);
  EXPECT_TRUE(o.foot[1].terrain_held);
  EXPECT_NEAR(o.foot[1].ground_z_G, kGround, 1e-12);
  EXPECT_TRUE(o.foot[1].wrench_G.allFinite());
  // Good input again: normal output.
  o = w.step(0.605, pk, wfl, flat, 1e-3);
  EXPECT_FALSE(o.bad_input);
  EXPECT_GT(o.foot[1].wrench_G.norm(), 100.0);
}

TEST(Walker, DeterministicAndAllocationFree) {
  const GaitSource g = file_source();
  WalkerConfig cfg;
  auto run = [&](bool count) {
    PerfectRig rig(g, cfg, flat);
    std::vector<double> trace;
    const int n = quick() ? 1500 : 5000;
    trace.reserve(static_cast<std::size_t>(12 * n));
    WalkerOutput o;
    if (count) g_counting = true;
    for (int i = 0; i < n; ++i) {
      o = rig.step();
      for (std::size_t k = 0; k < 2; ++k) {
        for (int j = 0; j < 6; ++j) trace.push_back(o.foot[k].wrench_G(j));
      }
    }
    g_counting = false;
    return trace;
  };
  g_allocs = 0;
  const auto a = run(true);
  EXPECT_EQ(g_allocs.load(), 0);
  const auto b = run(false);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double)));
}

TEST(Walker, FromMachineCentresTheHipAndKeepsTheFeetApart) {
  cdli::mech::Machine m;
  const std::string err = cdli::mech::load_machine_file(cdli::mech::default_config_path(), m);
  ASSERT_TRUE(err.empty()) << err;
  const WalkerConfig c = WalkerConfig::from_machine(m);
  const auto& ws = m.platform[0].ws;
  EXPECT_NEAR(c.hip_G.x(), 0.5 * (ws.lo.x() + ws.hi.x()), 1e-12);
  EXPECT_NEAR(c.hip_G.y(), 0.5 * (ws.lo.y() + ws.hi.y()), 1e-12);
  EXPECT_GT(c.foot_y_G[0], c.foot_y_G[1]);  // left on +y
  // The two bounding boxes (+-0.06 m wide) keep the configured gap.
  const double gap = (c.foot_y_G[0] - c.foot_y_G[1]) - 2.0 * 0.06;
  EXPECT_GE(gap, m.min_platform_gap_m);
  for (double y : c.foot_y_G) {
    EXPECT_GT(y - 0.06, ws.lo.y());
    EXPECT_LT(y + 0.06, ws.hi.y());
  }
}

// GIVEN an avatar that has drifted off the line it started on (the world moved sideways under
// the lab) WHEN the walker lands its next steps THEN it steps back toward the line: each landing
// moves sideways in the lab by steer_gain x the offset, at most steer_max_m; with steer_gain 0 it
// lands on its foot line as before.
TEST(Walker, AnAvatarOffItsStartLineStepsBackTowardIt) {
  for (const double offset_m : {0.1, 0.3, -0.3}) {
    for (const double gain : {0.0, 0.2}) {
      WalkerConfig cfg;
      cfg.steer_gain = gain;
      PerfectRig rig(file_source(), cfg, flat);
      (void)rig.step();  // the start line: the avatar's position now
      rig.wfl.translation().y() += offset_m;
      std::array<bool, 2> in_swing{false, false};
      std::array<double, 2> land_y{std::nan(""), std::nan("")};
      const int n = static_cast<int>(std::lround(2.0 * rig.gait.period_s() / rig.dt));
      for (int i = 0; i < n; ++i) {
        const auto before = rig.pk;
        const WalkerOutput o = rig.step();
        for (std::size_t k = 0; k < 2; ++k) {
          if (o.foot[k].stance && in_swing[k]) land_y[k] = before[k].pose.p.y();
          in_swing[k] = !o.foot[k].stance;
        }
      }
      const double expect = std::clamp(-gain * offset_m, -cfg.steer_max_m, cfg.steer_max_m);
      for (std::size_t k = 0; k < 2; ++k) {
        ASSERT_TRUE(std::isfinite(land_y[k])) << k;
        EXPECT_NEAR(land_y[k] - cfg.foot_y_G[k], expect, 1e-6)
            << "foot " << k << " offset " << offset_m << " gain " << gain;
      }
    }
  }
}
