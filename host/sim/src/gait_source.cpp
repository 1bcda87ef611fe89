// SPDX-License-Identifier: Apache-2.0
#include "cdli/sim/gait_source.hpp"

#include <algorithm>
#include <cmath>

namespace cdli::sim {

namespace gait = haptics::gait;
using haptics::Wrench;

namespace {

constexpr double kPi = 3.14159265358979323846;

bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}

// Runs of stance samples: [first, last] sample indices.
struct Run {
  std::size_t first{0};
  std::size_t last{0};
};

std::vector<Run> stance_runs(const gait::Gait& g) {
  std::vector<Run> runs;
  const auto& s = g.samples;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (!s[i].stance) continue;
    if (i == 0 || !s[i - 1].stance) runs.push_back(Run{i, i});
    runs.back().last = i;
  }
  return runs;
}

}  // namespace

std::optional<std::array<gait::Gait, 2>> parametric_gait(const ParametricGaitParams& p, int strides,
                                                         std::string& error) {
  if (!positive(p.speed_m_s) || !positive(p.cadence_steps_min) || !positive(p.body_mass_kg) || !positive(p.rate_hz) ||
      !std::isfinite(p.step_width_m) || !std::isfinite(p.shear_bw) || !std::isfinite(p.lateral_bw) ||
      !std::isfinite(p.free_moment_Nm) || !std::isfinite(p.heel_x_m) || !std::isfinite(p.toe_x_m) ||
      !std::isfinite(p.vertical_shape) || p.vertical_shape < 0.0 || strides < 1) {
    error = "parametric gait: speed, cadence, mass and rate must be positive and every parameter finite";
    return std::nullopt;
  }
  if (!(p.double_support >= 0.0 && p.double_support < 0.5)) {
    error = "parametric gait: double_support must be in [0, 0.5)";
    return std::nullopt;
  }
  const double T = 120.0 / p.cadence_steps_min;  // stride: two steps
  const double d = (0.5 + 0.5 * p.double_support) * T;
  const double bw = p.body_mass_kg * haptics::kGravity_m_s2;
  // F_z = BW (A sin(pi s) + B sin(3 pi s)) over the stance s in [0, 1]; its impulse per foot is
  // BW d (2A/pi + 2B/(3 pi)), which must be BW T / 2 (two feet carry the weight over a stride).
  const double r = p.vertical_shape;
  const double A = (T / (2.0 * d)) * kPi / (2.0 * (1.0 + r / 3.0));
  const double B = r * A;
  const auto n = static_cast<std::size_t>(std::llround(static_cast<double>(strides) * T * p.rate_hz)) + 1;
  std::array<gait::Gait, 2> out;
  for (std::size_t f = 0; f < 2; ++f) {
    const double side = f == 0 ? 1.0 : -1.0;  // left foot on +y
    const double t_strike = f == 0 ? 0.0 : 0.5 * T;
    gait::Gait& g = out[f];
    g.scale = 1.0;
    g.samples.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / p.rate_hz;
      gait::GaitSample smp;
      smp.t_s = t;
      // Stance k starts at t_strike + k T; the left foot's stance before t = 0 is cut.
      const double since = std::fmod(t - t_strike + 10.0 * T, T);
      if (since < d) {
        const double s = since / d;
        const double fz = bw * (A * std::sin(kPi * s) + B * std::sin(3.0 * kPi * s));
        const double fx = -p.shear_bw * bw * std::sin(2.0 * kPi * s);
        const double fy = -side * p.lateral_bw * bw * std::sin(kPi * s);
        const double cop_x = p.heel_x_m + (p.toe_x_m - p.heel_x_m) * s;
        const double tz = p.free_moment_Nm * std::sin(2.0 * kPi * s);
        const haptics::Vec3 F(fx, fy, fz);
        const haptics::Vec3 r_cop(cop_x, 0.0, 0.0);
        const haptics::Vec3 M = r_cop.cross(F) + haptics::Vec3(0.0, 0.0, tz);
        smp.h_a_PF.head<3>() = -F;
        smp.h_a_PF.tail<3>() = -M;
        smp.cop_PF = r_cop;
        smp.vertical_N = fz;
        smp.stance = fz > 0.0;
      }
      g.samples.push_back(smp);
    }
    // Stance records (the converter's), for the belt speed (overground: the walking speed).
    for (const Run& run : stance_runs(g)) {
      gait::Stance st;
      st.t0_s = g.samples[run.first].t_s;
      st.t1_s = g.samples[run.last].t_s;
      st.belt_speed_m_s = p.speed_m_s;
      st.cop_range_m = p.toe_x_m - p.heel_x_m;
      const int k = static_cast<int>(g.stances.size());
      for (std::size_t i = run.first; i <= run.last; ++i) g.samples[i].stance_index = k;
      g.stances.push_back(st);
    }
  }
  return out;
}

