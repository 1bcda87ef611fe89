// SPDX-License-Identifier: Apache-2.0
// cdli-design: searches the anchor and attachment layout with CMA-ES and writes it into a copy of
// the machine YAML. The left platform is designed; the right one is its mirror in y (the frame,
// the workspace, the walker and the loads are mirror-symmetric, so the right margins equal the
// left ones). Within a platform the 8 cables are 4 designed cables and their mirrors in x (the
// workspace and the design set are symmetric fore-aft). Per designed cable: the anchor is where a
// ray from the frame centre leaves the frame (walls, ceiling, floor), the attachment a point of
// the allowed outrigger box. Objective: the worst design-set margin over a coarse grid, with a
// small term for the mean, minus penalties for own interference (cable-cable, cable-platform,
// cable-leg) and for left-right interference over the admissible pairs.
// Not on the real-time path: plain std::vector and Eigen dynamic matrices.
#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Dense>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/interference.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/workspace.hpp"

using namespace cdli::mech;

namespace {

constexpr int kTypes = kCables / 2;
constexpr int kDim = 6 * kTypes;

struct Options {
  std::string config = default_config_path();
  std::string out;
  std::string init;  // "config": start from the config's layout (cables 0-3 as designed ones)
  double step_m = 0.25;
  double step_deg = 7.5;
  int evals = 4000;
  int restarts = 1;
  unsigned seed = 1;
  int threads = 1;
  double sigma0 = 0.15;
  double pair_weight = 0.0;  // penalty per unit interfering fraction of admissible pairs
  int pairs = 400;
  double max_seconds = 1e9;  // per restart
  int popsize = 16;
  int levels = 0;          // > 0: this many values per axis and angle instead of the steps
  double ws_shrink = 1.0;  // search over the workspace box shrunk about its centre
  double tilt_deg = -1.0;  // < 0: the config's
  double walker_kg = -1.0;
  double vertical_bw = -1.0;
  double softmin_N = 0.0;        // > 0: the objective's worst margin is a soft minimum at this temperature
  bool centre_only = false;      // one pose: the workspace centre, level (what is possible at all)
  bool no_interference = false;  // margin only
  // The outrigger: attachments within this box (G_PF); the body box is the hull of the plate and
  // the attachments.
  Vec3 attach_lo{-0.25, -0.06, -0.15};
  Vec3 attach_hi{0.25, 0.06, 0.0};
};

const Vec3 kPlateLo(-0.15, -0.06, -0.07);
const Vec3 kPlateHi(0.15, 0.06, 0.0);

// Where the ray c + t d (t > 0) leaves the box [lo, hi].
Vec3 ray_exit(const Vec3& c, const Vec3& d, const Vec3& lo, const Vec3& hi) {
  double t = 1e30;
  for (int i = 0; i < 3; ++i) {
    if (d(i) > 1e-12) t = std::min(t, (hi(i) - c(i)) / d(i));
    if (d(i) < -1e-12) t = std::min(t, (lo(i) - c(i)) / d(i));
  }
  return c + t * d;
}

struct Design {
  std::array<Vec3, kCables> anchor;
  std::array<Vec3, kCables> attach;
  Aabb body;
  double bound_penalty = 0.0;  // parameters outside their box
};

Design decode(const Eigen::VectorXd& x, const Machine& m, const Options& o) {
  Design d;
  const Vec3 half = m.frame_size_m / 2;
  const Vec3 flo(-half.x(), -half.y(), 0.0);
  const Vec3 fhi(half.x(), half.y(), m.frame_size_m.z());
  const Vec3 centre(0.0, 0.0, m.frame_size_m.z() / 2);
  d.body = Aabb{kPlateLo, kPlateHi};
  for (Eigen::Index k = 0; k < kTypes; ++k) {
    Vec3 dir = x.segment<3>(6 * k);
    if (dir.norm() < 1e-6) {
      dir = Vec3::UnitZ();
      d.bound_penalty += 1.0;
    }
    const Vec3 a = ray_exit(centre, dir, flo, fhi);
    const Vec3 u = x.segment<3>(6 * k + 3);
    const Vec3 uc = u.cwiseMax(Vec3::Zero()).cwiseMin(Vec3::Ones());
    d.bound_penalty += (u - uc).squaredNorm();
    const Vec3 b = o.attach_lo + uc.cwiseProduct(o.attach_hi - o.attach_lo);
    const auto i0 = 2 * static_cast<std::size_t>(k);
    d.anchor[i0] = a;
    d.attach[i0] = b;
    d.anchor[i0 + 1] = Vec3(-a.x(), a.y(), a.z());
    d.attach[i0 + 1] = Vec3(-b.x(), b.y(), b.z());
    // The x-mirror twins must not share a pulley or an attachment.
    d.bound_penalty += std::max(0.0, 0.05 - std::fabs(a.x())) * 10.0 + std::max(0.0, 0.02 - std::fabs(b.x())) * 10.0;
    for (const Vec3& bb : {b, Vec3(-b.x(), b.y(), b.z())}) {
      d.body.lo = d.body.lo.cwiseMin(bb);
      d.body.hi = d.body.hi.cwiseMax(bb);
    }
  }
  return d;
}

Vec3 mirror_y(const Vec3& v) {
  return Vec3(v.x(), -v.y(), v.z());
}

void apply(Machine& m, const Design& d) {
  PlatformModel& L = m.platform[0];
  PlatformModel& R = m.platform[1];
  for (std::size_t i = 0; i < static_cast<std::size_t>(kCables); ++i) {
    L.anchor[i] = d.anchor[i];
    L.attach_PF[i] = d.attach[i];
    R.anchor[i] = mirror_y(d.anchor[i]);
    R.attach_PF[i] = mirror_y(d.attach[i]);
  }
  L.body_PF = d.body;
  R.body_PF =
      Aabb{mirror_y(d.body.lo).cwiseMin(mirror_y(d.body.hi)), mirror_y(d.body.lo).cwiseMax(mirror_y(d.body.hi))};
}

std::vector<double> axis(double lo, double hi, double step) {
  const int n = std::max(2, static_cast<int>(std::ceil((hi - lo) / step - 1e-9)) + 1);
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = lo + (hi - lo) * i / (n - 1);
  return v;
}

struct Sample {
  std::vector<Pose> poses;
  std::vector<std::pair<Pose, Pose>> pairs;  // admissible left-right pairs
};

Pose random_pose(std::mt19937_64& rng, const PlatformModel& pm) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Pose p;
  for (int i = 0; i < 3; ++i) p.p(i) = pm.ws.lo(i) + u(rng) * (pm.ws.hi(i) - pm.ws.lo(i));
  const double t = pm.ws_tilt_rad;
  p.Q = rpy_to_matrix((2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t, (2 * u(rng) - 1) * t);
  return p;
}

Sample make_sample(const Machine& m, const Options& o) {
  Sample s;
  const PlatformModel& pm = m.platform[0];
  const double t = pm.ws_tilt_rad * 180 / M_PI;
  auto ax = [&](double lo, double hi, double step) {
    return o.levels > 0 ? axis(lo, hi, (hi - lo) / (o.levels - 1)) : axis(lo, hi, step);
  };
  const auto gx = ax(pm.ws.lo.x(), pm.ws.hi.x(), o.step_m);
  const auto gy = ax(pm.ws.lo.y(), pm.ws.hi.y(), o.step_m);
  const auto gz = ax(pm.ws.lo.z(), pm.ws.hi.z(), o.step_m);
  const auto ga = ax(-t, t, o.step_deg);
  if (o.centre_only) {
    s.poses.push_back(Pose{(pm.ws.lo + pm.ws.hi) / 2, Mat3::Identity()});
    return s;
  }
  for (double x : gx) {
    for (double y : gy) {
      for (double z : gz) {
        for (double r : ga) {
          for (double p : ga) {
            for (double w : ga) {
              Pose pose;
              pose.p = Vec3(x, y, z);
              pose.Q = rpy_to_matrix(r * M_PI / 180, p * M_PI / 180, w * M_PI / 180);
              s.poses.push_back(pose);
            }
          }
        }
      }
    }
  }
  // Admissible pairs (the set cdli-workspace checks): the left box left of the right one by the gap,
  // the feet within the walker's reach of each other. Drawn with the body box of the plate; the
  // outrigger may grow it, so a pair is re-checked at evaluation.
  std::mt19937_64 rng(o.seed + 77);
  while (static_cast<int>(s.pairs.size()) < o.pairs) {
    const Pose l = random_pose(rng, m.platform[0]);
    const Pose r = random_pose(rng, m.platform[1]);
    if (l.p.y() - r.p.y() < 0.1) continue;
    if (std::fabs(l.p.x() - r.p.x()) > 2 * m.walker.hip_reach_x_m) continue;
    if (std::fabs(l.p.z() - r.p.z()) > m.walker.hip_height_m - m.walker.hip_height_min_m) continue;
    s.pairs.emplace_back(l, r);
  }
  return s;
}

// The pair set that cdli-workspace checks (see there): y-ordered boxes >= gap apart, feet within
// reach of each other.
bool admissible(const Machine& m, const Pose& l, const Pose& r) {
  const Aabb bl = world_aabb(l, m.platform[0].bounds_PF());
  const Aabb br = world_aabb(r, m.platform[1].bounds_PF());
  if (bl.lo.y() - br.hi.y() < m.min_platform_gap_m) return false;
  if (std::fabs(l.p.x() - r.p.x()) > 2 * m.walker.hip_reach_x_m) return false;
  return std::fabs(l.p.z() - r.p.z()) <= m.walker.hip_height_m - m.walker.hip_height_min_m;
}

struct Score {
  double value = -1e9;
  double min_margin = -1e9;
  double mean_margin = 0.0;
  double own_bad = 0.0;                  // fraction of (pose, cable) with own interference
  long n_body = 0, n_cc = 0, n_leg = 0;  // poses with each kind
  double pair_bad = 0.0;                 // fraction of admissible pairs interfering
};

Score evaluate(const Machine& base, const Design& d, const Sample& s, const Options& o) {
  Machine m = base;
  apply(m, d);
  const PlatformModel& pm = m.platform[0];
  const DesignLoad load = design_load(m, pm);
  Score sc;
  double mn = 1e9;
  double sum = 0.0;
  std::vector<double> margins;
  margins.reserve(s.poses.size());
  long bad = 0;
  for (const Pose& pose : s.poses) {
    Kinematics k;
    ikp(pm, pose, k);
    const CapacityMargin cm = design_margin(m, pm, pose, k, load);
    const double mg = std::max(cm.margin_N, -1e4);
    mn = std::min(mn, mg);
    margins.push_back(mg);
    sum += std::min(mg, 500.0);
    if (o.no_interference) continue;
    // Interfering cables, not poses: a graded penalty the search can descend.
    const OwnInterference oi = own_interference(m, pm, pose, k);
    bad += std::popcount(static_cast<unsigned>(oi.cable_body | oi.cable_cable | oi.cable_leg));
    if (oi.cable_body != 0) ++sc.n_body;
    if (oi.cable_cable != 0) ++sc.n_cc;
    if (oi.cable_leg != 0) ++sc.n_leg;
  }
  sc.min_margin = mn;
  double worst = mn;
  if (o.softmin_N > 0.0) {
    // -T log(mean exp(-m / T)): every pose near the worst one pulls, not only the worst.
    double acc = 0.0;
    for (double mg : margins) acc += std::exp(-(mg - mn) / o.softmin_N);
    worst = mn - o.softmin_N * std::log(acc / static_cast<double>(margins.size()));
  }
  sc.mean_margin = sum / static_cast<double>(s.poses.size());
  sc.own_bad = static_cast<double>(bad) / static_cast<double>(kCables * s.poses.size());
  long pbad = 0;
  long pint = 0;
  long pn = 0;
  if (o.pair_weight > 0.0) {
    // As cdli-workspace checks them: interfering cables are flagged (tau_max = tau_min) and the
    // pose must stay feasible; a pair is bad when it does not.
    const DesignLoad load_l = design_load(m, m.platform[0]);
    const DesignLoad load_r = design_load(m, m.platform[1]);
    for (const auto& [l, r] : s.pairs) {
      if (!admissible(m, l, r)) continue;
      ++pn;
      Kinematics kl;
      Kinematics kr;
      ikp(m.platform[0], l, kl);
      ikp(m.platform[1], r, kr);
      const PairInterference pi = pair_interference(m, l, kl, r, kr);
      if (!pi.any()) continue;
      ++pint;
      double w = 1e9;
      if (pi.left_flags != 0)
        w = std::min(w, design_margin_flagged(m, m.platform[0], l, kl, load_l, pi.left_flags).margin_N);
      if (pi.right_flags != 0)
        w = std::min(w, design_margin_flagged(m, m.platform[1], r, kr, load_r, pi.right_flags).margin_N);
      if (w < 0.0) ++pbad;
    }
  }
  sc.pair_bad = pn > 0 ? (static_cast<double>(pbad) + 0.2 * static_cast<double>(pint)) / static_cast<double>(pn) : 0.0;
  sc.value = worst + 0.2 * sc.mean_margin - 20000.0 * sc.own_bad - (sc.own_bad > 0 ? 100.0 : 0.0) -
             o.pair_weight * sc.pair_bad - 1e4 * d.bound_penalty;
  return sc;
}

// Encodes a config's layout (cables 0, 2, 4, 6 as the designed ones) as a start point.
Eigen::VectorXd encode(const Machine& m, const Options& o) {
  Eigen::VectorXd x(kDim);
  const Vec3 centre(0.0, 0.0, m.frame_size_m.z() / 2);
  for (Eigen::Index k = 0; k < kTypes; ++k) {
    const auto i = 2 * static_cast<std::size_t>(k);
    x.segment<3>(6 * k) = (m.platform[0].anchor[i] - centre).normalized();
    x.segment<3>(6 * k + 3) =
        ((m.platform[0].attach_PF[i] - o.attach_lo).cwiseQuotient(o.attach_hi - o.attach_lo)).cwiseMax(0).cwiseMin(1);
  }
  return x;
}

// (mu/mu_w, lambda)-CMA-ES (Hansen, "The CMA Evolution Strategy: A Tutorial", 2016), maximising.
struct Cma {
  int n;
  int lambda;
  int mu;
  Eigen::VectorXd w;
  double mueff, cc, cs, c1, cmu, damps, chin;
  Eigen::VectorXd mean, pc, ps;
  Eigen::MatrixXd C, B;
  Eigen::VectorXd D;
  double sigma;
  int eigen_age = 0;

