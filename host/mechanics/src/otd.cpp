// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/otd.hpp"

#include <array>
#include <cmath>

#include <Eigen/QR>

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
constexpr std::size_t kRows = 2U * static_cast<std::size_t>(kCables);  // two bounds per cable
using NullSpace = Eigen::Matrix<double, kCables, 2>;

// The reduced problem in scaled space sigma = S tau.
struct Reduced {
  Tensions s;       // sqrt(g)
  Tensions lo, hi;  // scaled bounds
  NullSpace N;      // orthonormal null space of W S^-1
  // The QR of (W S^-1)^T, kept as Householder reflectors: applying them to the 2 null-space
  // columns and to each particular solution costs a quarter of forming the 8x8 Q.
  Eigen::HouseholderQR<Eigen::Matrix<double, kCables, 6>> qr;
  Eigen::Matrix<double, 6, 6> R;   // upper triangular
  std::array<bool, kCables> eq{};  // tau_min == tau_max
  int n_eq{0};
};

bool reduce(const OtdProblem& p, Reduced& r) {
  r.s = p.g.cwiseSqrt();
  r.lo = r.s.cwiseProduct(p.tau_min);
  r.hi = r.s.cwiseProduct(p.tau_max);
  Eigen::Matrix<double, kCables, 6> M = (p.W * r.s.cwiseInverse().asDiagonal()).transpose();
  r.qr.compute(M);
  r.R = r.qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
  const double rmax = r.R.diagonal().cwiseAbs().maxCoeff();
  if (!(rmax > 0.0) || r.R.diagonal().cwiseAbs().minCoeff() < 1e-10 * rmax) return false;  // singular pose
  NullSpace E = NullSpace::Zero();
  E(6, 0) = 1.0;
  E(7, 1) = 1.0;
  r.N.noalias() = r.qr.householderQ() * E;
  const double eq_tol = otd_feasibility_tol(p);
  r.n_eq = 0;
  for (int i = 0; i < kCables; ++i) {
    r.eq[static_cast<std::size_t>(i)] = (r.hi(i) - r.lo(i)) <= eq_tol;
    r.n_eq += r.eq[static_cast<std::size_t>(i)] ? 1 : 0;
  }
  return true;
}

Tensions particular(const Reduced& r, const Wrench& h) {
  // (W S^-1) = R^T Q1^T, minimum-norm solution sigma_p = Q1 R^-T h = Q [R^-T h; 0].
  Tensions y = Tensions::Zero();
  y.head<6>() = r.R.transpose().triangularView<Eigen::Lower>().solve(h);
  Tensions out;
  out.noalias() = r.qr.householderQ() * y;
  return out;
}

// ---- the polygon ----

struct Polygon {
  std::array<Vec2, kRows + 4> v;
  int n{0};
};

// Keeps a . x <= b (Sutherland-Hodgman on one half-plane).
void clip(const Polygon& in, const Vec2& a, double b, Polygon& out) {
  out.n = 0;
  for (int i = 0; i < in.n; ++i) {
    const Vec2& P = in.v[static_cast<std::size_t>(i)];
    const Vec2& Qv = in.v[static_cast<std::size_t>((i + 1) % in.n)];
    const double sp = b - a.dot(P);
    const double sq = b - a.dot(Qv);
    if (sp >= 0.0) out.v[static_cast<std::size_t>(out.n++)] = P;
    if ((sp >= 0.0) != (sq >= 0.0)) {
      const double t = sp / (sp - sq);
      out.v[static_cast<std::size_t>(out.n++)] = P + t * (Qv - P);
    }
  }
}

Vec2 closest_on_segment(const Vec2& P, const Vec2& Qv) {
  const Vec2 d = Qv - P;
  const double dd = d.squaredNorm();
  if (dd <= 0.0) return P;
  const double t = std::fmin(1.0, std::fmax(0.0, -P.dot(d) / dd));
  return P + t * d;
}

struct HalfPlanes {
  std::array<Vec2, kRows> a;
  std::array<double, kRows> b;
  int n{0};
};

