// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/fop.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace cdli::haptics {

const char* to_string(FopStatus s) {
  switch (s) {
    case FopStatus::kNoContact:
      return "no-contact";
    case FopStatus::kSingle:
      return "single";
    case FopStatus::kStick:
      return "stick";
    case FopStatus::kSlip:
      return "slip";
    case FopStatus::kUnbalanced:
      return "unbalanced";
    case FopStatus::kBadInput:
      return "bad-input";
  }
  return "?";
}

// The data of one solve, in G_PF: A_i = M Q_g^T R_i (6x3, R_i = [I; skew(q_i)]), b = M Q_g^T h_a
// with M the 0/1 mask of S_o; B_i = [t1 t2 -n] so that x = B_i^T G has the push in x(2).
struct Fop::Problem {
  int m{0};
  double mu[kMaxContacts]{};
  double inv_sqrt_w[kMaxContacts]{};
  Eigen::Matrix<double, 6, 3> A[kMaxContacts];
  Mat3 B[kMaxContacts];
  Vec6 b{Vec6::Zero()};
  Vec6 mask{Vec6::Zero()};
};

namespace {

// Projection onto {x : |x(0:1)| <= mu x(2)} and an element of its generalised Jacobian.
void project_lorentz(const Vec3& x, double mu, Vec3& p, Mat3& J) {
  const double s = x(2);
  const double u = std::hypot(x(0), x(1));
  if (u <= mu * s) {
    p = x;
    J.setIdentity();
    return;
  }
  if (mu * u <= -s) {
    p.setZero();
    J.setZero();
    return;
  }
  // Here u > 0 (else both tests above would hold for one sign of s).
  const double k = 1.0 / (1.0 + mu * mu);
  const double c = (s + mu * u) * k;
  const double w0 = x(0) / u;
  const double w1 = x(1) / u;
  p << mu * c * w0, mu * c * w1, c;
  Eigen::Matrix2d ww;
  ww << w0 * w0, w0 * w1, w0 * w1, w1 * w1;
  const Eigen::Matrix2d Jww = mu * (mu * k * ww + (c / u) * (Eigen::Matrix2d::Identity() - ww));
  J.topLeftCorner<2, 2>() = Jww;
  J(0, 2) = J(2, 0) = mu * k * w0;
  J(1, 2) = J(2, 1) = mu * k * w1;
  J(2, 2) = k;
}

void project_half(const Vec3& x, Vec3& p, Mat3& J) {
  p = x;
  J.setIdentity();
  if (x(2) < 0.0) {
    p(2) = 0.0;
    J(2, 2) = 0.0;
  }
}

// The statics of a support bound any true distribution of the action over it: the force |f|
// plus, at each end of the support's diameter D, a couple |m_c| / D of the moment about the
// contacts' centroid. A half-space solution whose forces add up to more than twice that balances
// the action through lever arms the sole does not have (a normal tilted by 1e-4 rad, a point
// 0.1 mm off the sole's plane: 2000 N of opposed tangential forces for 20 N m): no pushing
// equilibrium exists, and the elastic stage is the answer.
bool within_support_statics(const Contacts& c, const Wrench& h_a_PF, const std::array<Vec3, kMaxContacts>& G) {
  Vec3 centroid = Vec3::Zero();
  for (int i = 0; i < c.count; ++i) centroid += c.points[static_cast<std::size_t>(i)].q_PF;
  centroid /= static_cast<double>(c.count);
  double d = 0.0;
  double sum = 0.0;
  for (int i = 0; i < c.count; ++i) {
    for (int j = i + 1; j < c.count; ++j) {
      d = std::max(d, (c.points[static_cast<std::size_t>(i)].q_PF - c.points[static_cast<std::size_t>(j)].q_PF).norm());
    }
    sum += G[static_cast<std::size_t>(i)].norm();
  }
  const Vec3 f = h_a_PF.head<3>();
  const Vec3 m_c = h_a_PF.tail<3>() - centroid.cross(f);
  const double bound = 2.0 * (f.norm() + 2.0 * m_c.norm() / std::max(d, 1e-3));
  return sum <= bound;
}

}  // namespace

