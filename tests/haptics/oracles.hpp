// SPDX-License-Identifier: Apache-2.0
#pragma once
// Independent solvers for the FOP tests, written for the tests only (dense, allocating):
//  - socp_barrier: a primal log-barrier interior-point method with infeasible-start Newton
//    steps for  min 1/2 |G|^2  s.t.  A G = b,  |t_i| < mu_i lambda_i  (the exact cones);
//  - halfspace_bruteforce: every active set of the half-space (slipping) problem, each solved
//    as an equality-constrained least-norm problem; the best feasible one is the optimum.
#include <Eigen/Dense>
#include <cmath>
#include <optional>
#include <vector>

namespace cdli::haptics::testing {

using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;

struct ConeData {
  std::vector<Eigen::Vector3d> n;  // outward normals
  std::vector<double> mu;
};

// A: rows x 3m (only the constrained rows), b: rows.
inline std::optional<VecX> socp_barrier(const MatX& A, const VecX& b, const ConeData& c) {
  const int m = static_cast<int>(c.n.size());
  const int nv = 3 * m;
  const int r = static_cast<int>(A.rows());
  VecX x(nv);
  for (int i = 0; i < m; ++i) x.segment<3>(3 * i) = -c.n[static_cast<std::size_t>(i)];
  VecX nu = VecX::Zero(r);
  auto in_domain = [&](const VecX& z) {
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d g = z.segment<3>(3 * i);
      const auto& n = c.n[static_cast<std::size_t>(i)];
      const double s = -n.dot(g);
      const double w = (g + n * s).norm();
      if (!(c.mu[static_cast<std::size_t>(i)] * s > w)) return false;
    }
    return true;
  };
  // grad and Hessian of t/2|x|^2 - sum log(mu^2 s^2 - |w|^2)
  auto derivs = [&](const VecX& z, double t, VecX& g, MatX& H) {
    g = t * z;
    H = t * MatX::Identity(nv, nv);
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d G = z.segment<3>(3 * i);
      const auto& n = c.n[static_cast<std::size_t>(i)];
      const double mu2 = c.mu[static_cast<std::size_t>(i)] * c.mu[static_cast<std::size_t>(i)];
      // q(G) = mu^2 (n.G)^2 - |P G|^2 with P = I - n n^T ; = G^T M G, M = mu^2 n n^T - P
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
      const Eigen::Matrix3d M = mu2 * n * n.transpose() - P;
      const double q = G.dot(M * G);
      const Eigen::Vector3d dq = 2.0 * M * G;
      g.segment<3>(3 * i) += -dq / q;
      H.block<3, 3>(3 * i, 3 * i) += dq * dq.transpose() / (q * q) - 2.0 * M / q;
    }
  };
  auto F = [&](const VecX& z, double t) {
    double v = 0.5 * t * z.squaredNorm();
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d G = z.segment<3>(3 * i);
      const auto& n = c.n[static_cast<std::size_t>(i)];
      const double mu2 = c.mu[static_cast<std::size_t>(i)] * c.mu[static_cast<std::size_t>(i)];
      const Eigen::Matrix3d M = mu2 * n * n.transpose() - (Eigen::Matrix3d::Identity() - n * n.transpose());
      v -= std::log(G.dot(M * G));
    }
    return v;
  };
  // Phase 1: a strictly feasible point. With u = (G, s) and z_i = G_i - s n_i, minimise s
  // under A G = b and z_i inside the cones, from G = A^+ b and a large s; stop once s < 0.
  {
    const int nu1 = nv + 1;
    VecX u(nu1);
    u.head(nv) = A.completeOrthogonalDecomposition().solve(b);
    double s0 = 1.0;
    for (int i = 0; i < m; ++i)
      s0 = std::max(s0, 2.0 * u.segment<3>(3 * i).norm() * (1.0 + 1.0 / c.mu[static_cast<std::size_t>(i)]));
    u(nv) = s0;
    auto zq = [&](const VecX& uu, int i, Eigen::Vector3d& z, Eigen::Matrix3d& M) {
      const auto& n = c.n[static_cast<std::size_t>(i)];
      const double mu2 = c.mu[static_cast<std::size_t>(i)] * c.mu[static_cast<std::size_t>(i)];
      M = mu2 * n * n.transpose() - (Eigen::Matrix3d::Identity() - n * n.transpose());
      z = uu.segment<3>(3 * i) - uu(nv) * n;
      const double sn = -n.dot(z);
      return sn > 0.0 && c.mu[static_cast<std::size_t>(i)] * sn > (z + n * sn).norm();
    };
    auto Phi = [&](const VecX& uu, double t, bool& ok) {
      double v = t * uu(nv);
      ok = true;
      for (int i = 0; i < m; ++i) {
        Eigen::Vector3d z;
        Eigen::Matrix3d M;
        if (!zq(uu, i, z, M)) {
          ok = false;
          return 0.0;
        }
        v -= std::log(z.dot(M * z));
      }
      return v;
    };
    MatX Aext = MatX::Zero(r, nu1);
    Aext.leftCols(nv) = A;
    bool found = false;
    for (double t = 1.0; t <= 1e12 && !found; t *= 4.0) {
      for (int it = 0; it < 100; ++it) {
        VecX g = VecX::Zero(nu1);
        MatX H = MatX::Zero(nu1, nu1);
        g(nv) = t;
        for (int i = 0; i < m; ++i) {
          Eigen::Vector3d z;
          Eigen::Matrix3d M;
          (void)zq(u, i, z, M);
          const double q = z.dot(M * z);
          const Eigen::Vector3d dq = 2.0 * M * z;
          const Eigen::Matrix3d Hz = dq * dq.transpose() / (q * q) - 2.0 * M / q;
          Eigen::Matrix<double, 3, Eigen::Dynamic> D = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, nu1);
          D.block<3, 3>(0, 3 * i).setIdentity();
          D.col(nv) = -c.n[static_cast<std::size_t>(i)];
          g += D.transpose() * (-dq / q);
          H += D.transpose() * Hz * D;
        }
        MatX K = MatX::Zero(nu1 + r, nu1 + r);
        K.topLeftCorner(nu1, nu1) = H;
        K.topRightCorner(nu1, r) = Aext.transpose();
        K.bottomLeftCorner(r, nu1) = Aext;
        VecX rhs = VecX::Zero(nu1 + r);
        rhs.head(nu1) = -g;
        const VecX du = K.fullPivLu().solve(rhs).head(nu1);
        const double dec = -g.dot(du);
        if (dec < 1e-12) break;
        bool ok = false;
        const double f0 = Phi(u, t, ok);
        double st = 1.0;
        for (; st > 1e-14; st *= 0.5) {
          bool okn = false;
          const double f1 = Phi(u + st * du, t, okn);
          if (okn && f1 <= f0 - 0.25 * st * dec) break;
        }
        if (st <= 1e-14) break;
        u += st * du;
        if (u(nv) < -1e-9 * (1.0 + b.norm())) {
          found = true;
          break;
        }
      }
    }
    if (!found) return std::nullopt;
    x = u.head(nv);
    if (!in_domain(x)) return std::nullopt;
  }
  // Phase 2: feasible Newton on t f0 + barrier along the central path, t up to 1e13.
  const Eigen::JacobiSVD<MatX> svd(A, Eigen::ComputeFullV);
  const auto rank = svd.rank();
  const MatX N = svd.matrixV().rightCols(nv - rank);
  for (double t = 1.0; t <= 1e13; t *= 4.0) {
    for (int it = 0; it < 100; ++it) {
      VecX g;
      MatX H;
      derivs(x, t, g, H);
      // Null-space Newton step: exact A dx = 0 whatever the conditioning of H.
      const VecX dx = N * (N.transpose() * H * N).ldlt().solve(-(N.transpose() * g));
      const double dec = -g.dot(dx);
      if (dec < 1e-12) break;
      double s = 1.0;
      const double f0 = F(x, t);
      while (s > 1e-14 && (!in_domain(x + s * dx) || F(x + s * dx, t) > f0 - 0.25 * s * dec)) s *= 0.5;
      if (s <= 1e-14) break;
      x += s * dx;
    }
  }
  if ((A * x - b).norm() > 1e-8 * (1.0 + b.norm())) return std::nullopt;
  return x;
}