// Inequalities a . lambda <= b of the non-equality cables, relaxed by tol.
void half_planes(const Reduced& r, const Tensions& sp, double tol, HalfPlanes& hp) {
  hp.n = 0;
  for (int i = 0; i < kCables; ++i) {
    if (r.eq[static_cast<std::size_t>(i)]) continue;
    const Vec2 n = r.N.row(i).transpose();
    hp.a[static_cast<std::size_t>(hp.n)] = n;
    hp.b[static_cast<std::size_t>(hp.n++)] = r.hi(i) - sp(i) + tol;
    hp.a[static_cast<std::size_t>(hp.n)] = -n;
    hp.b[static_cast<std::size_t>(hp.n++)] = sp(i) - r.lo(i) + tol;
  }
}

struct QpOut {
  bool feasible{false};
  Vec2 lambda{Vec2::Zero()};
  int vertices{0};
};

// Minimum-norm point of {lambda : half-planes, equality lines}.
QpOut min_norm_point(const Reduced& r, const Tensions& sp, double tol) {
  QpOut o;
  HalfPlanes hp;
  half_planes(r, sp, tol, hp);
  // b is relaxed by tol already; the extra tol absorbs rounding of a point computed on a boundary.
  auto satisfies_all = [&](const Vec2& x) {
    for (int j = 0; j < hp.n; ++j) {
      if (hp.a[static_cast<std::size_t>(j)].dot(x) > hp.b[static_cast<std::size_t>(j)] + tol) return false;
    }
    return true;
  };
  // The polygon's vertices carry the rounding of 16 successive clips: re-solve the optimum on its
  // active lines (unrelaxed), the exact KKT point, and keep the best feasible candidate.
  auto polish = [&](const Vec2& x, int eq_row, const Vec2& eq_n, double eq_c) {
    Vec2 best = x;
    double best_n2 = kInf;
    std::array<int, kRows> act{};
    int na = 0;
    for (int j = 0; j < hp.n; ++j) {
      const double slack = hp.b[static_cast<std::size_t>(j)] - tol - hp.a[static_cast<std::size_t>(j)].dot(x);
      if (slack <= 8.0 * tol && hp.a[static_cast<std::size_t>(j)].squaredNorm() > 1e-28)
        act[static_cast<std::size_t>(na++)] = j;
    }
    auto consider = [&](const Vec2& c) {
      if (c.allFinite() && c.squaredNorm() < best_n2 && satisfies_all(c)) {
        best_n2 = c.squaredNorm();
        best = c;
      }
    };
    auto project = [&](const Vec2& a, double b) { return Vec2(a * (b / a.squaredNorm())); };
    auto intersect = [&](const Vec2& a1, double b1, const Vec2& a2, double b2) {
      const double det = a1.x() * a2.y() - a1.y() * a2.x();
      if (std::fabs(det) <= 1e-12 * a1.norm() * a2.norm()) return Vec2(Vec2::Constant(NAN));
      return Vec2((b1 * a2.y() - b2 * a1.y()) / det, (a1.x() * b2 - a2.x() * b1) / det);
    };
    if (eq_row < 0) {
      if (satisfies_all(Vec2::Zero())) return Vec2(Vec2::Zero());
      for (int i = 0; i < na; ++i) {
        const auto ji = static_cast<std::size_t>(act[static_cast<std::size_t>(i)]);
        consider(project(hp.a[ji], hp.b[ji] - tol));
        for (int k = i + 1; k < na; ++k) {
          const auto jk = static_cast<std::size_t>(act[static_cast<std::size_t>(k)]);
          consider(intersect(hp.a[ji], hp.b[ji] - tol, hp.a[jk], hp.b[jk] - tol));
        }
      }
    } else {
      consider(project(eq_n, eq_c));
      for (int i = 0; i < na; ++i) {
        const auto ji = static_cast<std::size_t>(act[static_cast<std::size_t>(i)]);
        consider(intersect(eq_n, eq_c, hp.a[ji], hp.b[ji] - tol));
      }
    }
    return best_n2 < kInf ? best : x;
  };
  if (r.n_eq == 0) {
    // |lambda| = |sigma - sigma_p| <= |sigma| <= this, so the square holds the whole polygon.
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
      const Vec2& a = hp.a[static_cast<std::size_t>(j)];
      if (a.squaredNorm() < 1e-28) {  // this cable's tension is fixed by W alone
        if (hp.b[static_cast<std::size_t>(j)] < 0.0) cur->n = 0;
        continue;
      }
      clip(*cur, a, hp.b[static_cast<std::size_t>(j)], *nxt);
      Polygon* t = cur;
      cur = nxt;
      nxt = t;
    }
    o.vertices = cur->n;
    if (cur->n == 0) return o;
    o.feasible = true;
    if (satisfies_all(Vec2::Zero())) {
      o.lambda.setZero();
      return o;
    }
    double best = kInf;
    for (int i = 0; i < cur->n; ++i) {
      const Vec2 c =
          closest_on_segment(cur->v[static_cast<std::size_t>(i)], cur->v[static_cast<std::size_t>((i + 1) % cur->n)]);
      if (c.squaredNorm() < best) {
        best = c.squaredNorm();
        o.lambda = c;
      }
    }
    o.lambda = polish(o.lambda, -1, Vec2::Zero(), 0.0);
    return o;
  }
  // Equality cables: n_e . lambda = c_e.
  int e0 = -1;
  int e1 = -1;
  for (int i = 0; i < kCables; ++i) {
    if (!r.eq[static_cast<std::size_t>(i)]) continue;
    const double c = r.lo(i) - sp(i);
    const Vec2 n = r.N.row(i).transpose();
    if (n.squaredNorm() < 1e-28) {
      if (std::fabs(c) > tol) return o;
      continue;
    }
    if (e0 < 0) {
      e0 = i;
    } else if (e1 < 0) {
      const Vec2 n0 = r.N.row(e0).transpose();
      const double det = n0.x() * n.y() - n0.y() * n.x();
      if (std::fabs(det) > 1e-9 * n0.norm() * n.norm()) e1 = i;
    }
  }
  Vec2 x = Vec2::Zero();
  if (e0 >= 0 && e1 < 0) {
    // A line (all equality lines parallel to it must coincide): the segment inside the others.
    const Vec2 n0 = r.N.row(e0).transpose();
    const double nn = n0.norm();
    const Vec2 x0 = n0 * ((r.lo(e0) - sp(e0)) / (nn * nn));
    const Vec2 d(-n0.y() / nn, n0.x() / nn);
    double tlo = -kInf;
    double thi = kInf;
    for (int j = 0; j < hp.n; ++j) {
      const double ad = hp.a[static_cast<std::size_t>(j)].dot(d);
      const double rhs = hp.b[static_cast<std::size_t>(j)] - hp.a[static_cast<std::size_t>(j)].dot(x0);
      if (std::fabs(ad) < 1e-14) {
        if (rhs < 0.0) return o;
      } else if (ad > 0.0) {
        thi = std::fmin(thi, rhs / ad);
      } else {
        tlo = std::fmax(tlo, rhs / ad);
      }
    }
    if (tlo > thi) return o;
    x = x0 + d * std::fmin(thi, std::fmax(tlo, 0.0));
    x = polish(x, e0, n0, r.lo(e0) - sp(e0));
    o.vertices = 2;
  } else if (e1 >= 0) {
    Eigen::Matrix2d A;
    A.row(0) = r.N.row(e0);
    A.row(1) = r.N.row(e1);
    x = A.inverse() * Vec2(r.lo(e0) - sp(e0), r.lo(e1) - sp(e1));
    o.vertices = 1;
  }
  for (int i = 0; i < kCables; ++i) {  // every equality, including redundant ones
    if (!r.eq[static_cast<std::size_t>(i)]) continue;
    if (std::fabs(r.N.row(i).dot(x) - (r.lo(i) - sp(i))) > tol) return o;
  }
  if (!satisfies_all(x)) return o;
  o.feasible = true;
  o.lambda = x;
  return o;
}