bool Fop::newton(const Problem& p, Cone cone, double inv_weight, Vec6& y, int& iters) const {
  // phi(y) = 1/2 sum |P(A_i^T y)|^2 + inv_weight/2 |y|^2 - b^T y, convex, C^1; its gradient is
  // sum A_i G_i + inv_weight y - b, zero exactly at the optimum.
  const double scale = 1.0 + p.b.norm();
  const double tol = cfg_.tol_rel * scale;
  auto eval = [&](const Vec6& yy, Vec6* grad, Mat6* hess) {
    double phi = 0.5 * inv_weight * yy.squaredNorm() - p.b.dot(yy);
    if (grad != nullptr) *grad = inv_weight * yy - p.b;
    if (hess != nullptr) hess->setZero();
    for (int i = 0; i < p.m; ++i) {
      const Vec3 x = p.B[i].transpose() * (p.A[i].transpose() * yy);
      Vec3 pr;
      Mat3 J;
      if (cone == Cone::kLorentz) {
        project_lorentz(x, p.mu[i], pr, J);
      } else {
        project_half(x, pr, J);
      }
      phi += 0.5 * pr.squaredNorm();
      if (grad != nullptr) *grad += p.A[i] * (p.B[i] * pr);
      if (hess != nullptr) {
        const Eigen::Matrix<double, 6, 3> AB = p.A[i] * p.B[i];
        *hess += AB * J * AB.transpose();
      }
    }
    return phi;
  };
  Vec6 g;
  Mat6 H;
  double phi = eval(y, &g, &H);
  for (int it = 0; it < cfg_.max_newton; ++it) {
    if ((g.cwiseProduct(p.mask)).norm() <= tol) return true;
    ++iters;
    // The unselected rows carry no constraint: identity there keeps y(j) = 0.
    const double reg = 1e-12 * (H.trace() + 1.0);
    for (int j = 0; j < 6; ++j) H(j, j) += p.mask(j) > 0.5 ? reg : 1.0;
    const Vec6 d = -H.ldlt().solve(g);
    const double slope = g.dot(d);
    if (!(slope < 0.0)) return false;
    double t = 1.0;
    bool accepted = false;
    for (int ls = 0; ls < cfg_.max_line_search; ++ls) {
      const Vec6 yt = y + t * d;
      const double phit = eval(yt, nullptr, nullptr);
      if (phit <= phi + 1e-4 * t * slope) {
        y = yt;
        accepted = true;
        break;
      }
      t *= 0.5;
    }
    // Round-off floor: no further decrease possible, accept if the residual is near the tolerance.
    if (!accepted) return (g.cwiseProduct(p.mask)).norm() <= 100.0 * tol;
    const double phi_prev = phi;
    phi = eval(y, &g, &H);
    if (!std::isfinite(phi)) return false;
    // Round-off floor: phi no longer decreases; accept if the residual is near the tolerance.
    if (phi_prev - phi <= 1e-15 * (1.0 + std::abs(phi))) return (g.cwiseProduct(p.mask)).norm() <= 1e3 * tol;
    // Infeasibility certificate (Farkas): along d = y/|y| the projections vanish, A^T d lies in
    // the polar cones, while b^T d > 0. Then no feasible G exists and the dual runs away.
    const double yn = y.norm();
    if (yn > 1e3 * scale) {
      const Vec6 dir = y / yn;
      double proj = 0.0;
      for (int i = 0; i < p.m; ++i) {
        const Vec3 x = p.B[i].transpose() * (p.A[i].transpose() * dir);
        Vec3 pr;
        Mat3 J;
        if (cone == Cone::kLorentz) {
          project_lorentz(x, p.mu[i], pr, J);
        } else {
          project_half(x, pr, J);
        }
        proj += pr.squaredNorm();
      }
      if (inv_weight == 0.0 && std::sqrt(proj) <= 1e-9 && p.b.dot(dir) > 1e-9 * scale) {
        return false;
      }
    }
  }
  return (g.cwiseProduct(p.mask)).norm() <= tol;
}

Vec3 single_contact_force(const ContactPoint& p, const Wrench& h_a_PF) {
  const Vec3 f = h_a_PF.head<3>();
  const Vec3 m = h_a_PF.tail<3>();
  const double qn = p.q_PF.norm();
  Vec3 g = f;
  if (qn > 1e-3) {
    const Vec3 nq = p.q_PF / qn;
    // skew(q)^+ = -skew(q) / |q|^2 on the plane normal to q.
    g = nq * nq.dot(f) - p.q_PF.cross(m) / (qn * qn);
  }
  // (11): no push on the object, no contact force. The seed tests q^T f >= 0; for a sole contact
  // q is normal to the load and that test is decided by noise, so the push is tested on n.
  if (-p.n_PF.dot(g) <= 0.0) g.setZero();
  return g;
}

Wrench fop_residual(const Contacts& c, const Selection& s, const Wrench& h_a_PF, const FopResult& r) {
  Wrench sum = Wrench::Zero();
  for (int i = 0; i < r.count && i < c.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    sum.head<3>() += r.gamma_a_PF[k];
    sum.tail<3>() += c.points[k].q_PF.cross(r.gamma_a_PF[k]);
  }
  return s.Pio_PF * (h_a_PF - sum);
}

