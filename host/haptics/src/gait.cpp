// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/gait.hpp"

#include <algorithm>
#include <cctype>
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

namespace {
std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

int MotTable::find_nocase(const std::string& name) const {
  const std::string l = lower(name);
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (lower(names[i]) == l) return static_cast<int>(i);
  }
  return -1;
}

std::string MotTable::where(std::size_t row) const {
  const std::string src = source.empty() ? std::string("gait") : source;
  if (row < line_of_row.size()) return src + ":" + std::to_string(line_of_row[row]);
  return src + ": row " + std::to_string(row + 1);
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

// Concatenation without temporaries (clang-tidy's performance-inefficient-string-concatenation).
template <class... A>
std::string cat(const A&... a) {
  std::string s;
  ((s += a), ...);
  return s;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return {};
  const auto b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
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
  t.source = name;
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
      const std::string key = trim(line.substr(0, eq));
      const std::string val = trim(line.substr(eq + 1));
      double v = 0.0;
      if (key == "nRows" && to_double(val, v)) t.header_rows = static_cast<int>(v);
      if (key == "nColumns" && to_double(val, v)) header_cols = static_cast<int>(v);
      if (key == "inDegrees") t.in_degrees = val == "yes";
      const std::string lk = lower(key);
      if (lk == "mass" || lk == "mass_kg" || lk == "subject_mass" || lk == "subject_mass_kg" || lk == "body_mass" ||
          lk == "body_mass_kg") {
        if (!to_double(val, v) || !(v > 0.0)) {
          error = cat(name, ":", std::to_string(lineno), ": header key '", key, "': not a positive mass: '", val, "'");
          return std::nullopt;
        }
        t.header_mass_kg = v;
      }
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
    t.line_of_row.push_back(lineno);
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

namespace {

// One naming scheme: the column names of a foot from its force / CoP / torque patterns, where
// "%c" stands for the axis letter.
struct Scheme {
  const char* force;
  const char* cop;
  const char* torque;
};

std::string expand(const char* pattern, char axis) {
  std::string s(pattern);
  const auto p = s.find("%c");
  if (p != std::string::npos) s.replace(p, 2, 1, axis);
  return s;
}

FootColumns from_scheme(const Scheme& sc) {
  FootColumns c;
  const char ax[3] = {'x', 'y', 'z'};
  for (std::size_t k = 0; k < 3; ++k) {
    c.force[k] = expand(sc.force, ax[k]);
    c.cop[k] = expand(sc.cop, ax[k]);
    c.torque[k] = expand(sc.torque, ax[k]);
  }
  return c;
}

// Resolves every name of `c` against the table (case-insensitive) to the table's spelling.
bool resolve(const MotTable& t, FootColumns& c) {
  auto one = [&](std::string& n) {
    const int i = t.find_nocase(n);
    if (i < 0) return false;
    n = t.names[static_cast<std::size_t>(i)];
    return true;
  };
  bool ok = one(c.time);
  for (std::size_t k = 0; k < 3; ++k) ok = one(c.force[k]) && one(c.cop[k]) && one(c.torque[k]) && ok;
  return ok;
}

std::string column_list(const MotTable& t) {
  std::string s;
  for (std::size_t i = 0; i < t.names.size(); ++i) s += (i == 0 ? "" : ", ") + t.names[i];
  return s;
}

}  // namespace

std::optional<std::array<FootColumns, 2>> detect_columns(const MotTable& table, std::string& error) {
  // {left, right} per scheme, the most common first.
  static const Scheme kSchemes[][2] = {
      {{"1_ground_force_v%c", "1_ground_force_p%c", "1_ground_torque_%c"},
       {"ground_force_v%c", "ground_force_p%c", "ground_torque_%c"}},
      {{"l_ground_force_v%c", "l_ground_force_p%c", "l_ground_torque_%c"},
       {"r_ground_force_v%c", "r_ground_force_p%c", "r_ground_torque_%c"}},
      {{"left_ground_force_v%c", "left_ground_force_p%c", "left_ground_torque_%c"},
       {"right_ground_force_v%c", "right_ground_force_p%c", "right_ground_torque_%c"}},
      {{"ground_force_l_v%c", "ground_force_l_p%c", "ground_torque_l_%c"},
       {"ground_force_r_v%c", "ground_force_r_p%c", "ground_torque_r_%c"}},
      {{"calcn_l_force_v%c", "calcn_l_force_p%c", "calcn_l_torque_%c"},
       {"calcn_r_force_v%c", "calcn_r_force_p%c", "calcn_r_torque_%c"}},
  };
  for (const auto& sc : kSchemes) {
    std::array<FootColumns, 2> c{from_scheme(sc[0]), from_scheme(sc[1])};
    if (resolve(table, c[0]) && resolve(table, c[1])) return c;
  }
  error = table.source +
          ": no known ground-reaction column scheme (ground_force_vx + 1_ground_force_vx, "
          "r_/l_ground_force_vx, ground_force_r_vx/ground_force_l_vx, calcn_r_force_vx/"
          "calcn_l_force_vx) is complete; columns found: " +
          column_list(table) + ". Give a column map (docs/gait.md).";
  return std::nullopt;
}

std::optional<std::array<FootColumns, 2>> parse_column_map(const std::string& text, const std::string& name,
                                                           std::string& error) {
  std::array<FootColumns, 2> c{left_foot_columns(), right_foot_columns()};
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    line = trim(line);
    if (line.empty()) continue;
    const auto eq = line.find('=');
    const std::string at = name + ":" + std::to_string(lineno) + ": ";
    if (eq == std::string::npos) {
      error = cat(at, "expected 'key = value', got '", line, "'");
      return std::nullopt;
    }
    const std::string key = trim(line.substr(0, eq));
    const auto vals = split_ws(line.substr(eq + 1));
    if (key == "time") {
      if (vals.size() != 1) {
        error = at + "'time' takes one column name";
        return std::nullopt;
      }
      c[0].time = c[1].time = vals[0];
      continue;
    }
    const auto dot = key.find('.');
    const std::string foot = key.substr(0, dot);
    const std::string what = dot == std::string::npos ? std::string() : key.substr(dot + 1);
    std::size_t f = 0;
    if (foot == "left") {
      f = 0;
    } else if (foot == "right") {
      f = 1;
    } else {
      error = cat(at, "unknown key '", key, "' (time, left.force, left.cop, left.torque, right.force, ...)");
      return std::nullopt;
    }
    std::array<std::string, 3>* dst = nullptr;
    if (what == "force") dst = &c[f].force;
    if (what == "cop") dst = &c[f].cop;
    if (what == "torque") dst = &c[f].torque;
    if (dst == nullptr) {
      error = cat(at, "unknown key '", key, "' (force, cop or torque after '", foot, ".')");
      return std::nullopt;
    }
    if (vals.size() != 3) {
      error = cat(at, "'", key, "' takes three column names (x y z), got ", std::to_string(vals.size()));
      return std::nullopt;
    }
    for (std::size_t k = 0; k < 3; ++k) (*dst)[k] = vals[k];
  }
  return c;
}

std::optional<std::array<FootColumns, 2>> load_column_map(const std::string& path, std::string& error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    error = path + ": cannot open";
    return std::nullopt;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_column_map(ss.str(), path, error);
}

std::optional<Gait> convert(const MotTable& table, const FootColumns& cols, const GaitConfig& cfg, std::string& error) {
  auto col = [&](const std::string& n, int& idx) {
    idx = table.find(n);
    if (idx < 0) idx = table.find_nocase(n);
    if (idx < 0) {
      error = (table.source.empty() ? std::string("gait") : table.source) + ": no column '" + n +
              "'; columns found: " + column_list(table);
    }
    return idx >= 0;
  };
  int it = -1;
  std::array<int, 3> iF{}, iP{}, iT{};
  if (!col(cols.time, it)) return std::nullopt;
  for (std::size_t k = 0; k < 3; ++k) {
    if (!col(cols.force[k], iF[k]) || !col(cols.cop[k], iP[k]) || !col(cols.torque[k], iT[k])) return std::nullopt;
  }
  const double subject_kg = cfg.use_header_mass && table.header_mass_kg ? *table.header_mass_kg : cfg.subject_mass_kg;
  if (!(subject_kg > 0.0) || !(cfg.target_mass_kg > 0.0) || !(cfg.rate_hz > 0.0) || !std::isfinite(subject_kg) ||
      !std::isfinite(cfg.target_mass_kg) || !std::isfinite(cfg.rate_hz)) {
    error = "gait: masses and rate must be positive";
    return std::nullopt;
  }
  const std::size_t n = table.rows();
  const auto& T = table.columns[static_cast<std::size_t>(it)];
  for (std::size_t i = 1; i < n; ++i) {
    if (!(T[i] > T[i - 1])) {
      error = table.where(i) + ": time " + std::to_string(T[i]) +
              " not increasing (previous row: " + std::to_string(T[i - 1]) + ")";
      return std::nullopt;
    }
  }
  auto vec = [&](const std::array<int, 3>& idx, std::size_t i) {
    return Vec3(table.columns[static_cast<std::size_t>(idx[0])][i], table.columns[static_cast<std::size_t>(idx[1])][i],
                table.columns[static_cast<std::size_t>(idx[2])][i]);
  };
  const double scale = cfg.target_mass_kg / subject_kg;
  const Mat3& C = cfg.file_to_PF;
  // The vertical axis of the file is the PF z axis mapped back; the forward axis its x.
  const Vec3 up_file = C.transpose() * Vec3::UnitZ();
  const Vec3 fwd_file = C.transpose() * Vec3::UnitX();

  Gait g;
  g.scale = scale;
  g.subject_mass_kg = subject_kg;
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
  // A CoP is good where the force carries it, and not an outlier: within cop_outlier_m of the
  // stance's median CoP (per axis, over the samples above the force threshold), so that a junk
  // value above the threshold cannot move the origin or reach the moment.
  std::vector<Vec3> median(g.stances.size(), Vec3::Zero());
  {
    std::vector<std::vector<double>> ax(3);
    for (std::size_t k = 0; k < g.stances.size(); ++k) {
      for (auto& a : ax) a.clear();
      for (std::size_t i = 0; i < n; ++i) {
        if (stance_of[i] != static_cast<int>(k) || !(vec(iF, i).dot(up_file) > cfg.cop_min_force_N)) continue;
        const Vec3 p = vec(iP, i);
        for (std::size_t a = 0; a < 3; ++a) ax[a].push_back(p(static_cast<Eigen::Index>(a)));
      }
      for (std::size_t a = 0; a < 3; ++a) {
        if (ax[a].empty()) continue;
        auto mid = ax[a].begin() + static_cast<std::ptrdiff_t>(ax[a].size() / 2);
        std::nth_element(ax[a].begin(), mid, ax[a].end());
        median[k](static_cast<Eigen::Index>(a)) = *mid;
      }
    }
  }
  auto good = [&](std::size_t i) {
    const int k = stance_of[i];
    return k >= 0 && vec(iF, i).dot(up_file) > cfg.cop_min_force_N &&
           (vec(iP, i) - median[static_cast<std::size_t>(k)]).norm() <= cfg.cop_outlier_m;
  };
  // Per stance: belt speed, the foot-fixed origin. The belt is estimated on the complete
  // stances only (a stance cut by the file's start or end has no push-off to read it from) and
  // their mean serves every stance.
  auto good_of = [&](std::size_t k) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < n; ++i) {
      if (stance_of[i] == static_cast<int>(k) && good(i)) out.push_back(i);
    }
    return out;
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
      const auto gd = good_of(k);
      // Least-squares slope of the CoP along the walking axis over the window at the end.
      const double tw = st.t1_s - cfg.belt_window * (st.t1_s - st.t0_s);
      double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
      for (std::size_t i : gd) {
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
    const auto gd = good_of(k);
    if (gd.size() < 3) {
      st.origin_file_t0 = gd.empty() ? median[k] : vec(iP, gd.front());
      continue;
    }
    const double v = belt;
    st.belt_speed_m_s = v;
    double cmin = 1e9, cmax = -1e9;
    Vec3 mean = Vec3::Zero();
    for (std::size_t i : gd) {
      const Vec3 p = vec(iP, i);
      const double c = p.dot(fwd_file) + v * (T[i] - st.t0_s);
      cmin = std::min(cmin, c);
      cmax = std::max(cmax, c);
      mean += p;
    }
    mean /= static_cast<double>(gd.size());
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
      if (stance_of[i] == static_cast<int>(k) && good(i)) {
        held = vec(iP, i) - (st.origin_file_t0 - fwd_file * st.belt_speed_m_s * (T[i] - st.t0_s));
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (stance_of[i] != static_cast<int>(k)) continue;
      const Vec3 origin = st.origin_file_t0 - fwd_file * st.belt_speed_m_s * (T[i] - st.t0_s);
      const Vec3 F = vec(iF, i);
      if (good(i)) {
        held = vec(iP, i) - origin;
      } else {
        ++g.cop_rejected;
      }
      const Vec3 r = held ? *held : Vec3::Zero();
      const Vec3 M = r.cross(F) + vec(iT, i);
      h[i].head<3>() = -scale * (C * F);
      h[i].tail<3>() = -scale * (C * M);
      cop[i] = C * r;
    }
  }
  for (std::size_t i = 0; i < n; ++i) vert[i] = scale * vec(iF, i).dot(up_file);
  // Resample: box filter one output period wide, centred on each output time; where the box is
  // empty (input slower than the output), linear interpolation between the neighbours.
  const double dt_out = 1.0 / cfg.rate_hz;
  const double half = 0.5 * dt_out;
  std::size_t lo = 0;
  const auto n_out = static_cast<std::size_t>(std::floor((T.back() - T.front()) * cfg.rate_hz + 1e-9)) + 1;
  g.samples.reserve(n_out);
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
    } else {
      // lo is the first input after the box (T[lo] > t + half), lo - 1 the last before it.
      const std::size_t i1 = std::min(lo, n - 1);
      const std::size_t i0 = i1 == 0 ? 0 : i1 - 1;
      const double span = T[i1] - T[i0];
      const double a = span > 0.0 ? std::clamp((t - T[i0]) / span, 0.0, 1.0) : 0.0;
      s.h_a_PF = (1.0 - a) * h[i0] + a * h[i1];
      s.vertical_N = (1.0 - a) * vert[i0] + a * vert[i1];
      s.cop_PF = (1.0 - a) * cop[i0] + a * cop[i1];
      const std::size_t near = a < 0.5 ? i0 : i1;
      if (stance_of[i0] >= 0 && stance_of[i1] >= 0) {
        votes = 1;
        stance_k = stance_of[near];
      }
    }
    s.stance = s.vertical_N > cfg.stance_force_N && votes > 0;
    s.stance_index = s.stance ? stance_k : -1;
    g.samples.push_back(s);
  }
  return g;
}

}  // namespace cdli::haptics::gait