  Cma(const Eigen::VectorXd& x0, double sigma0, int lam) : n(static_cast<int>(x0.size())), lambda(lam), mean(x0) {
    mu = lambda / 2;
    w.resize(mu);
    for (int i = 0; i < mu; ++i) w(i) = std::log(mu + 0.5) - std::log(i + 1.0);
    w /= w.sum();
    mueff = 1.0 / w.squaredNorm();
    const double nd = n;
    cc = (4 + mueff / nd) / (nd + 4 + 2 * mueff / nd);
    cs = (mueff + 2) / (nd + mueff + 5);
    c1 = 2 / ((nd + 1.3) * (nd + 1.3) + mueff);
    cmu = std::min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((nd + 2) * (nd + 2) + mueff));
    damps = 1 + 2 * std::max(0.0, std::sqrt((mueff - 1) / (nd + 1)) - 1) + cs;
    chin = std::sqrt(nd) * (1 - 1 / (4 * nd) + 1 / (21 * nd * nd));
    pc = Eigen::VectorXd::Zero(n);
    ps = Eigen::VectorXd::Zero(n);
    C = Eigen::MatrixXd::Identity(n, n);
    B = C;
    D = Eigen::VectorXd::Ones(n);
    sigma = sigma0;
  }

  std::vector<Eigen::VectorXd> ask(std::mt19937_64& rng) {
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<Eigen::VectorXd> xs;
    for (int k = 0; k < lambda; ++k) {
      Eigen::VectorXd z(n);
      for (int i = 0; i < n; ++i) z(i) = g(rng);
      xs.emplace_back(mean + sigma * (B * D.cwiseProduct(z)));
    }
    return xs;
  }

