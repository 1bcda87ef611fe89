// SPDX-License-Identifier: Apache-2.0
// cdli-walker-plot: the walker on a kinematic platform, for docs/gait.md. The platform follows
// the walker's desired foot pose through a critically damped 20 Hz lag (a stand-in for a
// transparent platform under null-force control) in swing, and is carried back at the gait's
// speed (the washout) in stance. Writes the foot trajectory and its wrench over a 0.15 m stair.
//
//   cdli-walker-plot [--gait FILE | --param SPEED CADENCE] [--out DIR]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cdli/sim/gait_source.hpp"
#include "cdli/sim/walker.hpp"
#include "plot.hpp"

using namespace cdli::sim;
using cdli::mech::Vec3;

int main(int argc, char** argv) {
  std::string gait_path = CDLI_GAIT_FILE;
  std::string out = ".";
  bool param = false;
  ParametricGaitParams pp;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--gait" && i + 1 < argc) {
      gait_path = argv[++i];
    } else if (a == "--param" && i + 2 < argc) {
      param = true;
      pp.speed_m_s = std::atof(argv[++i]);
      pp.cadence_steps_min = std::atof(argv[++i]);
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else {
      std::fprintf(stderr, "usage: cdli-walker-plot [--gait FILE | --param SPEED CADENCE] [--out DIR]\n");
      return 2;
    }
  }
  std::string err;
  std::optional<GaitSource> g;
  if (param) {
    g = GaitSource::parametric(pp, err);
  } else {
    GaitFileOptions o;
    o.path = gait_path;
    g = GaitSource::from_file(o, err);
  }
  if (!g) {
    std::fprintf(stderr, "cdli-walker-plot: %s\n", err.c_str());
    return 1;
  }
  const double v = g->speed_m_s();
  std::printf("gait: period %.3f s (%.1f steps/min), speed %.3f m/s, stride %.3f m, stance L %.3f s R %.3f s\n",
              g->period_s(), g->cadence_steps_min(), v, g->stride_length_m(), g->stance_s(0), g->stance_s(1));

  WalkerConfig cfg;
  Walker w(cfg, *g);
  const double ground = 0.6;  // world_from_lab = translation(0, 0, -0.6): the floor at lab z = 0.6
  // A 0.15 m stair 1.2 m ahead of the hip in the world.
  const double edge = 1.2, rise = 0.15;
  const TerrainHeight terrain = [&](double x, double) { return x >= edge ? rise : 0.0; };
  Eigen::Isometry3d wfl = Eigen::Isometry3d::Identity();
  wfl.translation() = Vec3(0.0, 0.0, -ground);
  std::array<PlatformKinematics, 2> target{}, plat{};
  const double u0 = g->double_support_start_s();
  for (std::size_t k = 0; k < 2; ++k) {
    const GaitPhase ph = g->phase(static_cast<int>(k), u0);
    const double land = cfg.hip_G.x() + 0.5 * v * g->stance_s(static_cast<int>(k));
    target[k].pose.p = Vec3(land - v * ph.since_s, cfg.foot_y_G[k], ground);
    target[k].v_G = Vec3(-v, 0.0, 0.0);
  }
  plat = target;
  const double dt = 1e-3, om = 2.0 * M_PI * 20.0;
  cdli::util::Series xz_lab, xz_world, fz, fx, gz, st, zt;
  xz_lab.title = "right foot, lab (x, z)";
  xz_world.title = "right foot, world (x, z)";
  fz.title = "F_z on the platform (N)";
  fx.title = "F_x on the platform x 5 (N)";
  gz.title = "gait F_z (N)";
  st.title = "stance (x 200)";
  zt.title = "sole z in the lab x 1000 (mm)";
  double swing_sq = 0.0, worst_step = 0.0;
  long swing_n = 0;
  cdli::mech::Wrench prev = cdli::mech::Wrench::Zero();
  const int n = static_cast<int>(std::lround(3.0 * g->period_s() / dt));
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    const WalkerOutput o = w.step(t, plat, wfl, terrain, dt);
    for (std::size_t k = 0; k < 2; ++k) {
      // Target: the walker's desired pose in swing, carried back by the belt in stance.
      if (o.foot[k].stance) {
        target[k].pose.p.x() -= v * dt;
        target[k].pose.p.z() = o.foot[k].ground_z_G;
      } else {
        target[k].pose = o.foot[k].desired;
      }
      const Vec3 acc = om * om * (target[k].pose.p - plat[k].pose.p) - 2.0 * om * plat[k].v_G;
      plat[k].v_G += acc * dt;
      plat[k].pose.p += plat[k].v_G * dt;
      plat[k].pose.Q = target[k].pose.Q;
    }
    wfl.translation().x() += v * dt;
    const FootOutput& r = o.foot[1];
    if (i > 0) worst_step = std::max(worst_step, (r.wrench_G - prev).norm());
    prev = r.wrench_G;
    if (!r.stance && t > cfg.start_ramp_s) {
      swing_sq += r.wrench_G.head<3>().squaredNorm();
      ++swing_n;
    }
    if (i % 5 == 0) {
      xz_lab.x.push_back(plat[1].pose.p.x());
      xz_lab.y.push_back(plat[1].pose.p.z());
      xz_world.x.push_back(plat[1].pose.p.x() + wfl.translation().x());
      xz_world.y.push_back(plat[1].pose.p.z() + wfl.translation().z());
      fz.x.push_back(t);
      fz.y.push_back(r.wrench_G(2));
      fx.x.push_back(t);
      fx.y.push_back(5.0 * r.wrench_G(0));
      gz.x.push_back(t);
      gz.y.push_back(r.gait_wrench_G(2));
      st.x.push_back(t);
      st.y.push_back(r.stance ? 200.0 : 0.0);
      zt.x.push_back(t);
      zt.y.push_back(1000.0 * (plat[1].pose.p.z() - ground));
    }
  }
  std::printf("right foot on the 20 Hz platform: swing force %.1f N RMS, largest wrench change %.1f N per ms\n",
              swing_n > 0 ? std::sqrt(swing_sq / static_cast<double>(swing_n)) : 0.0, worst_step);
  cdli::util::Plot traj;
  traj.title = "Right foot over a 0.15 m stair (real gait, 3 strides)";
  traj.xlabel = "x (m)";
  traj.ylabel = "z (m)";
  traj.series = {xz_lab, xz_world};
  traj.extra.push_back("set size ratio -1");
  traj.extra.push_back("set key top left");
  cdli::util::Plot wr;
  wr.title = "Right foot: the wrench it applies (G_g), the gait's, and the sole height";
  wr.xlabel = "t (s)";
  wr.ylabel = "N, mm";
  st.style = "steps";
  wr.series = {fz, gz, fx, st, zt};
  wr.extra.push_back("set key bottom left");
  for (const auto& [p, name] : {std::pair{&traj, "walker_trajectory.png"}, std::pair{&wr, "walker_wrench.png"}}) {
    const std::string e = cdli::util::render_png(*p, out + "/" + name);
    if (!e.empty()) {
      std::fprintf(stderr, "cdli-walker-plot: %s\n", e.c_str());
      return 1;
    }
    std::printf("wrote %s/%s\n", out.c_str(), name);
  }
  return 0;
}
