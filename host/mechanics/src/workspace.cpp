// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/workspace.hpp"

#include <array>
#include <bit>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace cdli::mech {

DesignLoad design_load(const Machine& m, const PlatformModel& pm) noexcept {
  const WalkerModel& w = m.walker;
  const double bw = w.body_weight_N();
  DesignLoad d;
  d.vertical_N = w.vertical_bw * bw;
  d.lift_N = w.lift_bw * bw;
  d.shear_N = w.shear_bw * bw;
  d.cop_x_m = w.cop_x_m;
  d.cop_y_m = w.cop_y_m;
  d.free_moment_Nm = w.free_moment_Nm;
  d.inertia_force_N = pm.mass_kg * w.max_lin_acc_m_s2;
  d.ang_acc_rad_s2 = w.max_ang_acc_rad_s2;
  d.ang_vel_rad_s = w.max_ang_vel_rad_s;
  return d;
}

Wrench foot_wrench_PF(double fx, double fy, double push_down, double cop_x, double cop_y, double free_moment) noexcept {
  const Vec3 f(fx, fy, -push_down);
  const Vec3 c(cop_x, cop_y, 0.0);
  Wrench u;
  u.head<3>() = f;
  u.tail<3>() = c.cross(f) + Vec3(0.0, 0.0, free_moment);
  return u;
}

namespace {

// max over the foot set of m . u, u = foot_wrench_PF(...): multilinear in the box variables, so
// for fixed centre of pressure it separates; the rest is convex in (cop_x, cop_y): corners.
double foot_support(const Wrench& mv, const DesignLoad& d) {
  double best = -kInf;
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const double cx = sx * d.cop_x_m;
      const double cy = sy * d.cop_y_m;
      const double kf = -mv(2) - cy * mv(3) + cx * mv(4);
      const double v = d.shear_N * (std::fabs(mv(0) - cy * mv(5)) + std::fabs(mv(1) + cx * mv(5))) +
                       std::fmax(d.vertical_N * kf, -d.lift_N * kf) + d.free_moment_Nm * std::fabs(mv(5));
      best = std::fmax(best, v);
    }
  }
  return best;
}

}  // namespace

namespace {

// The design set at a pose: v = hold + inertia + (-T u), u the foot's action (G_PF, F/T origin).
struct DesignSet {
  Mat6 T{Mat6::Zero()};         // foot wrench (G_PF at the F/T origin) -> G_g at the centre of mass
  Mat3 I{Mat3::Zero()};         // inertia about the centre of mass, G_g
  double gyro{0.0};             // bound of |w x I w|
  Wrench hold{Wrench::Zero()};  // the cables hold the platform's weight: -h_wPF
};

DesignSet design_set(const PlatformModel& pm, const Pose& pose, const DesignLoad& d) {
  DesignSet s;
  s.T.topLeftCorner<3, 3>() = pose.Q;
  s.T.bottomRightCorner<3, 3>() = pose.Q;
  s.T.bottomLeftCorner<3, 3>() = skew(-(pose.Q * pm.com_PF)) * pose.Q;
  s.I = pose.Q * pm.inertia_cm_PF * pose.Q.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(pm.inertia_cm_PF, Eigen::EigenvaluesOnly);
  s.gyro = (es.eigenvalues().maxCoeff() - es.eigenvalues().minCoeff()) * d.ang_vel_rad_s * d.ang_vel_rad_s;
  s.hold(2) = pm.mass_kg * kGravity_m_s2;
  return s;
}

// For the facet normal n and the zonotope centre c (n . c given): the margin of that facet pair,
// (rad sum|r_i| - max over the design set of |n . (v - c)|) / sum|r_i|.
double facet_margin(const Wrench& n, double n_c, double rad, double sum_abs, const DesignSet& s, const DesignLoad& d) {
  const Wrench mf = s.T.transpose() * n;
  const Vec3 nm = n.tail<3>();
  const double inertia = d.inertia_force_N.dot(n.head<3>().cwiseAbs()) +
                         d.ang_acc_rad_s2 * (s.I * nm).cwiseAbs().sum() + s.gyro * nm.norm();
  const double h0 = n.dot(s.hold);
  const double up = h0 + inertia + foot_support(-mf, d);  // max n . v
  const double dn = -h0 + inertia + foot_support(mf, d);  // max -n . v
  const double worst = std::fmax(up - n_c, dn + n_c);
  return (rad * sum_abs - worst) / sum_abs;
}

}  // namespace

