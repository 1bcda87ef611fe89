// SPDX-License-Identifier: Apache-2.0
// cdli-otd: one OTD problem per JSON line on stdin, one result per line on stdout, so that other
// tools can check the solver. Input: {"W": 6 rows of 8 (or 48 numbers, row-major), "h": [6],
// "tau_min": [8] or a number, "tau_max": [8] or a number, optional "g": [8], optional "h_ref":
// [6] (scale toward it when infeasible)}. Output: {"tau": [8], "status": "ok"|"scaled"|
// "infeasible"|"bad-input", "margin_N": m, "scale": s, "vertices": n} or {"error": "..."}.
#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <string>

#include "cdli/mechanics/otd.hpp"

using cdli::mech::kCables;
using nlohmann::json;

namespace {

void vec(const json& j, const char* key, int n, double* out, bool scalar_ok) {
  const json& v = j.at(key);
  if (scalar_ok && v.is_number()) {
    for (int i = 0; i < n; ++i) out[i] = v.get<double>();
    return;
  }
  if (!v.is_array() || static_cast<int>(v.size()) != n) throw std::runtime_error(std::string(key) + ": wrong size");
  for (int i = 0; i < n; ++i) out[i] = v.at(static_cast<std::size_t>(i)).get<double>();
}

double finite_or_null(double x) {
  return std::isfinite(x) ? x : 0.0;
}

int run() {
  std::string line;
  long n = 0;
  while (std::getline(std::cin, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json out;
    try {
      const json j = json::parse(line);
      cdli::mech::OtdProblem p;
      const json& W = j.at("W");
      if (W.is_array() && W.size() == 6 && W.at(0).is_array()) {
        for (int r = 0; r < 6; ++r) {
          const json& row = W.at(static_cast<std::size_t>(r));
          if (row.size() != static_cast<std::size_t>(kCables)) throw std::runtime_error("W: rows need 8 numbers");
          for (int c = 0; c < kCables; ++c) p.W(r, c) = row.at(static_cast<std::size_t>(c)).get<double>();
        }
      } else {
        double flat[6 * kCables];
        vec(j, "W", 6 * kCables, flat, false);
        for (int r = 0; r < 6; ++r) {
          for (int c = 0; c < kCables; ++c) p.W(r, c) = flat[r * kCables + c];
        }
      }
      vec(j, "h", 6, p.h.data(), false);
      vec(j, "tau_min", kCables, p.tau_min.data(), true);
      vec(j, "tau_max", kCables, p.tau_max.data(), true);
      if (j.contains("g")) vec(j, "g", kCables, p.g.data(), true);
      if (j.contains("h_ref")) {
        vec(j, "h_ref", 6, p.h_ref.data(), false);
        p.scale_from_ref = true;
      }
      p.count_polygon_vertices = true;
      const cdli::mech::OtdResult r = cdli::mech::solve_otd(p);
      out["tau"] = std::vector<double>(r.tau.data(), r.tau.data() + kCables);
      out["status"] = cdli::mech::to_string(r.status);
      out["margin_N"] = std::isfinite(r.margin_N) ? json(r.margin_N) : json(nullptr);
      out["scale"] = finite_or_null(r.scale);
      out["vertices"] = r.polygon_vertices;
    } catch (const std::exception& e) {
      out = json{{"error", "line " + std::to_string(n) + ": " + e.what()}};
    }
    std::cout << out.dump() << '\n';
  }
  return 0;
}

}  // namespace

int main() {
  try {
    return run();
  } catch (const std::exception& e) {  // I/O failure: nothing sensible left to print to
    std::cerr << "cdli-otd: " << e.what() << '\n';
    return 1;
  }
}