// ---- a 3-variable LP: maximize x(2) s.t. G_j . x <= b_j, E_k . x = e_k ----

struct Lp3 {
  std::array<Vec3, kRows + 2> G;
  std::array<double, kRows + 2> b{};
  int m{0};
  std::array<Vec3, kCables> E;
  std::array<double, kCables> e{};
  int k{0};
};

struct Lp3Out {
  Vec3 x{Vec3::Zero()};
  int iterations{0};
  bool optimal{false};
};

// Primal active-set method from a feasible x0. Each step either moves along the projection of
// the objective onto the active constraints' null space until a new constraint blocks, or drops
// the active constraint with the most negative multiplier. Bounded by max_it.
Lp3Out lp3_maximize_z(const Lp3& lp, const Vec3& x0, int max_it) {
  Lp3Out o;
  o.x = x0;
  const Vec3 c(0.0, 0.0, 1.0);
  std::array<int, 3> act{};  // >= 0: inequality index, < 0: equality -(k + 1)
  int na = 0;
  std::array<Vec3, 3> q;  // orthonormal basis of the active rows

  auto row = [&](int id) -> const Vec3& {
    return id >= 0 ? lp.G[static_cast<std::size_t>(id)] : lp.E[static_cast<std::size_t>(-id - 1)];
  };
  auto rebuild = [&]() {
    int nq = 0;
    for (int i = 0; i < na; ++i) {
      Vec3 v = row(act[static_cast<std::size_t>(i)]);
      for (int j = 0; j < nq; ++j) v -= q[static_cast<std::size_t>(j)].dot(v) * q[static_cast<std::size_t>(j)];
      q[static_cast<std::size_t>(nq++)] = v.normalized();
    }
  };
  auto independent = [&](const Vec3& g) {
    Vec3 v = g;
    for (int j = 0; j < na; ++j) v -= q[static_cast<std::size_t>(j)].dot(v) * q[static_cast<std::size_t>(j)];
    return v.norm() > 1e-9 * g.norm();
  };
  auto add = [&](int id) {
    act[static_cast<std::size_t>(na++)] = id;
    rebuild();
  };
  for (int i = 0; i < lp.k && na < 3; ++i) {
    if (independent(lp.E[static_cast<std::size_t>(i)])) add(-i - 1);
  }
  for (int j = 0; j < lp.m && na < 3; ++j) {
    const Vec3& g = lp.G[static_cast<std::size_t>(j)];
    const double slack = lp.b[static_cast<std::size_t>(j)] - g.dot(o.x);
    if (slack <= 1e-12 * (1.0 + std::fabs(lp.b[static_cast<std::size_t>(j)])) && independent(g)) add(j);
  }
  for (int it = 0; it < max_it; ++it) {
    o.iterations = it + 1;
    Vec3 d = c;
    for (int j = 0; j < na; ++j) d -= q[static_cast<std::size_t>(j)].dot(d) * q[static_cast<std::size_t>(j)];
    if (d.norm() > 1e-12) {
      double tmin = kInf;
      int jmin = -1;
      for (int j = 0; j < lp.m; ++j) {
        bool is_active = false;
        for (int i = 0; i < na; ++i) is_active = is_active || act[static_cast<std::size_t>(i)] == j;
        if (is_active) continue;
        const Vec3& g = lp.G[static_cast<std::size_t>(j)];
        const double gd = g.dot(d);
        if (gd <= 1e-14 * g.norm()) continue;
        const double t = std::fmax(0.0, (lp.b[static_cast<std::size_t>(j)] - g.dot(o.x)) / gd);
        if (t < tmin) {
          tmin = t;
          jmin = j;
        }
      }
      if (jmin < 0) return o;  // unbounded: cannot happen with paired tension bounds
      o.x += tmin * d;
      add(jmin);
      continue;
    }
    // c lies in the span of the active rows: c = A^T mu.
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    for (int i = 0; i < na; ++i) A.row(i) = row(act[static_cast<std::size_t>(i)]).transpose();
    // Least squares on the active rows (exact: c is in their span); unused rows padded by identity.
    const Eigen::Matrix3d AAt = A * A.transpose();
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    M.topLeftCorner(na, na) = AAt.topLeftCorner(na, na);
    Vec3 rhs = Vec3::Zero();
    rhs.head(na) = (A * c).head(na);
    const Vec3 mu = M.partialPivLu().solve(rhs);
    int drop = -1;
    double worst = -1e-12;
    for (int i = 0; i < na; ++i) {
      if (act[static_cast<std::size_t>(i)] < 0) continue;  // equalities stay
      if (mu(i) < worst) {
        worst = mu(i);
        drop = i;
      }
    }
    if (drop < 0) {
      o.optimal = true;
      if (na == 3) {  // re-solve the vertex from its 3 rows: the walk's steps carry rounding
        Vec3 rhs3;
        for (int i = 0; i < 3; ++i) {
          const int id = act[static_cast<std::size_t>(i)];
          rhs3(i) = id >= 0 ? lp.b[static_cast<std::size_t>(id)] : lp.e[static_cast<std::size_t>(-id - 1)];
        }
        const Vec3 xv = A.partialPivLu().solve(rhs3);
        if (xv.allFinite()) o.x = xv;
      }
      return o;
    }
    for (int i = drop; i + 1 < na; ++i) act[static_cast<std::size_t>(i)] = act[static_cast<std::size_t>(i) + 1];
    --na;
    rebuild();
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
    const double si = r.s(i);
    const Vec2 n = r.N.row(i).transpose() / si;  // d tau_i / d lambda
    const double tp = sp(i) / si;
    if (r.eq[static_cast<std::size_t>(i)]) {
      lp.E[static_cast<std::size_t>(lp.k)] = Vec3(n.x(), n.y(), 0.0);
      lp.e[static_cast<std::size_t>(lp.k++)] = r.lo(i) / si - tp;
      continue;
    }
    lp.G[static_cast<std::size_t>(lp.m)] = Vec3(n.x(), n.y(), 1.0);
    lp.b[static_cast<std::size_t>(lp.m++)] = r.hi(i) / si - tp;
    lp.G[static_cast<std::size_t>(lp.m)] = Vec3(-n.x(), -n.y(), 1.0);
    lp.b[static_cast<std::size_t>(lp.m++)] = tp - r.lo(i) / si;
  }
  if (lp.m == 0) {  // every cable fixed: nothing to shrink
    out.eps = 0.0;
    out.lambda = lambda0;
    return out;
  }
  double eps0 = kInf;
  for (int j = 0; j < lp.m; ++j) {
    const Vec3& g = lp.G[static_cast<std::size_t>(j)];
    eps0 = std::fmin(eps0, lp.b[static_cast<std::size_t>(j)] - g.head<2>().dot(lambda0));
  }
  double eq_violation = 0.0;
  for (int i = 0; i < lp.k; ++i) {
    eq_violation = std::fmax(eq_violation, std::fabs(lp.E[static_cast<std::size_t>(i)].head<2>().dot(lambda0) -
                                                     lp.e[static_cast<std::size_t>(i)]));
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
  int e0 = -1;
  for (int i = 0; i < kCables; ++i) {
    if (!r.eq[static_cast<std::size_t>(i)] || r.N.row(i).squaredNorm() < 1e-28) continue;
    const Vec2 n = r.N.row(i).transpose();
    const double c = r.lo(i) - sp(i);
    if (e0 < 0) {
      e0 = i;
      continue;
    }
    const Vec2 n0 = r.N.row(e0).transpose();
    const double det = n0.x() * n.y() - n0.y() * n.x();
    if (std::fabs(det) > 1e-9 * n0.norm() * n.norm()) {
      Eigen::Matrix2d A;
      A.row(0) = n0.transpose();
      A.row(1) = n.transpose();
      return A.inverse() * Vec2(r.lo(e0) - sp(e0), c);
    }
  }
  if (e0 < 0) return Vec2::Zero();
  const Vec2 n0 = r.N.row(e0).transpose();
  return n0 * ((r.lo(e0) - sp(e0)) / n0.squaredNorm());
}

Tensions to_tau(const Reduced& r, const Tensions& sigma, const OtdProblem& p, double tol) {
  Tensions tau = sigma.cwiseQuotient(r.s);
  // Rounding snap only (|excess| <= tol): anything larger would be a clipped remainder.
  for (int i = 0; i < kCables; ++i) {
    if (tau(i) < p.tau_min(i) && tau(i) >= p.tau_min(i) - tol) tau(i) = p.tau_min(i);
    if (tau(i) > p.tau_max(i) && tau(i) <= p.tau_max(i) + tol) tau(i) = p.tau_max(i);
    if (r.eq[static_cast<std::size_t>(i)]) tau(i) = p.tau_min(i);
  }
  return tau;
}

}  // namespace