  void tell(const std::vector<Eigen::VectorXd>& xs, const std::vector<double>& f, int gen) {
    std::vector<int> idx(xs.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
    std::sort(idx.begin(), idx.end(),
              [&](int a, int b) { return f[static_cast<std::size_t>(a)] > f[static_cast<std::size_t>(b)]; });
    const Eigen::VectorXd old = mean;
    mean.setZero();
    for (int i = 0; i < mu; ++i) mean += w(i) * xs[static_cast<std::size_t>(idx[static_cast<std::size_t>(i)])];
    const Eigen::VectorXd y = (mean - old) / sigma;
    const Eigen::VectorXd invsqrt_y = B * (B.transpose() * y).cwiseQuotient(D);
    ps = (1 - cs) * ps + std::sqrt(cs * (2 - cs) * mueff) * invsqrt_y;
    const double nd = n;
    const bool hsig = ps.norm() / std::sqrt(1 - std::pow(1 - cs, 2.0 * (gen + 1))) / chin < 1.4 + 2 / (nd + 1);
    pc = (1 - cc) * pc + (hsig ? std::sqrt(cc * (2 - cc) * mueff) : 0.0) * y;
    Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < mu; ++i) {
      const Eigen::VectorXd yi = (xs[static_cast<std::size_t>(idx[static_cast<std::size_t>(i)])] - old) / sigma;
      rank_mu += w(i) * yi * yi.transpose();
    }
    C = (1 - c1 - cmu) * C + c1 * (pc * pc.transpose() + (hsig ? 0.0 : cc * (2 - cc)) * C) + cmu * rank_mu;
    sigma *= std::exp((cs / damps) * (ps.norm() / chin - 1));
    sigma = std::min(sigma, 1.0);
    if (++eigen_age * lambda > n * 2) {
      eigen_age = 0;
      C = C.triangularView<Eigen::Upper>();
      C = C.selfadjointView<Eigen::Upper>();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
      B = es.eigenvectors();
      D = es.eigenvalues().cwiseMax(1e-20).cwiseSqrt();
    }
  }
};

