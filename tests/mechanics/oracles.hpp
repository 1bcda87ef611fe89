// SPDX-License-Identifier: Apache-2.0
#pragma once
// Independent oracles for the mechanics tests. None of them uses the null-space reduction or
// any code of cdli_mechanics' OTD: plain KKT systems on all 8 tensions, solved by Gaussian
// elimination with partial pivoting on fixed-size arrays.
#include <array>
#include <cmath>
#include <cstdlib>
#include <string>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/types.hpp"

namespace cdli::mech::testing {

inline Machine shipped_machine() {
  Machine m;
  const std::string err = load_machine_file(default_config_path(), m);
  if (!err.empty()) std::abort();
  return m;
}

// Number of cases from the environment (ctest sets it per build), else `fallback`.
inline long env_count(const char* name, long fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atol(v) : fallback;
}

// Solves A x = b in place (n <= N), partial pivoting. Returns false if singular.
template <int N>
bool gauss_solve(std::array<std::array<double, N + 1>, N>& a, int n, std::array<double, N>& x) {
  for (int c = 0; c < n; ++c) {
    int p = c;
    for (int r = c + 1; r < n; ++r) {
      if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
    }
    if (std::fabs(a[p][c]) < 1e-13) return false;
    std::swap(a[p], a[c]);
    for (int r = c + 1; r < n; ++r) {
      const double f = a[r][c] / a[c][c];
      if (f == 0.0) continue;
      for (int k = c; k <= n; ++k) a[r][k] -= f * a[c][k];
    }
  }
  for (int r = n - 1; r >= 0; --r) {
    double s = a[r][n];
    for (int k = r + 1; k < n; ++k) s -= a[r][k] * x[k];
    x[r] = s / a[r][r];
  }
  return true;
}

struct OracleResult {
  bool feasible{false};
  Tensions tau{Tensions::Zero()};
  double cost{INFINITY};
  int candidates{0};
};

// Brute-force active set: for every choice of cables at a bound (each free cable at lower,
// upper or neither; cables with tau_min == tau_max always at their bound), solve the
// equality-constrained QP on all 8 variables with the full KKT system
//   [G  C^T] [tau]   [0]
//   [C   0 ] [nu ] = [d],  C = [W; E_A],
// keep solutions within the bounds whose multipliers have the KKT signs, return the best. With 6
// equalities at most 2 further constraints can be active at a nondegenerate optimum, so the
// enumeration stops at 2 (the system is overdetermined beyond).
inline OracleResult brute_force_otd(const WrenchMatrix& W, const Wrench& h, const Tensions& lo, const Tensions& hi,
                                    const Tensions& g, double tol) {
  OracleResult best;
  std::array<int, kCables> fixed{};  // 0 free, -1 at lower, +1 at upper, 2 equality
  int n_eq = 0;
  for (int i = 0; i < kCables; ++i) {
    if (hi(i) - lo(i) <= tol) {
      fixed[static_cast<std::size_t>(i)] = 2;
      ++n_eq;
    }
  }
  std::array<int, kCables> state{};
  // Enumerate all 3^8 patterns, skip those with too many active constraints.
  int total = 1;
  for (int i = 0; i < kCables; ++i) total *= 3;
  for (int code = 0; code < total; ++code) {
    int c = code;
    int n_act = n_eq;
    bool skip = false;
    for (int i = 0; i < kCables; ++i) {
      const int s = c % 3 - 1;  // -1, 0, +1
      c /= 3;
      if (fixed[static_cast<std::size_t>(i)] == 2) {
        if (s != 0) skip = true;
        state[static_cast<std::size_t>(i)] = 2;
      } else {
        state[static_cast<std::size_t>(i)] = s;
        if (s != 0) ++n_act;
      }
    }
    if (skip || n_act > 2) continue;
    constexpr int kMax = kCables + 6 + 2;
    const int n = kCables + 6 + n_act;
    std::array<std::array<double, kMax + 1>, kMax> a{};
    for (int i = 0; i < kCables; ++i) a[static_cast<std::size_t>(i)][static_cast<std::size_t>(i)] = g(i);
    for (int r = 0; r < 6; ++r) {
      for (int i = 0; i < kCables; ++i) {
        a[static_cast<std::size_t>(kCables + r)][static_cast<std::size_t>(i)] = W(r, i);
        a[static_cast<std::size_t>(i)][static_cast<std::size_t>(kCables + r)] = W(r, i);
      }
      a[static_cast<std::size_t>(kCables + r)][static_cast<std::size_t>(n)] = h(r);
    }
    std::array<int, 2> act_idx{};
    int k = 0;
    for (int i = 0; i < kCables; ++i) {
      const int s = state[static_cast<std::size_t>(i)];
      if (s == 0) continue;
      const int row = kCables + 6 + k;
      a[static_cast<std::size_t>(row)][static_cast<std::size_t>(i)] = 1.0;
      a[static_cast<std::size_t>(i)][static_cast<std::size_t>(row)] = 1.0;
      a[static_cast<std::size_t>(row)][static_cast<std::size_t>(n)] = s > 0 ? hi(i) : lo(i);
      act_idx[static_cast<std::size_t>(k++)] = i;
    }
    std::array<double, kMax> x{};
    if (!gauss_solve<kMax>(a, n, x)) continue;
    ++best.candidates;
    Tensions tau;
    for (int i = 0; i < kCables; ++i) tau(i) = x[static_cast<std::size_t>(i)];
    bool ok = true;
    for (int i = 0; i < kCables && ok; ++i) ok = tau(i) >= lo(i) - tol && tau(i) <= hi(i) + tol;
    // KKT signs: G tau + W^T nu + E^T mu = 0 with the multipliers as solved; an active lower
    // bound needs mu <= 0 (it pushes tau up), an upper bound mu >= 0.
    for (int j = 0; j < k && ok; ++j) {
      const int i = act_idx[static_cast<std::size_t>(j)];
      const double mu = x[static_cast<std::size_t>(kCables + 6 + j)];
      const int s = state[static_cast<std::size_t>(i)];
      const double scale = 1e-9 * (1.0 + std::fabs(g(i) * tau(i)));
      if (s == -1 && mu > scale) ok = false;
      if (s == 1 && mu < -scale) ok = false;
    }
    if (!ok) continue;
    double cost = 0.0;
    for (int i = 0; i < kCables; ++i) cost += 0.5 * g(i) * tau(i) * tau(i);
    if (cost < best.cost) {
      best.cost = cost;
      best.tau = tau;
      best.feasible = true;
    }
  }
  return best;
}

// Margin oracle in tension space: max eps s.t. W tau = h, lo + eps <= tau <= hi - eps (cables
// with lo == hi are fixed and excluded), by enumerating the vertices of the 9-variable LP: the
// 6 equalities plus 3 active bounds (or fixed cables), each a 9x9 system.
inline double brute_force_margin(const WrenchMatrix& W, const Wrench& h, const Tensions& lo, const Tensions& hi,
                                 double tol) {
  std::array<int, 2 * kCables> rows{};  // bound id: 2 i (lower), 2 i + 1 (upper)
  int nr = 0;
  std::array<bool, kCables> eq{};
  int n_eq = 0;
  for (int i = 0; i < kCables; ++i) {
    eq[static_cast<std::size_t>(i)] = hi(i) - lo(i) <= tol;
    if (eq[static_cast<std::size_t>(i)]) {
      ++n_eq;
      continue;
    }
    rows[static_cast<std::size_t>(nr++)] = 2 * i;
    rows[static_cast<std::size_t>(nr++)] = 2 * i + 1;
  }
  const int need = 3 - n_eq;  // 9 unknowns: 6 equalities + fixed cables + this many bounds
  double best = -INFINITY;
  auto try_set = [&](const std::array<int, 3>& pick, int npick) {
    constexpr int kN = kCables + 1;
    std::array<std::array<double, kN + 1>, kN> a{};
    int r = 0;
    for (int q = 0; q < 6; ++q, ++r) {
      for (int i = 0; i < kCables; ++i) a[static_cast<std::size_t>(r)][static_cast<std::size_t>(i)] = W(q, i);
      a[static_cast<std::size_t>(r)][kN] = h(q);
    }
    for (int i = 0; i < kCables; ++i) {
      if (!eq[static_cast<std::size_t>(i)]) continue;
      a[static_cast<std::size_t>(r)][static_cast<std::size_t>(i)] = 1.0;
      a[static_cast<std::size_t>(r++)][kN] = lo(i);
    }
    for (int j = 0; j < npick; ++j, ++r) {
      const int id = pick[static_cast<std::size_t>(j)];
      const int i = id / 2;
      a[static_cast<std::size_t>(r)][static_cast<std::size_t>(i)] = 1.0;
      if (id % 2 == 0) {  // tau_i = lo_i + eps
        a[static_cast<std::size_t>(r)][kCables] = -1.0;
        a[static_cast<std::size_t>(r)][kN] = lo(i);
      } else {  // tau_i = hi_i - eps
        a[static_cast<std::size_t>(r)][kCables] = 1.0;
        a[static_cast<std::size_t>(r)][kN] = hi(i);
      }
    }
    if (r != kN) return;
    std::array<double, kN> x{};
    if (!gauss_solve<kN>(a, kN, x)) return;
    const double eps = x[kCables];
    for (int i = 0; i < kCables; ++i) {
      if (eq[static_cast<std::size_t>(i)]) continue;
      const double t = x[static_cast<std::size_t>(i)];
      if (t < lo(i) + eps - 1e-7 || t > hi(i) - eps + 1e-7) return;
    }
    best = std::fmax(best, eps);
  };
  if (need <= 0) return 0.0;
  std::array<int, 3> pick{};
  if (need == 1) {
    for (int a = 0; a < nr; ++a) {
      pick[0] = rows[static_cast<std::size_t>(a)];
      try_set(pick, 1);
    }
  } else if (need == 2) {
    for (int a = 0; a < nr; ++a) {
      for (int b = a + 1; b < nr; ++b) {
        pick[0] = rows[static_cast<std::size_t>(a)];
        pick[1] = rows[static_cast<std::size_t>(b)];
        try_set(pick, 2);
      }
    }
  } else {
    for (int a = 0; a < nr; ++a) {
      for (int b = a + 1; b < nr; ++b) {
        for (int c = b + 1; c < nr; ++c) {
          pick = {rows[static_cast<std::size_t>(a)], rows[static_cast<std::size_t>(b)],
                  rows[static_cast<std::size_t>(c)]};
          try_set(pick, 3);
        }
      }
    }
  }
  return best;
}

}  // namespace cdli::mech::testing