std::optional<GaitSource> GaitSource::parametric(const ParametricGaitParams& p, std::string& error) {
  auto g = parametric_gait(p, 3, error);
  if (!g) return std::nullopt;
  return from_gaits(*g, p.body_mass_kg, p.speed_m_s, error);
}

std::optional<GaitSource> GaitSource::from_file(const GaitFileOptions& opt, std::string& error) {
  auto table = gait::load_mot(opt.path, error);
  if (!table) return std::nullopt;
  std::array<gait::FootColumns, 2> cols;
  if (opt.columns) {
    cols = *opt.columns;
  } else if (!opt.column_map_path.empty()) {
    auto m = gait::load_column_map(opt.column_map_path, error);
    if (!m) return std::nullopt;
    cols = *m;
  } else {
    auto m = gait::detect_columns(*table, error);
    if (!m) return std::nullopt;
    cols = *m;
  }
  std::array<gait::Gait, 2> feet;
  for (std::size_t f = 0; f < 2; ++f) {
    auto g = gait::convert(*table, cols[f], opt.convert, error);
    if (!g) {
      error.insert(0, f == 0 ? "left foot: " : "right foot: ");
      return std::nullopt;
    }
    feet[f] = std::move(*g);
  }
  return from_gaits(feet, opt.convert.target_mass_kg, 0.0, error);
}

std::optional<GaitSource> GaitSource::from_gaits(const std::array<gait::Gait, 2>& feet, double body_mass_kg,
                                                 double speed_m_s, std::string& error) {
  const char* name[2] = {"left", "right"};
  for (std::size_t f = 0; f < 2; ++f) {
    if (feet[f].samples.size() < 3) {
      error = std::string("gait source: the ") + name[f] + " foot has fewer than 3 samples";
      return std::nullopt;
    }
  }
  const double dt = feet[0].samples[1].t_s - feet[0].samples[0].t_s;
  if (!positive(dt) || std::abs((feet[1].samples[1].t_s - feet[1].samples[0].t_s) - dt) > 1e-9 * dt ||
      std::abs(feet[1].samples[0].t_s - feet[0].samples[0].t_s) > 1e-9) {
    error = "gait source: both feet must be sampled on the same uniform grid";
    return std::nullopt;
  }
  if (!positive(body_mass_kg)) {
    error = "gait source: body mass must be positive";
    return std::nullopt;
  }
  // Complete stances (not cut by the start or the end of the data) and heel-strike intervals.
  std::array<std::vector<Run>, 2> complete;
  double period_sum = 0.0;
  int periods = 0;
  for (std::size_t f = 0; f < 2; ++f) {
    const auto runs = stance_runs(feet[f]);
    const std::size_t last = feet[f].samples.size() - 1;
    for (const Run& r : runs) {
      if (r.first > 0 && r.last < last) complete[f].push_back(r);
    }
    for (std::size_t k = 1; k < runs.size(); ++k) {
      if (runs[k - 1].first == 0) continue;  // a cut stance has no heel strike
      period_sum += static_cast<double>(runs[k].first - runs[k - 1].first) * dt;
      ++periods;
    }
    if (complete[f].empty()) {
      error = std::string("gait source: the ") + name[f] +
              " foot has no complete stance (heel strike and toe-off inside the data)";
      return std::nullopt;
    }
  }
  if (periods == 0) {
    error = "gait source: no complete stride (two heel strikes of one foot) in the data";
    return std::nullopt;
  }
  GaitSource src;
  src.dt_s_ = dt;
  src.n_ = static_cast<std::size_t>(std::llround(period_sum / periods / dt));
  src.period_s_ = static_cast<double>(src.n_) * dt;
  src.body_mass_kg_ = body_mass_kg;
  const double t_first = feet[0].samples.front().t_s;
  std::array<std::size_t, 2> start{};
  for (std::size_t f = 0; f < 2; ++f) {
    const auto& s = feet[f].samples;
    bool ok = false;
    for (const Run& r : complete[f]) {
      // The stance interval: one sample of zero on each side, so the wrench starts and ends at 0.
      const std::size_t len = r.last - r.first + 3;
      if (len >= src.n_) continue;
      const std::size_t gap = src.n_ - len;
      if (r.first < 1 + gap / 2) continue;
      const std::size_t a = r.first - 1 - gap / 2;
      if (a + src.n_ > s.size()) continue;
      // Both window ends in swing: the seam joins two zero-force samples.
      if (s[a].stance || s[a + src.n_ - 1].stance) continue;
      start[f] = a;
      Foot& ft = src.foot_[f];
      ft.stance_s = static_cast<double>(len - 1) * dt;
      ft.on_s = static_cast<double>(r.first - 1) * dt;  // file time offset from t_first, fixed below
      ok = true;
      break;
    }
    if (!ok) {
      error = std::string("gait source: the ") + name[f] +
              " foot's data does not hold one stride around a complete stance (a stance longer than the "
              "stride, or the data too short to loop)";
      return std::nullopt;
    }
  }
  // Loop time u = 0 is the file time of foot 0's window start.
  const double u0 = static_cast<double>(start[0]) * dt;
  double belt_sum = 0.0;
  int belt_n = 0;
  for (std::size_t f = 0; f < 2; ++f) {
    Foot& ft = src.foot_[f];
    const auto& s = feet[f].samples;
    ft.h.resize(src.n_);
    ft.vert.resize(src.n_);
    for (std::size_t i = 0; i < src.n_; ++i) {
      const gait::GaitSample& smp = s[start[f] + i];
      const bool in = smp.stance;
      ft.h[i] = in ? smp.h_a_PF : Wrench::Zero();
      ft.vert[i] = in ? smp.vertical_N : 0.0;
    }
    ft.offset_s = src.wrap(static_cast<double>(start[f]) * dt - u0);
    ft.on_s = src.wrap(ft.on_s - u0);
    for (const auto& st : feet[f].stances) {
      if (st.t0_s > t_first && st.t1_s < s.back().t_s && st.belt_speed_m_s != 0.0) {
        belt_sum += st.belt_speed_m_s;
        ++belt_n;
      }
    }
  }
  src.speed_m_s_ = speed_m_s > 0.0 ? speed_m_s : (belt_n > 0 ? belt_sum / belt_n : 0.0);
  return src;
}