std::string fmt3(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "[%.4g, %.4g, %.4g]", v.x(), v.y(), v.z());
  return b;
}

// The config text with both platforms' body_PF_m and cable lines replaced.
std::string write_config(const std::string& text, const Machine& m, const std::string& note) {
  std::istringstream in(text);
  std::ostringstream out;
  std::string line;
  int platform = -1;
  int skip_cables = 0;
  while (std::getline(in, line)) {
    if (skip_cables > 0) {
      --skip_cables;
      continue;
    }
    if (line.find("- name:") != std::string::npos) ++platform;
    const std::size_t bp = line.find("body_PF_m:");
    if (platform >= 0 && bp != std::string::npos) {
      const Aabb& b = m.platform[static_cast<std::size_t>(platform)].body_PF;
      out << line.substr(0, bp) << "body_PF_m: {lo: " << fmt3(b.lo) << ", hi: " << fmt3(b.hi)
          << "}   # plate + sensor + binding + outrigger (design choice: " << note << ")\n";
      continue;
    }
    if (platform >= 0 && line.find("cables:") != std::string::npos) {
      out << line << "\n";
      const PlatformModel& pm = m.platform[static_cast<std::size_t>(platform)];
      for (std::size_t i = 0; i < static_cast<std::size_t>(kCables); ++i) {
        out << "      - {anchor_m: " << fmt3(pm.anchor[i]) << ", attach_PF_m: " << fmt3(pm.attach_PF[i]) << "}\n";
      }
      skip_cables = kCables;
      continue;
    }
    out << line << "\n";
  }
  return out.str();
}

