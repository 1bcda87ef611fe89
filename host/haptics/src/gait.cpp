// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/gait.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace cdli::haptics::gait {

int MotTable::find(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

FootColumns right_foot_columns() {
  return FootColumns{};
}

FootColumns left_foot_columns() {
  FootColumns c;
  for (auto& s : c.force) s.insert(0, "1_");
  for (auto& s : c.cop) s.insert(0, "1_");
  for (auto& s : c.torque) s.insert(0, "1_");
  return c;
}

namespace {

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) out.push_back(tok);
  return out;
}

bool to_double(const std::string& s, double& v) {
  errno = 0;
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && errno != ERANGE && std::isfinite(v);
}

}  // namespace

std::optional<MotTable> parse_mot(const std::string& text, const std::string& name, std::string& error) {
  std::istringstream in(text);
  std::string line;
  MotTable t;
  int lineno = 0;
  bool header_done = false;
  int header_cols = -1;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "endheader") {
      header_done = true;
      break;
    }
    const auto eq = line.find('=');
    if (eq != std::string::npos) {
      const std::string key = line.substr(0, eq);
      const std::string val = line.substr(eq + 1);
      double v = 0.0;
      if (key == "nRows" && to_double(val, v)) t.header_rows = static_cast<int>(v);
      if (key == "nColumns" && to_double(val, v)) header_cols = static_cast<int>(v);
      if (key == "inDegrees") t.in_degrees = val == "yes";
    }
  }
  if (!header_done) {
    error = name + ": no 'endheader' line: not an OpenSim .mot file";
    return std::nullopt;
  }
  if (!std::getline(in, line)) {
    error = name + ": no column names after endheader";
    return std::nullopt;
  }
  ++lineno;
  t.names = split_ws(line);
  if (t.names.empty()) {
    error = name + ":" + std::to_string(lineno) + ": empty column-name line";
    return std::nullopt;
  }
  if (header_cols >= 0 && header_cols != static_cast<int>(t.names.size())) {
    error = name + ": header says nColumns=" + std::to_string(header_cols) + " but " + std::to_string(t.names.size()) +
            " column names follow";
    return std::nullopt;
  }
  t.columns.assign(t.names.size(), {});
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const auto f = split_ws(line);
    if (f.size() != t.names.size()) {
      error = name + ":" + std::to_string(lineno) + ": " + std::to_string(f.size()) + " fields, expected " +
              std::to_string(t.names.size());
      return std::nullopt;
    }
    for (std::size_t c = 0; c < f.size(); ++c) {
      double v = 0.0;
      if (!to_double(f[c], v)) {
        error =
            name + ":" + std::to_string(lineno) + ": column '" + t.names[c] + "': not a finite number: '" + f[c] + "'";
        return std::nullopt;
      }
      t.columns[c].push_back(v);
    }
  }
  if (t.rows() == 0) {
    error = name + ": no data rows";
    return std::nullopt;
  }
  if (t.header_rows >= 0 && t.header_rows != static_cast<int>(t.rows())) {
    error = name + ": header says nRows=" + std::to_string(t.header_rows) + " but the file has " +
            std::to_string(t.rows()) + " rows";
    return std::nullopt;
  }
  return t;
}

std::optional<MotTable> load_mot(const std::string& path, std::string& error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    error = path + ": cannot open";
    return std::nullopt;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_mot(ss.str(), path, error);
}