OtdResult solve_otd(const OtdProblem& p) noexcept {
  OtdResult res;
  res.tau = p.tau_min;
  res.h_used = p.h;
  if (!p.W.allFinite() || !p.h.allFinite() || !p.tau_min.allFinite() || !p.tau_max.allFinite() || !p.g.allFinite() ||
      (p.g.array() <= 0.0).any() || (p.tau_max.array() < p.tau_min.array()).any() ||
      (p.scale_from_ref && !p.h_ref.allFinite())) {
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
  res.polygon_vertices = qp.vertices;
  const Vec2 start = qp.feasible ? qp.lambda : equality_start(r, sp);
  const MarginOut m = margin(r, sp, start, tol);
  res.margin_N = m.eps;
  res.lp_iterations = m.iterations;
  res.margin_exact = m.exact;
  if (qp.feasible) {
    res.tau = to_tau(r, sp + r.N * qp.lambda, p, tol);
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
    const Vec2 n = r.N.row(i).transpose();
    if (r.eq[static_cast<std::size_t>(i)]) {
      lp.E[static_cast<std::size_t>(lp.k)] = Vec3(n.x(), n.y(), dsp(i));
      lp.e[static_cast<std::size_t>(lp.k++)] = r.lo(i) - sref(i);
      continue;
    }
    lp.G[static_cast<std::size_t>(lp.m)] = Vec3(n.x(), n.y(), dsp(i));
    lp.b[static_cast<std::size_t>(lp.m++)] = r.hi(i) - sref(i);
    lp.G[static_cast<std::size_t>(lp.m)] = Vec3(-n.x(), -n.y(), -dsp(i));
    lp.b[static_cast<std::size_t>(lp.m++)] = sref(i) - r.lo(i);
  }
  lp.G[static_cast<std::size_t>(lp.m)] = Vec3(0.0, 0.0, 1.0);
  lp.b[static_cast<std::size_t>(lp.m++)] = 1.0;
  lp.G[static_cast<std::size_t>(lp.m)] = Vec3(0.0, 0.0, -1.0);
  lp.b[static_cast<std::size_t>(lp.m++)] = 0.0;
  const Lp3Out o = lp3_maximize_z(lp, Vec3(qref.lambda.x(), qref.lambda.y(), 0.0), kLpMaxIterations);
  res.lp_iterations += o.iterations;
  res.margin_exact = res.margin_exact && o.optimal;
  // Back off a hair inside the boundary and take the exact minimum-norm point there; the LP
  // vertex itself (the only point at s*) carries its rounding into the bounds.
  const double s = std::fmin(1.0, std::fmax(0.0, o.x.z() * (1.0 - 1e-9)));
  res.scale = s;
  res.h_used = p.h_ref + s * (p.h - p.h_ref);
  const QpOut qs = min_norm_point(r, sref + s * dsp, 0.25 * tol_s);
  res.tau = to_tau(r, sref + s * dsp + r.N * (qs.feasible ? qs.lambda : Vec2(o.x.head<2>())), p, tol);
  res.status = OtdStatus::Scaled;
  return res;
}

}  // namespace cdli::mech