int usage() {
  std::fprintf(stderr,
               "usage: cdli-design --out FILE [--config FILE] [--init config] [--evals N] [--restarts N]\n"
               "                   [--seed N] [--threads N] [--sigma S] [--step-m 0.25] [--step-deg 7.5]\n"
               "                   [--pair-weight W] [--pairs N]\n");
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
    } else if (a == "--out") {
      o.out = val();
    } else if (a == "--init") {
      o.init = val();
    } else if (a == "--evals") {
      o.evals = std::atoi(val().c_str());
    } else if (a == "--restarts") {
      o.restarts = std::atoi(val().c_str());
    } else if (a == "--seed") {
      o.seed = static_cast<unsigned>(std::atol(val().c_str()));
    } else if (a == "--threads") {
      o.threads = std::max(1, std::atoi(val().c_str()));
    } else if (a == "--sigma") {
      o.sigma0 = std::atof(val().c_str());
    } else if (a == "--step-m") {
      o.step_m = std::atof(val().c_str());
    } else if (a == "--step-deg") {
      o.step_deg = std::atof(val().c_str());
    } else if (a == "--pair-weight") {
      o.pair_weight = std::atof(val().c_str());
    } else if (a == "--ws-shrink") {
      o.ws_shrink = std::atof(val().c_str());
    } else if (a == "--tilt-deg") {
      o.tilt_deg = std::atof(val().c_str());
    } else if (a == "--walker-kg") {
      o.walker_kg = std::atof(val().c_str());
    } else if (a == "--vertical-bw") {
      o.vertical_bw = std::atof(val().c_str());
    } else if (a == "--levels") {
      o.levels = std::max(2, std::atoi(val().c_str()));
    } else if (a == "--popsize") {
      o.popsize = std::max(4, std::atoi(val().c_str()));
    } else if (a == "--softmin") {
      o.softmin_N = std::atof(val().c_str());
    } else if (a == "--attach-box") {
      // lo_x lo_y lo_z hi_x hi_y hi_z
      for (int j = 0; j < 3; ++j) o.attach_lo(j) = std::atof(val().c_str());
      for (int j = 0; j < 3; ++j) o.attach_hi(j) = std::atof(val().c_str());
    } else if (a == "--max-seconds") {
      o.max_seconds = std::atof(val().c_str());
    } else if (a == "--centre-only") {
      o.centre_only = true;
    } else if (a == "--no-interference") {
      o.no_interference = true;
    } else if (a == "--pairs") {
      o.pairs = std::atoi(val().c_str());
    } else {
      return usage();
    }
  }
  if (o.out.empty() || !(o.step_m > 0) || !(o.step_deg > 0) || o.evals < 1) return usage();
  Machine base;
  if (const std::string err = load_machine_file(o.config, base); !err.empty()) {
    std::fprintf(stderr, "cdli-design: %s\n", err.c_str());
    return 2;
  }
  // The searched region and load (the written config keeps the file's walker and workspace).
  Machine search = base;
  if (o.walker_kg > 0.0) search.walker.design_mass_kg = o.walker_kg;
  if (o.vertical_bw > 0.0) search.walker.vertical_bw = o.vertical_bw;
  for (PlatformModel& pm : search.platform) {
    const Vec3 c = (pm.ws.lo + pm.ws.hi) / 2;
    const Vec3 h = (pm.ws.hi - pm.ws.lo) / 2 * o.ws_shrink;
    pm.ws = Aabb{c - h, c + h};
    if (o.tilt_deg >= 0.0) pm.ws_tilt_rad = o.tilt_deg * M_PI / 180;
  }
  std::ifstream fin(o.config);
  const std::string text((std::istreambuf_iterator<char>(fin)), std::istreambuf_iterator<char>());
  const Sample s = make_sample(search, o);
  std::printf("cdli-design: %zu poses per evaluation, %zu pairs, %d evaluations x %d restarts\n", s.poses.size(),
              s.pairs.size(), o.evals, o.restarts);
  std::mt19937_64 rng(o.seed);
  Eigen::VectorXd best_x;
  Score best;
  for (int rs = 0; rs < o.restarts; ++rs) {
    Eigen::VectorXd x0(kDim);
    if (o.init == "config" && rs == 0) {
      x0 = encode(base, o);
    } else {
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      for (int k = 0; k < kTypes; ++k) {
        for (int i = 0; i < 3; ++i) x0(6 * k + i) = u(rng);
        for (int i = 0; i < 3; ++i) x0(6 * k + 3 + i) = 0.5 + 0.5 * u(rng);
      }
    }
    Cma cma(x0, o.sigma0, o.popsize);
    Score run_best;
    Eigen::VectorXd run_x = x0;
    int used = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int gen = 0; used < o.evals; ++gen) {
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > o.max_seconds) break;
      const auto xs = cma.ask(rng);
      std::vector<Score> sc(xs.size());
      std::atomic<std::size_t> next{0};
      auto work = [&]() {
        for (std::size_t i = next++; i < xs.size(); i = next++) sc[i] = evaluate(search, decode(xs[i], base, o), s, o);
      };
      std::vector<std::thread> pool;
      pool.reserve(static_cast<std::size_t>(o.threads));
      for (int t = 0; t < o.threads; ++t) pool.emplace_back(work);
      for (auto& t : pool) t.join();
      std::vector<double> f(xs.size());
      for (std::size_t i = 0; i < xs.size(); ++i) {
        f[i] = sc[i].value;
        if (sc[i].value > run_best.value) {
          run_best = sc[i];
          run_x = xs[i];
        }
      }
      used += static_cast<int>(xs.size());
      cma.tell(xs, f, gen);
      if (gen % 100 == 0) {
        std::printf("  run %d gen %4d: best %.1f (min margin %.1f N, mean %.1f, own %.3f, pairs %.3f), sigma %.3g\n",
                    rs, gen, run_best.value, run_best.min_margin, run_best.mean_margin, run_best.own_bad,
                    run_best.pair_bad, cma.sigma);
        std::fflush(stdout);
      }
      if (cma.sigma < 1e-5) break;
    }
    std::printf("run %d: %.1f (min margin %.1f N, own %.3f, pairs %.3f)\n", rs, run_best.value, run_best.min_margin,
                run_best.own_bad, run_best.pair_bad);
    if (run_best.value > best.value) {
      best = run_best;
      best_x = run_x;
    }
  }
  Machine m = base;
  apply(m, decode(best_x, base, o));
  char note[160];
  std::snprintf(note, sizeof note, "cdli-design, coarse-grid min margin %.0f N", best.min_margin);
  std::ofstream fout(o.out);
  fout << write_config(text, m, note);
  if (!fout) {
    std::fprintf(stderr, "cdli-design: cannot write %s\n", o.out.c_str());
    return 2;
  }
  std::printf(
      "best: %.1f (min margin %.1f N, mean %.1f, own %.4f: body %ld cable %ld leg %ld poses, pairs %.3f) -> %s\n",
      best.value, best.min_margin, best.mean_margin, best.own_bad, best.n_body, best.n_cc, best.n_leg, best.pair_bad,
      o.out.c_str());
  std::printf("x:");
  for (int i = 0; i < kDim; ++i) std::printf(" %.5f", best_x(i));
  std::printf("\n");
  Machine check;
  if (const std::string err = load_machine_file(o.out, check); !err.empty()) {
    std::fprintf(stderr, "cdli-design: the written config is refused: %s\n", err.c_str());
    return 1;
  }
  return 0;
}