double GaitSource::wrap(double u) const {
  double w = std::fmod(u, period_s_);
  if (w < 0.0) w += period_s_;
  if (w >= period_s_) w = 0.0;
  return w;
}

double GaitSource::double_support_start_s() const {
  return foot_[1].on_s;
}

GaitPhase GaitSource::phase(int foot, double u) const {
  const Foot& ft = foot_[idx(foot)];
  const double since_on = wrap(u - ft.on_s);
  GaitPhase ph;
  if (since_on < ft.stance_s) {
    ph.stance = true;
    ph.since_s = since_on;
    ph.duration_s = ft.stance_s;
  } else {
    ph.stance = false;
    ph.since_s = since_on - ft.stance_s;
    ph.duration_s = period_s_ - ft.stance_s;
  }
  return ph;
}

void GaitSource::locate(int foot, double u, std::size_t& i0, std::size_t& i1, double& frac) const {
  const Foot& ft = foot_[idx(foot)];
  const double x = wrap(u - ft.offset_s) / dt_s_;
  auto k = static_cast<std::size_t>(std::floor(x));
  if (k >= n_) k = n_ - 1;
  frac = std::clamp(x - static_cast<double>(k), 0.0, 1.0);
  i0 = k;
  i1 = k + 1 == n_ ? 0 : k + 1;
}

Wrench GaitSource::h_a_PF(int foot, double u) const {
  std::size_t i0 = 0, i1 = 0;
  double a = 0.0;
  locate(foot, u, i0, i1, a);
  const Foot& ft = foot_[idx(foot)];
  return (1.0 - a) * ft.h[i0] + a * ft.h[i1];
}

double GaitSource::vertical_N(int foot, double u) const {
  std::size_t i0 = 0, i1 = 0;
  double a = 0.0;
  locate(foot, u, i0, i1, a);
  const Foot& ft = foot_[idx(foot)];
  return (1.0 - a) * ft.vert[i0] + a * ft.vert[i1];
}

}  // namespace cdli::sim