CapacityMargin design_margin(const Machine& m, const PlatformModel& pm, const Pose& pose, const Kinematics& k,
                             const DesignLoad& d) noexcept {
  CapacityMargin out;
  const Eigen::HouseholderQR<Eigen::Matrix<double, kCables, 6>> qr(k.W_cm.transpose());
  const Eigen::Matrix<double, kCables, kCables> Q = qr.householderQ();
  const Mat6 R = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
  const double rmax = R.diagonal().cwiseAbs().maxCoeff();
  if (!(rmax > 0.0) || R.diagonal().cwiseAbs().minCoeff() < 1e-10 * rmax) {
    out.singular = true;
    out.margin_N = -kInf;
    return out;
  }
  const Eigen::Matrix<double, kCables, 2> N = Q.rightCols<2>();
  const double rad = 0.5 * (m.tension_max_N - m.tension_min_N);
  const double mid = 0.5 * (m.tension_max_N + m.tension_min_N);
  const DesignSet set = design_set(pm, pose, d);

  double best = kInf;
  for (int i = 0; i < kCables; ++i) {
    for (int j = i + 1; j < kCables; ++j) {
      for (int l = j + 1; l < kCables; ++l) {
        const Vec3 c1(N(i, 0), N(j, 0), N(l, 0));
        const Vec3 c2(N(i, 1), N(j, 1), N(l, 1));
        const Vec3 rt = c1.cross(c2);
        const double sum_abs = rt.cwiseAbs().sum();
        if (sum_abs < 1e-9) continue;  // these 5 columns do not span a hyperplane
        // n with W^T n = r: n = R^-1 Q1^T r, r nonzero only on {i, j, l}.
        const Wrench qtr = Q.row(i).head<6>().transpose() * rt(0) + Q.row(j).head<6>().transpose() * rt(1) +
                           Q.row(l).head<6>().transpose() * rt(2);
        const Wrench n = R.triangularView<Eigen::Upper>().solve(qtr);
        best = std::fmin(best, facet_margin(n, mid * (rt(0) + rt(1) + rt(2)), rad, sum_abs, set, d));
        ++out.facets;
      }
    }
  }
  out.margin_N = std::fmin(best, rad);
  return out;
}

CapacityMargin design_margin_flagged(const Machine& m, const PlatformModel& pm, const Pose& pose, const Kinematics& k,
                                     const DesignLoad& d, std::uint8_t flagged) noexcept {
  CapacityMargin out;
  std::array<int, kCables> free_idx{};
  int nf = 0;
  Wrench c = Wrench::Zero();  // centre of the available set: free at mid, flagged at tau_min
  const double rad = 0.5 * (m.tension_max_N - m.tension_min_N);
  const double mid = 0.5 * (m.tension_max_N + m.tension_min_N);
  for (int i = 0; i < kCables; ++i) {
    if (((flagged >> i) & 1U) != 0U) {
      c += m.tension_min_N * k.W_cm.col(i);
    } else {
      free_idx[static_cast<std::size_t>(nf++)] = i;
      c += mid * k.W_cm.col(i);
    }
  }
  const double scale = k.W_cm.cwiseAbs().maxCoeff();
  if (nf < 6 || !(scale > 0.0)) {
    out.singular = true;
    out.margin_N = -kInf;
    return out;
  }
  const DesignSet set = design_set(pm, pose, d);
  double best = kInf;
  // Every facet normal is orthogonal to 5 free columns: n_r = (-1)^r det(M without row r), the
  // generalised cross product of the 6 x 5 matrix M of those columns.
  for (int mask = 0; mask < (1 << nf); ++mask) {
    if (std::popcount(static_cast<unsigned>(mask)) != 5) continue;
    Eigen::Matrix<double, 6, 5> M;
    int col = 0;
    for (int f = 0; f < nf; ++f) {
      if (((mask >> f) & 1) != 0) M.col(col++) = k.W_cm.col(free_idx[static_cast<std::size_t>(f)]) / scale;
    }
    Wrench n;
    for (int r = 0; r < 6; ++r) {
      Eigen::Matrix<double, 5, 5> minor;
      for (int rr = 0, o = 0; rr < 6; ++rr) {
        if (rr != r) minor.row(o++) = M.row(rr);
      }
      n(r) = ((r % 2) == 0 ? 1.0 : -1.0) * minor.determinant();
    }
    const double nn = n.norm();
    if (nn < 1e-9) continue;  // these 5 columns do not span a hyperplane
    n /= nn;
    double sum_abs = 0.0;
    for (int f = 0; f < nf; ++f) {
      if (((mask >> f) & 1) == 0) sum_abs += std::fabs(n.dot(k.W_cm.col(free_idx[static_cast<std::size_t>(f)])));
    }
    if (sum_abs < 1e-9 * scale) continue;
    best = std::fmin(best, facet_margin(n, n.dot(c), rad, sum_abs, set, d));
    ++out.facets;
  }
  if (out.facets == 0) {
    out.singular = true;
    out.margin_N = -kInf;
    return out;
  }
  out.margin_N = std::fmin(best, rad);
  return out;
}

}  // namespace cdli::mech