inline std::optional<VecX> halfspace_bruteforce(const MatX& A, const VecX& b, const ConeData& c) {
  const int m = static_cast<int>(c.n.size());
  const int nv = 3 * m;
  std::optional<VecX> best;
  double best_obj = 1e300;
  for (int mask = 0; mask < (1 << m); ++mask) {
    const int k = __builtin_popcount(static_cast<unsigned>(mask));
    MatX C = MatX::Zero(A.rows() + k, nv);
    VecX d = VecX::Zero(A.rows() + k);
    C.topRows(A.rows()) = A;
    d.head(A.rows()) = b;
    int row = static_cast<int>(A.rows());
    for (int i = 0; i < m; ++i) {
      if ((mask >> i) & 1) C.block<1, 3>(row++, 3 * i) = c.n[static_cast<std::size_t>(i)].transpose();
    }
    const VecX x = C.completeOrthogonalDecomposition().solve(d);
    if ((C * x - d).norm() > 1e-9 * (1.0 + d.norm())) continue;
    bool ok = true;
    for (int i = 0; i < m && ok; ++i) ok = -c.n[static_cast<std::size_t>(i)].dot(x.segment<3>(3 * i)) >= -1e-9;
    if (!ok) continue;
    const double obj = x.squaredNorm();
    if (obj < best_obj) {
      best_obj = obj;
      best = x;
    }
  }
  return best;
}

}  // namespace cdli::haptics::testing
