// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/otd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cdli::mech {

const char* to_string(OtdStatus s) noexcept {
  switch (s) {
    case OtdStatus::Ok:
      return "ok";
    case OtdStatus::Scaled:
      return "scaled";
    case OtdStatus::Infeasible:
      return "infeasible";
    case OtdStatus::BadInput:
      return "bad-input";
  }
  return "?";
}

double otd_feasibility_tol(const OtdProblem& prob) noexcept {
  return 1e-10 * (1.0 + std::fmax(prob.tau_max.cwiseAbs().maxCoeff(), prob.tau_min.cwiseAbs().maxCoeff()));
}

namespace {

using Vec2 = Eigen::Vector2d;
constexpr int kRows = 2 * kCables;  // two bounds per cable
constexpr int kWrenchDim = 6;
// Smallest LU pivot relative to the largest below which W S^-1 counts as singular (the pose has
// lost a wrench direction).
constexpr double kSingularRatio = 1e-10;
// A null-space row this small means the cable's tension is fixed by W alone.
constexpr double kTinyRow2 = 1e-28;

// The reduced problem in scaled space sigma = S tau, S = sqrt(G).
//
// The null space comes from Gaussian elimination on A^T = (W S^-1)^T (8 x 6) with partial
// pivoting over the cables: step k picks the cable with the largest remaining entry in wrench
// row k and eliminates it from the other cables, so the multipliers are bounded by 1 and the 6
// pivot cables are a well-conditioned basis; the 2 cables never picked parametrize the null
// space. Every step is one 8-wide column update, no 8 x 8 orthogonal factor is formed.
struct Reduced {
  Tensions s;
  Tensions inv_s;
  Tensions lo, hi;                   // scaled bounds
  Tensions n0;                       // the orthonormal null-space basis N of W S^-1, column 0
  Tensions n1;                       // column 1
  Tensions inv_row_norm;             // 1 / |row i of N|
  Tensions l[kWrenchDim];            // the multipliers of step k (zero on the cables picked up to k)
  double u[kWrenchDim][kWrenchDim];  // u[k][c >= k]: the pivot cable's row after step k
  double inv_piv[kWrenchDim];
  int piv[kWrenchDim];  // the cable picked at step k
  bool eq[kCables];     // tau_min == tau_max (a flagged cable)
  int n_eq{0};
};

// The index of the largest of 8 values, as a tournament of selects (no data-dependent branch,
// no long compare chain); ties go to the lower index.
int argmax8(const Tensions& v) {
  int i[4];
  double m[4];
  for (int k = 0; k < 4; ++k) {
    const int e = 2 * k;
    const bool hi = v(e + 1) > v(e);
    i[k] = hi ? e + 1 : e;
    m[k] = hi ? v(e + 1) : v(e);
  }
  const bool b1 = m[1] > m[0];
  const bool b3 = m[3] > m[2];
  const int i03 = b1 ? i[1] : i[0];
  const double m03 = b1 ? m[1] : m[0];
  const int i47 = b3 ? i[3] : i[2];
  const double m47 = b3 ? m[3] : m[2];
  return m47 > m03 ? i47 : i03;
}

bool reduce(const OtdProblem& p, Reduced& r) {
  r.s = p.g.cwiseSqrt();
  r.inv_s = r.s.cwiseInverse();
  r.lo = r.s.cwiseProduct(p.tau_min);
  r.hi = r.s.cwiseProduct(p.tau_max);
  Tensions col[kWrenchDim];  // column c of A^T: wrench row c over the cables
  double amax = 0.0;
  for (int c = 0; c < kWrenchDim; ++c) {
    col[c] = p.W.row(c).transpose().cwiseProduct(r.inv_s);
    amax = std::max(amax, col[c].cwiseAbs().maxCoeff());
  }
  // Extreme weights (W / sqrt(g) near the doubles' range) would overflow in the elimination:
  // such a matrix counts as singular.
  if (!(amax > 0.0) || !(amax <= 1e300)) return false;
  Tensions unpicked = Tensions::Ones();
  double piv_max = 0.0;
  double piv_min = kInf;
  for (int k = 0; k < kWrenchDim; ++k) {
    const Tensions cand = col[k].cwiseAbs().cwiseProduct(unpicked);
    const int pk = argmax8(cand);
    // All unpicked entries exactly zero: the tie went to any cable, maybe a picked one, whose
    // own entry says nothing; the masked value is the pivot's magnitude.
    const double mag = cand(pk);
    if (!(mag > 0.0)) return false;
    const double pivot = col[k](pk);
    r.piv[k] = pk;
    unpicked(pk) = 0.0;
    piv_max = std::max(piv_max, mag);
    piv_min = std::min(piv_min, mag);
    const double inv = 1.0 / pivot;
    r.inv_piv[k] = inv;
    r.l[k] = col[k].cwiseProduct(unpicked) * inv;
    r.u[k][k] = pivot;
    for (int c = k + 1; c < kWrenchDim; ++c) {
      const double up = col[c](pk);
      r.u[k][c] = up;
      col[c] -= r.l[k] * up;
    }
  }
  if (piv_min < kSingularRatio * piv_max) return false;  // singular pose
  // The two unpicked cables q: row q of the elimination E (E A^T has a zero row there) is a
  // null vector. With B the 6 pivot columns of A, y_B = -B^-1 a_q solves L1^T y_B = -l(q) (L1
  // the unit lower factor, l(q) the multipliers of q): back substitution, each sum ordered so
  // that the newest term comes last (the dependency chain is one multiply-add per step).
  int q[2] = {0, 0};
  int nq = 0;
  for (int i = 0; i < kCables; ++i) {
    if (unpicked(i) != 0.0 && nq < 2) q[nq++] = i;
  }
  Tensions v[2];
  for (int c = 0; c < 2; ++c) {
    double y[kWrenchDim];
    for (int k = kWrenchDim - 1; k >= 0; --k) {
      double acc = -r.l[k](q[c]);
      for (int j = kWrenchDim - 1; j > k; --j) acc -= r.l[k](r.piv[j]) * y[j];
      y[k] = acc;
    }
    v[c].setZero();
    v[c](q[c]) = 1.0;
    for (int k = 0; k < kWrenchDim; ++k) v[c](r.piv[k]) = y[k];
  }
  // Orthonormal by Gram-Schmidt, twice for orthogonality to rounding.
  r.n0 = v[0] / v[0].norm();
  v[1] -= r.n0.dot(v[1]) * r.n0;
  v[1] -= r.n0.dot(v[1]) * r.n0;
  r.n1 = v[1] / v[1].norm();
  r.inv_row_norm = (r.n0.cwiseAbs2() + r.n1.cwiseAbs2()).cwiseSqrt().cwiseInverse();
  const double eq_tol = otd_feasibility_tol(p);
  r.n_eq = 0;
  for (int i = 0; i < kCables; ++i) {
    r.eq[i] = (r.hi(i) - r.lo(i)) <= eq_tol;
    r.n_eq += r.eq[i] ? 1 : 0;
  }
  return true;
}

// The minimum-norm solution sigma_p of W S^-1 sigma = h: a basic solution (the two unpicked
// cables at zero; A = U~^T E^-T, so U~^T w = h by forward substitution and x = E^T w) minus its
// null-space component.
Tensions particular(const Reduced& r, const Wrench& h) {
  double w[kWrenchDim];
  for (int j = 0; j < kWrenchDim; ++j) {
    double acc = h(j);
    for (int k = 0; k < j; ++k) acc -= r.u[k][j] * w[k];
    w[j] = acc * r.inv_piv[j];
  }
  for (int k = kWrenchDim - 1; k >= 0; --k) {
    double acc = w[k];
    for (int j = kWrenchDim - 1; j > k; --j) acc -= r.l[k](r.piv[j]) * w[j];
    w[k] = acc;
  }
  Tensions x = Tensions::Zero();
  for (int k = 0; k < kWrenchDim; ++k) x(r.piv[k]) = w[k];
  return x - r.n0 * r.n0.dot(x) - r.n1 * r.n1.dot(x);
}

// ---- the minimum-norm point of the polygon ----

// a . lambda <= b, or == b for an equality (permanent) line.
struct Line {
  double ax{0.0};
  double ay{0.0};
  double b{0.0};
  int id{-1};  // index into HalfPlanes, -1 for an equality line
};

struct HalfPlanes {
  double ax[kRows];
  double ay[kRows];
  double b[kRows];  // the exact bound, not relaxed
  double inv_norm[kRows];
  int n{0};
  bool fixed_infeasible{false};  // a cable fixed by W alone lies outside its bounds
};

// Inequalities of the non-equality cables in scaled space.
void half_planes(const Reduced& r, const Tensions& sp, double tol, HalfPlanes& hp) {
  hp.n = 0;
  hp.fixed_infeasible = false;
  for (int i = 0; i < kCables; ++i) {
    if (r.eq[i]) continue;
    const double up = r.hi(i) - sp(i);
    const double dn = sp(i) - r.lo(i);
    const double n2 = r.n0[i] * r.n0[i] + r.n1[i] * r.n1[i];
    if (n2 < kTinyRow2) {  // this cable's tension is fixed by W alone
      if (up < -tol || dn < -tol) hp.fixed_infeasible = true;
      continue;
    }
    const double inv_norm = r.inv_row_norm(i);
    hp.ax[hp.n] = r.n0[i];
    hp.ay[hp.n] = r.n1[i];
    hp.inv_norm[hp.n] = inv_norm;
    hp.b[hp.n++] = up;
    hp.ax[hp.n] = -r.n0[i];
    hp.ay[hp.n] = -r.n1[i];
    hp.inv_norm[hp.n] = inv_norm;
    hp.b[hp.n++] = dn;
  }
}

Line hp_line(const HalfPlanes& hp, int j) {
  return Line{hp.ax[j], hp.ay[j], hp.b[j], j};
}

Vec2 project(const Line& l) {
  const double k = l.b / (l.ax * l.ax + l.ay * l.ay);
  return {l.ax * k, l.ay * k};
}

// The intersection of two lines, false when (nearly) parallel.
bool intersect(const Line& l1, const Line& l2, Vec2& x) {
  const double det = l1.ax * l2.ay - l1.ay * l2.ax;
  // |det| <= 1e-12 |a1| |a2|, squared.
  if (!(det * det > 1e-24 * (l1.ax * l1.ax + l1.ay * l1.ay) * (l2.ax * l2.ax + l2.ay * l2.ay))) return false;
  const double inv = 1.0 / det;
  x = Vec2((l1.b * l2.ay - l2.b * l1.ay) * inv, (l1.ax * l2.b - l2.ax * l1.b) * inv);
  return x.allFinite();
}

bool satisfies(const Line& l, const Vec2& x, double tol) {
  return l.ax * x.x() + l.ay * x.y() <= l.b + tol;
}

struct QpOut {
  bool feasible{false};
  Vec2 lambda{Vec2::Zero()};
  int iterations{0};
};

struct EqualityLines {
  Line e[2];
  int n{0};
  bool inconsistent{false};
};

// The independent equality lines n_i . lambda = lo_i - sp_i of the flagged cables (at most 2).
EqualityLines equality_lines(const Reduced& r, const Tensions& sp, double tol) {
  EqualityLines el;
  for (int i = 0; i < kCables; ++i) {
    if (!r.eq[i]) continue;
    const Line l{r.n0[i], r.n1[i], r.lo(i) - sp(i), -1};
    const double n2 = l.ax * l.ax + l.ay * l.ay;
    if (n2 < kTinyRow2) {
      if (std::fabs(l.b) > tol) el.inconsistent = true;
      continue;
    }
    if (el.n == 0) {
      el.e[el.n++] = l;
    } else if (el.n == 1) {
      const Line& l0 = el.e[0];
      const double det = l0.ax * l.ay - l0.ay * l.ax;
      if (std::fabs(det) > 1e-9 * std::sqrt((l0.ax * l0.ax + l0.ay * l0.ay) * n2)) el.e[el.n++] = l;
    }
  }
  return el;
}

// Every equality cable, including redundant ones, holds at x.
bool equalities_hold(const Reduced& r, const Tensions& sp, const Vec2& x, double tol) {
  for (int i = 0; i < kCables; ++i) {
    if (r.eq[i] && std::fabs(r.n0[i] * x.x() + r.n1[i] * x.y() - (r.lo(i) - sp(i))) > tol) return false;
  }
  return true;
}

int most_violated(const HalfPlanes& hp, const Vec2& x, double tol) {
  int p = -1;
  double worst = 0.0;
  for (int j = 0; j < hp.n; ++j) {
    const double v = hp.ax[j] * x.x() + hp.ay[j] * x.y() - hp.b[j];
    // Violated beyond tol (in sigma); the deepest by distance (v / |a|) is added first.
    const double depth = v > tol ? v * hp.inv_norm[j] : 0.0;
    const bool deeper = depth > worst;
    p = deeper ? j : p;
    worst = deeper ? depth : worst;
  }
  return p;
}

// Exhaustive fallback, bounded (16 projections, 120 vertices, 16 checks each): the optimum is
// the projection of the origin onto the affine set of its active lines, so it is among these.
QpOut min_norm_enumerate(const HalfPlanes& hp, const EqualityLines& el, const Reduced& r, const Tensions& sp,
                         double tol) {
  QpOut o;
  double best = kInf;
  auto consider = [&](const Vec2& c) {
    const double c2 = c.squaredNorm();
    if (!(c2 < best) || most_violated(hp, c, tol) >= 0 || !equalities_hold(r, sp, c, tol)) return;
    best = c2;
    o.lambda = c;
    o.feasible = true;
  };
  Vec2 x;
  if (el.n == 2) {
    if (intersect(el.e[0], el.e[1], x)) consider(x);
  } else if (el.n == 1) {
    consider(project(el.e[0]));
    for (int j = 0; j < hp.n; ++j) {
      if (intersect(el.e[0], hp_line(hp, j), x)) consider(x);
    }
  } else {
    consider(Vec2::Zero());
    for (int j = 0; j < hp.n; ++j) {
      consider(project(hp_line(hp, j)));
      for (int k = j + 1; k < hp.n; ++k) {
        if (intersect(hp_line(hp, j), hp_line(hp, k), x)) consider(x);
      }
    }
  }
  return o;
}

constexpr int kQpMaxIterations = 40;

// Minimum-norm point of {lambda : half-planes, equality lines}: the dual active-set method of
// Goldfarb and Idnani in 2-D. Start at the unconstrained optimum (the origin, or the closest
// point of the equality set); repeatedly add the most violated half-plane p and solve the
// subproblem on the active lines plus p exactly (its optimum has p active, so it is the
// projection onto p or a vertex of p with an active line). The cost strictly increases, so no
// active set repeats; an infeasible subproblem proves the whole polygon empty. Bounded: a
// rounding stall beyond kQpMaxIterations falls back to the exhaustive enumeration.
QpOut min_norm_point(const Reduced& r, const Tensions& sp, double tol) {
  QpOut o;
  HalfPlanes hp;
  half_planes(r, sp, tol, hp);
  if (hp.fixed_infeasible) return o;
  const EqualityLines el = equality_lines(r, sp, tol);
  if (el.inconsistent) return o;
  Line act[2];
  int na = 0;
  Vec2 x = Vec2::Zero();
  if (el.n == 2) {
    if (!intersect(el.e[0], el.e[1], x)) return o;
    act[0] = el.e[0];
    act[1] = el.e[1];
    na = 2;
  } else if (el.n == 1) {
    x = project(el.e[0]);
    act[0] = el.e[0];
    na = 1;
  }
  for (int it = 0; it < kQpMaxIterations; ++it) {
    o.iterations = it + 1;
    const int p = most_violated(hp, x, tol);
    if (p < 0) {
      o.feasible = equalities_hold(r, sp, x, tol);
      o.lambda = x;
      return o;
    }
    const Line P = hp_line(hp, p);
    double best = kInf;
    Vec2 bx = Vec2::Zero();
    Line bact[2];
    int bna = 0;
    auto consider = [&](const Vec2& c, const Line* a2, int n2) {
      const double c2 = c.squaredNorm();
      if (!(c2 < best)) return;
      best = c2;
      bx = c;
      bact[0] = P;
      bna = 1;
      for (int i = 0; i < n2; ++i) bact[bna++] = a2[i];
    };
    Vec2 c;
    if (na == 0) {
      consider(project(P), nullptr, 0);
    } else if (na == 1) {
      if (act[0].id >= 0) {
        c = project(P);
        if (satisfies(act[0], c, tol)) consider(c, nullptr, 0);
      }
      if (intersect(P, act[0], c)) consider(c, &act[0], 1);
    } else {
      if (act[0].id >= 0 && act[1].id >= 0) {
        c = project(P);
        if (satisfies(act[0], c, tol) && satisfies(act[1], c, tol)) consider(c, nullptr, 0);
      }
      // Keeping act[k] and dropping the other (never an equality line).
      for (int k = 0; k < 2; ++k) {
        const Line& other = act[1 - k];
        if (other.id < 0) continue;
        if (intersect(P, act[k], c) && satisfies(other, c, tol)) consider(c, &act[k], 1);
      }
    }
    if (!(best < kInf)) return o;  // the subproblem, hence the polygon, is empty
    x = bx;
    na = bna;
    act[0] = bact[0];
    if (na == 2) act[1] = bact[1];
  }
  return min_norm_enumerate(hp, el, r, sp, tol);
}

// ---- the polygon itself (diagnostics only: OtdProblem::count_polygon_vertices) ----

struct Polygon {
  Vec2 v[kRows + 4];
  int n{0};
};

// Keeps a . x <= b (Sutherland-Hodgman on one half-plane).
void clip(const Polygon& in, double ax, double ay, double b, Polygon& out) {
  out.n = 0;
  for (int i = 0; i < in.n; ++i) {
    const Vec2& P = in.v[i];
    const Vec2& Q = in.v[(i + 1) % in.n];
    const double sp = b - (ax * P.x() + ay * P.y());
    const double sq = b - (ax * Q.x() + ay * Q.y());
    if (sp >= 0.0) out.v[out.n++] = P;
    if ((sp >= 0.0) != (sq >= 0.0)) out.v[out.n++] = P + (sp / (sp - sq)) * (Q - P);
  }
}

// The vertex count of the feasible polygon (half-planes relaxed by tol), cut out of a square
// that provably holds it: |lambda| = |sigma - sigma_p| <= |sigma|. A segment counts 2, a point 1.
int polygon_vertex_count(const Reduced& r, const Tensions& sp, double tol, const QpOut& qp) {
  if (!qp.feasible) return 0;
  if (r.n_eq > 0) {
    const EqualityLines el = equality_lines(r, sp, tol);
    return el.n >= 2 ? 1 : (el.n == 1 ? 2 : 0);
  }
  HalfPlanes hp;
  half_planes(r, sp, tol, hp);
  const double R = 2.0 * std::sqrt(r.lo.cwiseAbs().cwiseMax(r.hi.cwiseAbs()).squaredNorm()) + 1.0;
  Polygon A;
  Polygon B;
  A.n = 4;
  A.v[0] = Vec2(-R, -R);
  A.v[1] = Vec2(R, -R);
  A.v[2] = Vec2(R, R);
  A.v[3] = Vec2(-R, R);
  Polygon* cur = &A;
  Polygon* nxt = &B;
  for (int j = 0; j < hp.n && cur->n > 0; ++j) {
    clip(*cur, hp.ax[j], hp.ay[j], hp.b[j] + tol, *nxt);
    std::swap(cur, nxt);
  }
  return cur->n;
}

// ---- a 3-variable LP: maximize x(2) s.t. G_j . x <= b_j, E_k . x = e_k ----

constexpr int kLpRows = kRows + 2;

struct Lp3 {
  double gx[kLpRows];
  double gy[kLpRows];
  double gz[kLpRows];
  double b[kLpRows];
  int m{0};
  Vec3 E[kCables];
  double e[kCables];
  int k{0};
};

struct Lp3Out {
  Vec3 x{Vec3::Zero()};
  int iterations{0};
  bool optimal{false};
};

// Primal active-set method from a feasible x0 (at most 3 active rows, so every step is closed
// form: the direction is the objective projected on one plane or the edge of two, the
// multipliers at a vertex come from cross products). Each step either moves until a new
// constraint blocks or drops the active constraint with the most negative multiplier.
// Bounded by max_it.
Lp3Out lp3_maximize_z(const Lp3& lp, const Vec3& x0, int max_it) {
  Lp3Out o;
  o.x = x0;
  int act[3] = {0, 0, 0};  // >= 0: inequality index, < 0: equality -(k + 1)
  Vec3 ga[3];              // the active rows
  int na = 0;
  auto row = [&](int id) { return id >= 0 ? Vec3(lp.gx[id], lp.gy[id], lp.gz[id]) : lp.E[-id - 1]; };
  // Linear independence of g from the active rows, to 1e-9 of their norms (squared: no roots).
  auto independent = [&](const Vec3& g) {
    const double gn2 = g.squaredNorm();
    if (na == 0) return gn2 > 0.0;
    if (na == 1) return ga[0].cross(g).squaredNorm() > 1e-18 * ga[0].squaredNorm() * gn2;
    if (na == 2) {
      const Vec3 c = ga[0].cross(ga[1]);
      const double cg = c.dot(g);
      return cg * cg > 1e-18 * c.squaredNorm() * gn2;
    }
    return false;
  };
  bool is_act[kLpRows] = {};
  double gn2[kLpRows];
  for (int j = 0; j < lp.m; ++j) gn2[j] = lp.gx[j] * lp.gx[j] + lp.gy[j] * lp.gy[j] + lp.gz[j] * lp.gz[j];
  auto add = [&](int id) {
    ga[na] = row(id);
    act[na++] = id;
    if (id >= 0) is_act[id] = true;
  };
  for (int i = 0; i < lp.k && na < 3; ++i) {
    if (independent(lp.E[i])) add(-i - 1);
  }
  for (int j = 0; j < lp.m && na < 3; ++j) {
    const Vec3 g = row(j);
    const double slack = lp.b[j] - g.dot(o.x);
    if (slack <= 1e-12 * (1.0 + std::fabs(lp.b[j])) && independent(g)) add(j);
  }
  for (int it = 0; it < max_it; ++it) {
    o.iterations = it + 1;
    // The objective e_z projected on the null space of the active rows.
    Vec3 d(0.0, 0.0, 1.0);
    if (na == 1) {
      d -= (ga[0].z() / ga[0].squaredNorm()) * ga[0];
    } else if (na == 2) {
      const Vec3 t = ga[0].cross(ga[1]);
      d = t * (t.z() / t.squaredNorm());
    } else if (na == 3) {
      d.setZero();
    }
    if (d.squaredNorm() > 1e-24) {
      // Ratio test: the smallest step n_j / gd_j over the blocking rows, compared as cross
      // products (one division for the winner, none per row); ties keep the lowest index.
      int jmin = -1;
      double bn = 1.0;
      double bd = 0.0;
      for (int j = 0; j < lp.m; ++j) {
        const double gd = lp.gx[j] * d.x() + lp.gy[j] * d.y() + lp.gz[j] * d.z();
        // gd <= 1e-14 |g_j| is not blocking (squared: no square root per row).
        const bool blocking = gd > 0.0 && gd * gd > 1e-28 * gn2[j] && !is_act[j];
        const double n = std::max(0.0, lp.b[j] - (lp.gx[j] * o.x.x() + lp.gy[j] * o.x.y() + lp.gz[j] * o.x.z()));
        const bool better = blocking && n * bd < bn * gd;
        jmin = better ? j : jmin;
        bn = better ? n : bn;
        bd = better ? gd : bd;
      }
      if (jmin < 0) return o;  // unbounded: cannot happen with paired tension bounds
      o.x += (bn / bd) * d;
      add(jmin);
      continue;
    }
    // e_z lies in the span of the active rows: e_z = sum mu_i g_i.
    double mu[3] = {0.0, 0.0, 0.0};
    if (na == 1) {
      mu[0] = ga[0].z() / ga[0].squaredNorm();
    } else if (na == 2) {
      // Least squares on the 2 rows (exact: e_z is in their span).
      const double a00 = ga[0].squaredNorm();
      const double a01 = ga[0].dot(ga[1]);
      const double a11 = ga[1].squaredNorm();
      const double det = a00 * a11 - a01 * a01;
      mu[0] = (a11 * ga[0].z() - a01 * ga[1].z()) / det;
      mu[1] = (a00 * ga[1].z() - a01 * ga[0].z()) / det;
    } else {
      const Vec3 c0 = ga[1].cross(ga[2]);
      const Vec3 c1 = ga[2].cross(ga[0]);
      const Vec3 c2 = ga[0].cross(ga[1]);
      const double det = ga[0].dot(c0);
      mu[0] = c0.z() / det;
      mu[1] = c1.z() / det;
      mu[2] = c2.z() / det;
    }
    int drop = -1;
    double worst = -1e-12;
    for (int i = 0; i < na; ++i) {
      if (act[i] < 0) continue;  // equalities stay
      if (mu[i] < worst) {
        worst = mu[i];
        drop = i;
      }
    }
    if (drop < 0) {
      o.optimal = true;
      if (na == 3) {  // re-solve the vertex from its 3 rows: the walk's steps carry rounding
        double rhs[3];
        for (int i = 0; i < 3; ++i) rhs[i] = act[i] >= 0 ? lp.b[act[i]] : lp.e[-act[i] - 1];
        const Vec3 c0 = ga[1].cross(ga[2]);
        const Vec3 c1 = ga[2].cross(ga[0]);
        const Vec3 c2 = ga[0].cross(ga[1]);
        const Vec3 xv = (rhs[0] * c0 + rhs[1] * c1 + rhs[2] * c2) / ga[0].dot(c0);
        if (xv.allFinite()) o.x = xv;
      }
      return o;
    }
    is_act[act[drop]] = false;
    for (int i = drop; i + 1 < na; ++i) {
      act[i] = act[i + 1];
      ga[i] = ga[i + 1];
    }
    --na;
  }
  return o;
}

constexpr int kLpMaxIterations = 40;

struct MarginOut {
  double eps{0.0};
  Vec2 lambda{Vec2::Zero()};
  int iterations{0};
  bool exact{true};
};

// Largest eps with tau_min + eps <= tau <= tau_max - eps on the non-equality cables, in N.
MarginOut margin(const Reduced& r, const Tensions& sp, const Vec2& lambda0, double tol) {
  MarginOut out;
  Lp3 lp;
  for (int i = 0; i < kCables; ++i) {
    const double si = r.inv_s(i);
    const double ux = r.n0[i] * si;  // d tau_i / d lambda
    const double uy = r.n1[i] * si;
    const double tp = sp(i) * si;
    if (r.eq[i]) {
      lp.E[lp.k] = Vec3(ux, uy, 0.0);
      lp.e[lp.k++] = r.lo(i) * si - tp;
      continue;
    }
    lp.gx[lp.m] = ux;
    lp.gy[lp.m] = uy;
    lp.gz[lp.m] = 1.0;
    lp.b[lp.m++] = r.hi(i) * si - tp;
    lp.gx[lp.m] = -ux;
    lp.gy[lp.m] = -uy;
    lp.gz[lp.m] = 1.0;
    lp.b[lp.m++] = tp - r.lo(i) * si;
  }
  if (lp.m == 0) {  // every cable fixed: nothing to shrink
    out.eps = 0.0;
    out.lambda = lambda0;
    return out;
  }
  double eps0 = kInf;
  for (int j = 0; j < lp.m; ++j) eps0 = std::min(eps0, lp.b[j] - lp.gx[j] * lambda0.x() - lp.gy[j] * lambda0.y());
  double eq_violation = 0.0;
  for (int i = 0; i < lp.k; ++i) {
    eq_violation = std::max(eq_violation, std::fabs(lp.E[i].head<2>().dot(lambda0) - lp.e[i]));
  }
  if (eq_violation > tol) {  // inconsistent equality cables: no eps at all; report how far off
    out.eps = -eq_violation;
    out.lambda = lambda0;
    return out;
  }
  const Lp3Out o = lp3_maximize_z(lp, Vec3(lambda0.x(), lambda0.y(), eps0), kLpMaxIterations);
  out.eps = o.x.z();
  out.lambda = o.x.head<2>();
  out.iterations = o.iterations;
  out.exact = o.optimal;
  return out;
}

// A point on the equality set to start the margin LP from when the QP is infeasible.
Vec2 equality_start(const Reduced& r, const Tensions& sp) {
  const EqualityLines el = equality_lines(r, sp, kInf);
  Vec2 x = Vec2::Zero();
  if (el.n == 2 && intersect(el.e[0], el.e[1], x)) return x;
  if (el.n >= 1) return project(el.e[0]);
  return Vec2::Zero();
}

Tensions to_tau(const Reduced& r, const Tensions& sigma, const OtdProblem& p, double tol) {
  Tensions tau = sigma.cwiseProduct(r.inv_s);
  // Rounding snap only (|excess| <= tol): anything larger would be a clipped remainder.
  for (int i = 0; i < kCables; ++i) {
    if (tau(i) < p.tau_min(i) && tau(i) >= p.tau_min(i) - tol) tau(i) = p.tau_min(i);
    if (tau(i) > p.tau_max(i) && tau(i) <= p.tau_max(i) + tol) tau(i) = p.tau_max(i);
    if (r.eq[i]) tau(i) = p.tau_min(i);
  }
  return tau;
}

Tensions sigma_of(const Reduced& r, const Tensions& sp, const Vec2& lambda) {
  Tensions s;
  for (int i = 0; i < kCables; ++i) s(i) = sp(i) + r.n0[i] * lambda.x() + r.n1[i] * lambda.y();
  return s;
}

// Every input entry finite: x * 0 is 0 for a finite x and NaN for an infinite or NaN one, so one
// vectorized sum tells (a sum of the values themselves could overflow).
bool finite_input(const OtdProblem& p) {
  double z = (p.W.array() * 0.0).sum() + (p.h.array() * 0.0).sum() + (p.tau_min.array() * 0.0).sum() +
             (p.tau_max.array() * 0.0).sum() + (p.g.array() * 0.0).sum();
  if (p.scale_from_ref) z += (p.h_ref.array() * 0.0).sum();
  return z == 0.0;
}

}  // namespace