std::optional<Gait> convert(const MotTable& table, const FootColumns& cols, const GaitConfig& cfg, std::string& error) {
  auto col = [&](const std::string& n, int& idx) {
    idx = table.find(n);
    if (idx < 0) error = "gait: no column '" + n + "'";
    return idx >= 0;
  };
  int it = -1;
  std::array<int, 3> iF{}, iP{}, iT{};
  if (!col(cols.time, it)) return std::nullopt;
  for (std::size_t k = 0; k < 3; ++k) {
    if (!col(cols.force[k], iF[k]) || !col(cols.cop[k], iP[k]) || !col(cols.torque[k], iT[k])) return std::nullopt;
  }
  if (!(cfg.subject_mass_kg > 0.0) || !(cfg.target_mass_kg > 0.0) || !(cfg.rate_hz > 0.0)) {
    error = "gait: masses and rate must be positive";
    return std::nullopt;
  }
  const std::size_t n = table.rows();
  const auto& T = table.columns[static_cast<std::size_t>(it)];
  for (std::size_t i = 1; i < n; ++i) {
    if (!(T[i] > T[i - 1])) {
      error = "gait: time not increasing at row " + std::to_string(i + 1);
      return std::nullopt;
    }
  }
  auto vec = [&](const std::array<int, 3>& idx, std::size_t i) {
    return Vec3(table.columns[static_cast<std::size_t>(idx[0])][i], table.columns[static_cast<std::size_t>(idx[1])][i],
                table.columns[static_cast<std::size_t>(idx[2])][i]);
  };
  const double scale = cfg.target_mass_kg / cfg.subject_mass_kg;
  const Mat3& C = cfg.file_to_PF;
  // The vertical axis of the file is the PF z axis mapped back; the forward axis its x.
  const Vec3 up_file = C.transpose() * Vec3::UnitZ();
  const Vec3 fwd_file = C.transpose() * Vec3::UnitX();

  Gait g;
  g.scale = scale;
  // Stances on the raw data.
  std::vector<int> stance_of(n, -1);
  {
    bool in = false;
    std::size_t s0 = 0;
    for (std::size_t i = 0; i <= n; ++i) {
      const bool on = i < n && vec(iF, i).dot(up_file) * scale > cfg.stance_force_N;
      if (on && !in) {
        in = true;
        s0 = i;
      } else if (!on && in) {
        in = false;
        Stance st;
        st.t0_s = T[s0];
        st.t1_s = T[i - 1];
        const int k = static_cast<int>(g.stances.size());
        for (std::size_t j = s0; j < i; ++j) stance_of[j] = k;
        g.stances.push_back(st);
      }
    }
  }
  // Per stance: belt speed, the foot-fixed origin. The belt is estimated on the complete
  // stances only (a stance cut by the file's start or end has no push-off to read it from) and
  // their mean serves every stance.
  auto good_of = [&](std::size_t k) {
    std::vector<std::size_t> good;
    for (std::size_t i = 0; i < n; ++i) {
      if (stance_of[i] == static_cast<int>(k) && vec(iF, i).dot(up_file) > cfg.cop_min_force_N) good.push_back(i);
    }
    return good;
  };
  double belt = 0.0;
  if (cfg.belt_speed_m_s) {
    belt = *cfg.belt_speed_m_s;
  } else {
    double sum = 0.0;
    int count = 0;
    for (std::size_t k = 0; k < g.stances.size(); ++k) {
      const Stance& st = g.stances[k];
      if (st.t0_s <= T.front() || st.t1_s >= T.back()) continue;
      const auto good = good_of(k);
      // Least-squares slope of the CoP along the walking axis over the window at the end.
      const double tw = st.t1_s - cfg.belt_window * (st.t1_s - st.t0_s);
      double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
      for (std::size_t i : good) {
        if (T[i] < tw) continue;
        const double x = T[i];
        const double y = vec(iP, i).dot(fwd_file);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        m += 1;
      }
      const double den = m * sxx - sx * sx;
      if (m >= 3 && den > 0.0) {
        sum += -(m * sxy - sx * sy) / den;
        ++count;
      }
    }
    belt = count > 0 ? sum / count : 0.0;
  }
  for (std::size_t k = 0; k < g.stances.size(); ++k) {
    Stance& st = g.stances[k];
    const auto good = good_of(k);
    if (good.size() < 3) {
      st.origin_file_t0 = good.empty() ? Vec3::Zero() : vec(iP, good.front());
      continue;
    }
    const double v = belt;
    st.belt_speed_m_s = v;
    double cmin = 1e9, cmax = -1e9;
    Vec3 mean = Vec3::Zero();
    for (std::size_t i : good) {
      const Vec3 p = vec(iP, i);
      const double c = p.dot(fwd_file) + v * (T[i] - st.t0_s);
      cmin = std::min(cmin, c);
      cmax = std::max(cmax, c);
      mean += p;
    }
    mean /= static_cast<double>(good.size());
    st.cop_range_m = cmax - cmin;
    // Mid-foot: middle of the excursion along the foot, the mean laterally and vertically.
    st.origin_file_t0 = mean + fwd_file * (0.5 * (cmin + cmax) - mean.dot(fwd_file));
  }
  // Raw h_a about the moving origin, with the CoP held where the force is too small.
  std::vector<Wrench> h(n, Wrench::Zero());
  std::vector<Vec3> cop(n, Vec3::Zero());
  std::vector<double> vert(n, 0.0);
  for (std::size_t k = 0; k < g.stances.size(); ++k) {
    const Stance& st = g.stances[k];
    std::optional<Vec3> held;
    // Backfill: the first good CoP in the foot frame serves the samples before it.
    for (std::size_t i = 0; i < n && !held; ++i) {
      if (stance_of[i] == static_cast<int>(k) && vec(iF, i).dot(up_file) > cfg.cop_min_force_N) {
        held = vec(iP, i) - (st.origin_file_t0 - fwd_file * st.belt_speed_m_s * (T[i] - st.t0_s));
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (stance_of[i] != static_cast<int>(k)) continue;
      const Vec3 origin = st.origin_file_t0 - fwd_file * st.belt_speed_m_s * (T[i] - st.t0_s);
      const Vec3 F = vec(iF, i);
      if (F.dot(up_file) > cfg.cop_min_force_N) held = vec(iP, i) - origin;
      const Vec3 r = held ? *held : Vec3::Zero();
      const Vec3 M = r.cross(F) + vec(iT, i);
      h[i].head<3>() = -scale * (C * F);
      h[i].tail<3>() = -scale * (C * M);
      cop[i] = C * r;
    }
  }
  for (std::size_t i = 0; i < n; ++i) vert[i] = scale * vec(iF, i).dot(up_file);
  // Resample: box filter one output period wide, centred on each output time.
  const double dt_out = 1.0 / cfg.rate_hz;
  const double half = 0.5 * dt_out;
  std::size_t lo = 0;
  const auto n_out = static_cast<std::size_t>(std::floor((T.back() - T.front()) * cfg.rate_hz + 1e-9)) + 1;
  for (std::size_t k_out = 0; k_out < n_out; ++k_out) {
    const double t = T.front() + static_cast<double>(k_out) * dt_out;
    while (lo < n && T[lo] < t - half) ++lo;
    GaitSample s;
    s.t_s = t;
    double w = 0.0;
    Vec3 cop_sum = Vec3::Zero();
    int votes = 0;
    int stance_k = -1;
    for (std::size_t i = lo; i < n && T[i] <= t + half; ++i) {
      s.h_a_PF += h[i];
      s.vertical_N += vert[i];
      cop_sum += cop[i];
      if (stance_of[i] >= 0) {
        ++votes;
        stance_k = stance_of[i];
      }
      w += 1.0;
    }
    if (w > 0.0) {
      s.h_a_PF /= w;
      s.vertical_N /= w;
      s.cop_PF = cop_sum / w;
    }
    s.stance = s.vertical_N > cfg.stance_force_N && votes > 0;
    s.stance_index = s.stance ? stance_k : -1;
    g.samples.push_back(s);
  }
  return g;
}

}  // namespace cdli::haptics::gait
