// SPDX-License-Identifier: Apache-2.0
// cdli-workspace: proves the shipped geometry. For each platform, on a grid of at most 5 cm and
// 5 deg (box corners and extreme orientations included), the whole design wrench set must be
// feasible with tau in [tau_min, tau_max] and no cable may touch another cable, its platform or
// the walker's leg; for sampled pairs of left/right poses whose bounding boxes are at least the
// configured gap apart, no cable may touch the other platform, its cables or its leg. Prints the
// margins, draws PNG slices, exits 1 on any infeasible or interfering sample.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/interference.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/workspace.hpp"
#include "plot.hpp"

using namespace cdli::mech;

namespace {

struct Options {
  std::string config = default_config_path();
  double step_m = 0.05;
  double step_deg = 5.0;
  long random_pairs = 200000;
  long adjacent_pairs = 200000;
  std::string png_dir;
  int threads = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  unsigned seed = 1;
  double load_scale = 1.0;    // scales the foot's design wrenches (1 = the spec)
  double min_margin_N = 0.0;  // regression mode: pass if every margin >= this
  bool regression = false;
  double walker_kg = -1.0;     // < 0: the config's design walker
  double vertical_bw = -1.0;   // < 0: the config's
  double ws_shrink = 1.0;      // the claimed region: the workspace box shrunk about its centre
  double tilt_deg = -1.0;      // < 0: the config's
  double max_step_x_m = -1.0;  // admissible pairs; < 0: from the walker's leg model
  double max_step_z_m = -1.0;
};

struct Grid {
  std::vector<double> x, y, z, ang;
};

std::vector<double> axis(double lo, double hi, double step) {
  const int n = std::max(2, static_cast<int>(std::ceil((hi - lo) / step - 1e-9)) + 1);
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = lo + (hi - lo) * i / (n - 1);
  return v;
}

struct Worst {
  double margin_N = kInf;
  Pose pose;
  Vec3 rpy_deg{Vec3::Zero()};
};

struct PlatformStats {
  long poses = 0;
  long infeasible = 0;
  long singular = 0;
  long cable_cable = 0;
  long cable_body = 0;
  long cable_leg = 0;
  double min_cc_m = kInf;
  double min_leg_m = kInf;
  Worst worst;
  Worst first_bad;
  bool have_bad = false;
  std::vector<double> margin_min_over_rot;  // per position, [ix][iy][iz]
};

void merge(PlatformStats& a, const PlatformStats& b) {
  a.poses += b.poses;
  a.infeasible += b.infeasible;
  a.singular += b.singular;
  a.cable_cable += b.cable_cable;
  a.cable_body += b.cable_body;
  a.cable_leg += b.cable_leg;
  a.min_cc_m = std::min(a.min_cc_m, b.min_cc_m);
  a.min_leg_m = std::min(a.min_leg_m, b.min_leg_m);
  if (b.worst.margin_N < a.worst.margin_N) a.worst = b.worst;
  if (b.have_bad && !a.have_bad) {
    a.first_bad = b.first_bad;
    a.have_bad = true;
  }
}

PlatformStats prove_platform(const Machine& m, const PlatformModel& pm, const Grid& g, int threads, double scale,
                             double min_margin_N) {
  DesignLoad load = design_load(m, pm);
  load.vertical_N *= scale;
  load.lift_N *= scale;
  load.shear_N *= scale;
  load.free_moment_Nm *= scale;
  const std::size_t ny = g.y.size();
  const std::size_t nz = g.z.size();
  PlatformStats total;
  total.margin_min_over_rot.assign(g.x.size() * ny * nz, kInf);
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  auto work = [&]() {
    PlatformStats st;
    std::vector<double> local(total.margin_min_over_rot.size(), kInf);
    for (std::size_t ix = next++; ix < g.x.size(); ix = next++) {
      for (std::size_t iy = 0; iy < ny; ++iy) {
        for (std::size_t iz = 0; iz < nz; ++iz) {
          double& cell = local[(ix * ny + iy) * nz + iz];
          for (double r : g.ang) {
            for (double pi : g.ang) {
              for (double yw : g.ang) {
                Pose pose;
                pose.p = Vec3(g.x[ix], g.y[iy], g.z[iz]);
                pose.Q = rpy_to_matrix(r * M_PI / 180, pi * M_PI / 180, yw * M_PI / 180);
                Kinematics k;
                ikp(pm, pose, k);
                const CapacityMargin cm = design_margin(m, pm, pose, k, load);
                const OwnInterference oi = own_interference(m, pm, pose, k);
                ++st.poses;
                cell = std::min(cell, cm.margin_N);
                const bool bad = cm.margin_N < min_margin_N || oi.any();
                if (cm.singular) ++st.singular;
                if (cm.margin_N < min_margin_N) ++st.infeasible;
                if (oi.cable_cable != 0) ++st.cable_cable;
                if (oi.cable_body != 0) ++st.cable_body;
                if (oi.cable_leg != 0) ++st.cable_leg;
                st.min_cc_m = std::min(st.min_cc_m, oi.min_cable_cable_m);
                st.min_leg_m = std::min(st.min_leg_m, oi.min_cable_leg_m);
                if (cm.margin_N < st.worst.margin_N) st.worst = Worst{cm.margin_N, pose, Vec3(r, pi, yw)};
                if (bad && !st.have_bad) {
                  st.first_bad = Worst{cm.margin_N, pose, Vec3(r, pi, yw)};
                  st.have_bad = true;
                }
              }
            }
          }
        }
      }
    }
    const std::lock_guard<std::mutex> lock(mu);
    merge(total, st);
    for (std::size_t i = 0; i < local.size(); ++i) {
      total.margin_min_over_rot[i] = std::min(total.margin_min_over_rot[i], local[i]);
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  return total;
}

// Left-right pairs. The claimed set (the admissible pairs): the two bounding boxes at least the
// gap apart *across* (the left box on the left of the right one by >= the gap: the feet do not
// cross; the safety manager holds this with a soft wall) and the feet within the walker's reach of
// each other (|dx| <= max_step_x_m, |dz| <= max_step_z_m, from the leg model: both hips on one
// pelvis). On every admissible pair, a cable that touches the other platform, its cables or its
// leg is flagged (seed (3): tau_max = tau_min) and the pose must stay wrench-feasible for the
// whole design set with the flagged cables at tau_min. The full set (any pair with the boxes >=
// the gap apart along any axis) is reported for information.
struct PairStats {
  long sampled = 0;
  long full_set = 0;  // gap >= min gap along any axis
  long full_interfering = 0;
  long admissible = 0;
  long adm_interfering = 0;  // flagged cables, feasible without them
  long adm_infeasible = 0;   // flagged cables and not feasible at tau_min: FAIL
  long max_flagged = 0;      // most cables flagged on one platform
  double min_flagged_margin_N = kInf;
  double min_cc_m = kInf;
  double min_leg_m = kInf;
  Pose bad_l, bad_r;
  double bad_margin_N = 0.0;
  bool have_bad = false;
};

void merge(PairStats& a, const PairStats& b) {
  a.sampled += b.sampled;
  a.full_set += b.full_set;
  a.full_interfering += b.full_interfering;
  a.admissible += b.admissible;
  a.adm_interfering += b.adm_interfering;
  a.adm_infeasible += b.adm_infeasible;
  a.max_flagged = std::max(a.max_flagged, b.max_flagged);
  a.min_flagged_margin_N = std::min(a.min_flagged_margin_N, b.min_flagged_margin_N);
  a.min_cc_m = std::min(a.min_cc_m, b.min_cc_m);
  a.min_leg_m = std::min(a.min_leg_m, b.min_leg_m);
  if (b.have_bad && !a.have_bad) {
    a.bad_l = b.bad_l;
    a.bad_r = b.bad_r;
    a.bad_margin_N = b.bad_margin_N;
    a.have_bad = true;
  }
}

Pose random_pose(std::mt19937_64& rng, const PlatformModel& pm) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Pose p;
  for (int i = 0; i < 3; ++i) p.p(i) = pm.ws.lo(i) + u(rng) * (pm.ws.hi(i) - pm.ws.lo(i));
  const double t = pm.ws_tilt_rad;
  p.Q = rpy_to_matrix((2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t);
  return p;
}

bool in_ws(const PlatformModel& pm, const Vec3& p) {
  return (p.array() >= pm.ws.lo.array()).all() && (p.array() <= pm.ws.hi.array()).all();
}

struct PairSet {
  double max_step_x_m = 0.0;
  double max_step_z_m = 0.0;
};

bool admissible(const Machine& m, const PairSet& ps, const Pose& l, const Pose& r) {
  const Aabb bl = world_aabb(l, m.platform[0].bounds_PF());
  const Aabb br = world_aabb(r, m.platform[1].bounds_PF());
  return bl.lo.y() - br.hi.y() >= m.min_platform_gap_m && std::fabs(l.p.x() - r.p.x()) <= ps.max_step_x_m &&
         std::fabs(l.p.z() - r.p.z()) <= ps.max_step_z_m;
}

void check_pair(const Machine& m, const PairSet& set, const DesignLoad (&load)[2], double min_margin_N, const Pose& l,
                const Pose& r, PairStats& st) {
  ++st.sampled;
  Kinematics kl;
  Kinematics kr;
  ikp(m.platform[0], l, kl);
  ikp(m.platform[1], r, kr);
  const PairInterference pi = pair_interference(m, l, kl, r, kr);
  if (pi.gap_m < m.min_platform_gap_m) return;
  ++st.full_set;
  if (pi.any()) ++st.full_interfering;
  if (!admissible(m, set, l, r)) return;
  ++st.admissible;
  st.min_cc_m = std::min(st.min_cc_m, pi.min_cable_cable_m);
  st.min_leg_m = std::min(st.min_leg_m, pi.min_cable_leg_m);
  if (!pi.any()) return;
  ++st.adm_interfering;
  st.max_flagged = std::max<long>(st.max_flagged, std::max(std::popcount(static_cast<unsigned>(pi.left_flags)),
                                                           std::popcount(static_cast<unsigned>(pi.right_flags))));
  double worst = kInf;
  if (pi.left_flags != 0) {
    worst = std::min(worst, design_margin_flagged(m, m.platform[0], l, kl, load[0], pi.left_flags).margin_N);
  }
  if (pi.right_flags != 0) {
    worst = std::min(worst, design_margin_flagged(m, m.platform[1], r, kr, load[1], pi.right_flags).margin_N);
  }
  st.min_flagged_margin_N = std::min(st.min_flagged_margin_N, worst);
  if (worst < min_margin_N) {
    ++st.adm_infeasible;
    if (!st.have_bad) {
      st.bad_l = l;
      st.bad_r = r;
      st.bad_margin_N = worst;
      st.have_bad = true;
    }
  }
}

PairStats prove_pairs(const Machine& m, const PairSet& set, long random_pairs, long adjacent_pairs, double scale,
                      double min_margin_N, unsigned seed, int threads) {
  DesignLoad load[2] = {design_load(m, m.platform[0]), design_load(m, m.platform[1])};
  for (DesignLoad& d : load) {
    d.vertical_N *= scale;
    d.lift_N *= scale;
    d.shear_N *= scale;
    d.free_moment_Nm *= scale;
  }
  const PlatformModel& L = m.platform[0];
  const PlatformModel& R = m.platform[1];
  PairStats total;
  std::mutex mu;
  auto work = [&](int t) {
    PairStats st;
    std::mt19937_64 rng(seed * 1000003ULL + static_cast<unsigned>(t));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (long i = t; i < random_pairs; i += threads)
      check_pair(m, set, load, min_margin_N, random_pose(rng, L), random_pose(rng, R), st);
    // Adjacent pairs: the right box just beyond the gap from the left one, across (admissible
    // when within reach) or along x or z (the full set), where interference is likeliest.
    for (long i = t; i < adjacent_pairs; i += threads) {
      const Pose l = random_pose(rng, L);
      Pose r = random_pose(rng, R);
      if (u(rng) < 0.5) {
        r.p.x() = l.p.x() + set.max_step_x_m * (2 * u(rng) - 1);
        r.p.z() = l.p.z() + set.max_step_z_m * (2 * u(rng) - 1);
      }
      const Aabb bl = world_aabb(l, L.bounds_PF());
      const Aabb br = world_aabb(r, R.bounds_PF());
      const double v = u(rng);
      const int ax = v < 0.6 ? 1 : (v < 0.8 ? 0 : 2);
      const double gap = m.min_platform_gap_m + 0.02 * u(rng);
      if (ax == 1 || u(rng) < 0.5) {
        r.p(ax) += bl.lo(ax) - gap - br.hi(ax);
      } else {
        r.p(ax) += bl.hi(ax) + gap - br.lo(ax);
      }
      if (!in_ws(R, r.p)) {
        i -= threads;  // resample so that the count is of valid adjacent pairs
        continue;
      }
      check_pair(m, set, load, min_margin_N, l, r, st);
    }
    const std::lock_guard<std::mutex> lock(mu);
    merge(total, st);
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) pool.emplace_back(work, t);
  for (auto& t : pool) t.join();
  return total;
}

std::string fmt_pose(const Pose& p) {
  const Vec3 e = p.Q.eulerAngles(2, 1, 0) * (180 / M_PI);
  char b[160];
  std::snprintf(b, sizeof b, "p=(%.3f, %.3f, %.3f) m, zyx=(%.1f, %.1f, %.1f) deg", p.p.x(), p.p.y(), p.p.z(), e(0),
                e(1), e(2));
  return b;
}

std::string draw(const std::string& dir, const std::string& name, const PlatformStats& st, const Grid& g, bool xz,
                 double tilt_deg) {
  cdli::util::Plot plot;
  cdli::util::Series s;
  s.title = "margin";
  s.style = "image";
  const std::size_t ny = g.y.size();
  const std::size_t nz = g.z.size();
  // xz: worst over y and orientations; xy: worst over z and orientations.
  for (std::size_t ix = 0; ix < g.x.size(); ++ix) {
    const std::size_t n2 = xz ? nz : ny;
    for (std::size_t j = 0; j < n2; ++j) {
      double worst = kInf;
      const std::size_t n3 = xz ? ny : nz;
      for (std::size_t k = 0; k < n3; ++k) {
        const std::size_t iy = xz ? k : j;
        const std::size_t iz = xz ? j : k;
        worst = std::min(worst, st.margin_min_over_rot[(ix * ny + iy) * nz + iz]);
      }
      s.x.push_back(g.x[ix]);
      s.y.push_back(xz ? g.z[j] : g.y[j]);
      s.z.push_back(worst);
    }
  }
  plot.series.push_back(s);
  char tilt[32];
  std::snprintf(tilt, sizeof tilt, "+-%.0f deg", tilt_deg);
  plot.title = name + " platform: tension margin (N) for the checked load, worst over " + std::string(xz ? "y" : "z") +
               " and all orientations (" + tilt + "); feasible where > 0";
  plot.xlabel = "x (m)";
  plot.ylabel = xz ? "z (m)" : "y (m)";
  plot.width_px = 1000;
  plot.height_px = xz ? 560 : 420;
  plot.extra = {"set palette defined (-200 'red', 0 'white', 1000 'blue')", "set cbrange [-200:1000]",
                "set cblabel 'margin (N)'", "set size ratio -1", "unset key"};
  plot.raw_plot = "plot $DATA index 0 using 1:2:3 with image";
  const std::string path = dir + "/" + name + (xz ? "_margin_xz.png" : "_margin_xy.png");
  const std::string err = cdli::util::render_png(plot, path);
  return err.empty() ? path : err;
}

int usage() {
  std::fprintf(stderr,
               "usage: cdli-workspace [--config FILE] [--step-m 0.05] [--step-deg 5] [--pairs N] [--adjacent N]\n"
               "                      [--threads N] [--png-dir DIR] [--seed N] [--load-scale S]\n"
               "                      [--walker-kg KG] [--vertical-bw BW] [--ws-shrink S] [--tilt-deg T]\n"
               "                      (the claimed load and region: default the config's design set and workspace)\n"
               "                      [--max-step-x-m M] [--max-step-z-m M]  (admissible pairs; default: leg model)\n"
               "                      [--regression-min-margin N]  (pass if every margin >= N: a regression guard)\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string { return i + 1 < argc ? argv[++i] : std::string(); };
    if (a == "--config") {
      o.config = val();
    } else if (a == "--step-m") {
      o.step_m = std::atof(val().c_str());
    } else if (a == "--step-deg") {
      o.step_deg = std::atof(val().c_str());
    } else if (a == "--pairs") {
      o.random_pairs = std::atol(val().c_str());
    } else if (a == "--adjacent") {
      o.adjacent_pairs = std::atol(val().c_str());
    } else if (a == "--threads") {
      o.threads = std::max(1, std::atoi(val().c_str()));
    } else if (a == "--png-dir") {
      o.png_dir = val();
    } else if (a == "--load-scale") {
      o.load_scale = std::atof(val().c_str());
    } else if (a == "--regression-min-margin") {
      o.regression = true;
      o.min_margin_N = std::atof(val().c_str());
    } else if (a == "--walker-kg") {
      o.walker_kg = std::atof(val().c_str());
    } else if (a == "--vertical-bw") {
      o.vertical_bw = std::atof(val().c_str());
    } else if (a == "--ws-shrink") {
      o.ws_shrink = std::atof(val().c_str());
    } else if (a == "--tilt-deg") {
      o.tilt_deg = std::atof(val().c_str());
    } else if (a == "--max-step-x-m") {
      o.max_step_x_m = std::atof(val().c_str());
    } else if (a == "--max-step-z-m") {
      o.max_step_z_m = std::atof(val().c_str());
    } else if (a == "--seed") {
      o.seed = static_cast<unsigned>(std::atol(val().c_str()));
    } else {
      return usage();
    }
  }
  if (!(o.step_m > 0.0) || !(o.step_deg > 0.0)) return usage();
  Machine m;
  if (const std::string err = load_machine_file(o.config, m); !err.empty()) {
    std::fprintf(stderr, "cdli-workspace: %s\n", err.c_str());
    return 2;
  }
  if (!(o.ws_shrink > 0.0 && o.ws_shrink <= 1.0)) return usage();
  if (o.walker_kg > 0.0) m.walker.design_mass_kg = o.walker_kg;
  if (o.vertical_bw > 0.0) m.walker.vertical_bw = o.vertical_bw;
  for (PlatformModel& pm : m.platform) {
    const Vec3 c = (pm.ws.lo + pm.ws.hi) / 2;
    const Vec3 h = (pm.ws.hi - pm.ws.lo) / 2 * o.ws_shrink;
    pm.ws = Aabb{c - h, c + h};
    if (o.tilt_deg >= 0.0) pm.ws_tilt_rad = std::min(pm.ws_tilt_rad, o.tilt_deg * M_PI / 180);
  }
  std::printf(
      "claimed region: x [%.3f, %.3f], y [%.3f, %.3f], z [%.3f, %.3f] m, tilt +-%.1f deg; walker %.0f kg, "
      "push %.2f BW, shear %.2f BW\n",
      m.platform[0].ws.lo.x(), m.platform[0].ws.hi.x(), m.platform[0].ws.lo.y(), m.platform[0].ws.hi.y(),
      m.platform[0].ws.lo.z(), m.platform[0].ws.hi.z(), m.platform[0].ws_tilt_rad * 180 / M_PI, m.walker.design_mass_kg,
      m.walker.vertical_bw * o.load_scale, m.walker.shear_bw * o.load_scale);
  std::printf("cdli-workspace: %s; grid %.3g m / %.3g deg; tau in [%.0f, %.0f] N; design walker %.0f kg, load x %.3g\n",
              o.config.c_str(), o.step_m, o.step_deg, m.tension_min_N, m.tension_max_N, m.walker.design_mass_kg,
              o.load_scale);
  if (o.regression) std::printf("regression mode: feasible means margin >= %.1f N\n", o.min_margin_N);
  bool pass = true;
  for (const PlatformModel& pm : m.platform) {
    Grid g;
    g.x = axis(pm.ws.lo.x(), pm.ws.hi.x(), o.step_m);
    g.y = axis(pm.ws.lo.y(), pm.ws.hi.y(), o.step_m);
    g.z = axis(pm.ws.lo.z(), pm.ws.hi.z(), o.step_m);
    g.ang = axis(-pm.ws_tilt_rad * 180 / M_PI, pm.ws_tilt_rad * 180 / M_PI, o.step_deg);
    const PlatformStats st = prove_platform(m, pm, g, o.threads, o.load_scale, o.regression ? o.min_margin_N : 0.0);
    std::printf("platform %s: %ld poses (%zu x %zu x %zu positions, %zu^3 orientations)\n", pm.name.c_str(), st.poses,
                g.x.size(), g.y.size(), g.z.size(), g.ang.size());
    std::printf("  wrench-feasible: %s; min margin %.1f N at %s\n",
                st.infeasible == 0 ? "all" : (std::to_string(st.infeasible) + " INFEASIBLE").c_str(), st.worst.margin_N,
                fmt_pose(st.worst.pose).c_str());
    std::printf(
        "  own cables: cable-cable %ld (min %.3f m), cable-platform %ld, cable-leg %ld (min %.3f m to the leg)\n",
        st.cable_cable, st.min_cc_m, st.cable_body, st.cable_leg, st.min_leg_m);
    if (st.have_bad) {
      pass = false;
      std::printf("  FAIL: first bad sample at %s (margin %.1f N)\n", fmt_pose(st.first_bad.pose).c_str(),
                  st.first_bad.margin_N);
    }
    if (st.singular > 0) pass = false;
    if (!o.png_dir.empty()) {
      for (bool xz : {true, false})
        std::printf("  png: %s\n", draw(o.png_dir, pm.name, st, g, xz, pm.ws_tilt_rad * 180 / M_PI).c_str());
    }
  }
  PairSet set;
  set.max_step_x_m = o.max_step_x_m >= 0 ? o.max_step_x_m : 2 * m.walker.hip_reach_x_m;
  set.max_step_z_m = o.max_step_z_m >= 0 ? o.max_step_z_m : m.walker.hip_height_m - m.walker.hip_height_min_m;
  const PairStats ps = prove_pairs(m, set, o.random_pairs, o.adjacent_pairs, o.load_scale,
                                   o.regression ? o.min_margin_N : 0.0, o.seed, o.threads);
  auto pct = [](long a, long b) { return b > 0 ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0; };
  std::printf("left-right: %ld pairs sampled (%ld random, %ld adjacent)\n", ps.sampled, o.random_pairs,
              o.adjacent_pairs);
  std::printf("  full set (boxes >= %.3f m apart along any axis): %ld pairs, %ld interfering (%.1f %%)\n",
              m.min_platform_gap_m, ps.full_set, ps.full_interfering, pct(ps.full_interfering, ps.full_set));
  std::printf(
      "  admissible set (left box left of the right one by >= %.3f m, |dx| <= %.2f m, |dz| <= %.2f m): %ld pairs, "
      "%ld with flagged cables (%.1f %%, at most %ld per platform), %ld of them infeasible with the flagged cables "
      "at tau_min (worst flagged margin %.1f N); min cable-cable %.3f m, min cable to the other leg %.3f m\n",
      m.min_platform_gap_m, set.max_step_x_m, set.max_step_z_m, ps.admissible, ps.adm_interfering,
      pct(ps.adm_interfering, ps.admissible), ps.max_flagged, ps.adm_infeasible,
      ps.adm_interfering > 0 ? ps.min_flagged_margin_N : 0.0, ps.min_cc_m, ps.min_leg_m);
  if (ps.have_bad) {
    pass = false;
    std::printf("  FAIL: e.g. left %s, right %s (margin with flagged cables %.1f N)\n", fmt_pose(ps.bad_l).c_str(),
                fmt_pose(ps.bad_r).c_str(), ps.bad_margin_N);
  }
  std::printf("result: %s\n", pass ? "PASS" : "FAIL");
  return pass ? 0 : 1;
}