OtdResult solve_otd(const OtdProblem& p) noexcept {
  OtdResult res;
  res.tau = p.tau_min;
  res.h_used = p.h;
  if (!finite_input(p) || !((p.g.array() > 0.0) && (p.tau_max.array() >= p.tau_min.array())).all()) {
    res.status = OtdStatus::BadInput;
    return res;
  }
  Reduced r;
  if (!reduce(p, r)) {
    res.status = OtdStatus::Infeasible;  // singular W: not every wrench direction reachable
    res.margin_N = -kInf;
    return res;
  }
  const double tol = otd_feasibility_tol(p);
  const double tol_s = tol * r.s.maxCoeff();
  const Tensions sp = particular(r, p.h);
  const QpOut qp = min_norm_point(r, sp, tol_s);
  const Vec2 start = qp.feasible ? qp.lambda : equality_start(r, sp);
  const MarginOut m = margin(r, sp, start, tol);
  if (p.count_polygon_vertices) res.polygon_vertices = polygon_vertex_count(r, sp, tol_s, qp);
  res.margin_N = m.eps;
  res.lp_iterations = m.iterations;
  res.margin_exact = m.exact;
  if (qp.feasible) {
    res.tau = to_tau(r, sigma_of(r, sp, qp.lambda), p, tol);
    res.status = OtdStatus::Ok;
    return res;
  }
  res.status = OtdStatus::Infeasible;
  if (!p.scale_from_ref) return res;

  // Scale toward h_ref: maximize s with h_ref + s (h - h_ref) feasible.
  const Tensions sref = particular(r, p.h_ref);
  const QpOut qref = min_norm_point(r, sref, tol_s);
  if (!qref.feasible) return res;  // the reference itself is infeasible: nothing safe to scale to
  const Tensions dsp = sp - sref;
  Lp3 lp;
  for (int i = 0; i < kCables; ++i) {
    const double nx = r.n0[i];
    const double ny = r.n1[i];
    if (r.eq[i]) {
      lp.E[lp.k] = Vec3(nx, ny, dsp(i));
      lp.e[lp.k++] = r.lo(i) - sref(i);
      continue;
    }
    lp.gx[lp.m] = nx;
    lp.gy[lp.m] = ny;
    lp.gz[lp.m] = dsp(i);
    lp.b[lp.m++] = r.hi(i) - sref(i);
    lp.gx[lp.m] = -nx;
    lp.gy[lp.m] = -ny;
    lp.gz[lp.m] = -dsp(i);
    lp.b[lp.m++] = sref(i) - r.lo(i);
  }
  lp.gx[lp.m] = 0.0;
  lp.gy[lp.m] = 0.0;
  lp.gz[lp.m] = 1.0;
  lp.b[lp.m++] = 1.0;
  lp.gx[lp.m] = 0.0;
  lp.gy[lp.m] = 0.0;
  lp.gz[lp.m] = -1.0;
  lp.b[lp.m++] = 0.0;
  const Lp3Out o = lp3_maximize_z(lp, Vec3(qref.lambda.x(), qref.lambda.y(), 0.0), kLpMaxIterations);
  res.lp_iterations += o.iterations;
  res.margin_exact = res.margin_exact && o.optimal;
  // Back off a hair inside the boundary and take the exact minimum-norm point there; the LP
  // vertex itself (the only point at s*) carries its rounding into the bounds.
  const double s = std::fmin(1.0, std::fmax(0.0, o.x.z() * (1.0 - 1e-9)));
  res.scale = s;
  res.h_used = p.h_ref + s * (p.h - p.h_ref);
  const Tensions ss = sref + s * dsp;
  const QpOut qs = min_norm_point(r, ss, 0.25 * tol_s);
  res.tau = to_tau(r, sigma_of(r, ss, qs.feasible ? qs.lambda : Vec2(o.x.head<2>())), p, tol);
  res.status = OtdStatus::Scaled;
  return res;
}

}  // namespace cdli::mech