FopResult Fop::solve(const Contacts& c, const Selection& s, double mu_s, const Wrench& h_a_PF) {
  FopResult r;
  r.count = c.count;
  for (int i = 0; i < kMaxContacts; ++i) {
    r.gamma_a_PF[static_cast<std::size_t>(i)].setZero();
    r.cone_cos[static_cast<std::size_t>(i)] = 1.0;
  }
  auto flag = [&]() {
    for (int i = 0; i < c.count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Vec3& G = r.gamma_a_PF[k];
      const double gn = G.norm();
      r.cone_cos[k] = gn > 1e-9 ? -c.points[k].n_PF.dot(G) / gn : 1.0;
      const double push = -c.points[k].n_PF.dot(G);
      const double tang = (G + c.points[k].n_PF * push).norm();
      r.slip[k] = tang > mu_s * push * (1.0 + 1e-9) + 1e-9;
    }
    r.residual = fop_residual(c, s, h_a_PF, r).norm();
  };
  bool finite = h_a_PF.allFinite() && std::isfinite(mu_s) && mu_s >= 0.0;
  for (int i = 0; i < c.count; ++i) {
    const ContactPoint& cp = c.points[static_cast<std::size_t>(i)];
    finite = finite && cp.q_PF.allFinite() && cp.n_PF.allFinite() && cp.t_PF.allFinite();
  }
  if (!finite || c.count < 0 || c.count > kMaxContacts) {
    warm_valid_ = false;
    r.status = FopStatus::kBadInput;
    r.count = 0;
    return r;
  }
  if (c.count == 0 || s.So_diag.isZero()) {
    warm_valid_ = false;
    r.status = FopStatus::kNoContact;
    return r;
  }
  if (c.count == 1) {
    r.gamma_a_PF[0] = single_contact_force(c.points[0], h_a_PF);
    r.status = FopStatus::kSingle;
    flag();
    return r;
  }

  Problem p;
  p.m = c.count;
  const Mat6 QgT = block_rotation(s.Qc).transpose();
  p.mask = s.So_diag;
  p.b = (QgT * h_a_PF).cwiseProduct(p.mask);
  for (int i = 0; i < p.m; ++i) {
    const ContactPoint& cp = c.points[static_cast<std::size_t>(i)];
    const double w = cfg_.weights[static_cast<std::size_t>(i)] > 0.0 ? cfg_.weights[static_cast<std::size_t>(i)] : 1.0;
    // H = diag(h_i): with G_i = G'_i / sqrt(h_i) the objective is 1/2 |G'|^2 and the cone is unchanged.
    p.inv_sqrt_w[i] = 1.0 / std::sqrt(w);
    p.mu[i] = mu_s;
    Eigen::Matrix<double, 6, 3> R;
    R.topRows<3>().setIdentity();
    R.bottomRows<3>() = skew(cp.q_PF);
    p.A[i] = p.mask.asDiagonal() * (QgT * R) * p.inv_sqrt_w[i];
    const Mat3 basis = basis_from_normal(cp.n_PF, cp.t_PF);
    p.B[i].col(0) = basis.col(0);
    p.B[i].col(1) = basis.col(1);
    p.B[i].col(2) = -cp.n_PF;
  }
  auto primal = [&](const Vec6& y, Cone cone) {
    for (int i = 0; i < p.m; ++i) {
      const Vec3 x = p.B[i].transpose() * (p.A[i].transpose() * y);
      Vec3 pr;
      Mat3 J;
      if (cone == Cone::kLorentz) {
        project_lorentz(x, p.mu[i], pr, J);
      } else {
        project_half(x, pr, J);
      }
      r.gamma_a_PF[static_cast<std::size_t>(i)] = p.B[i] * pr * p.inv_sqrt_w[i];
    }
  };

  Vec6 y = (warm_valid_ && warm_count_ == c.count && warm_case_ == s.contact_case) ? warm_y_ : Vec6::Zero();
  int iters = 0;
  if (newton(p, Cone::kLorentz, 0.0, y, iters)) {
    primal(y, Cone::kLorentz);
    r.status = FopStatus::kStick;
  } else {
    y.setZero();
    bool slip = newton(p, Cone::kHalfSpace, 0.0, y, iters);
    if (slip) {
      primal(y, Cone::kHalfSpace);
      slip = within_support_statics(c, h_a_PF, r.gamma_a_PF);
    }
    if (slip) {
      r.status = FopStatus::kSlip;
    } else {
      y.setZero();
      (void)newton(p, Cone::kHalfSpace, 1.0 / cfg_.elastic_weight, y, iters);
      primal(y, Cone::kHalfSpace);
      r.status = FopStatus::kUnbalanced;
    }
  }
  r.iterations = iters;
  // Only a sticking solution warm-starts the next cycle: the other stages start from zero.
  warm_valid_ = r.status == FopStatus::kStick;
  warm_count_ = c.count;
  warm_case_ = s.contact_case;
  warm_y_ = y;
  flag();
  if (r.status == FopStatus::kStick) {
    // Inside the cone by construction; clear round-off flags at the boundary.
    for (int i = 0; i < c.count; ++i) r.slip[static_cast<std::size_t>(i)] = false;
  }
  return r;
}

}  // namespace cdli::haptics
