// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/kinematics.hpp"

#include <cmath>

#include <Eigen/Cholesky>

namespace cdli::mech {

void ikp(const PlatformModel& pm, const Pose& pose, Kinematics& out) noexcept {
  const Vec3 com = pose.Q * pm.com_PF;
  for (int i = 0; i < kCables; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 arm = pose.Q * pm.attach_PF[k];
    const Vec3 l = pm.anchor[k] - pose.p - arm;
    const double rho = l.norm();
    const Vec3 u = l / rho;
    out.rho_m(i) = rho;
    out.u.col(i) = u;
    out.arm.col(i) = arm;
    out.W.col(i).head<3>() = u;
    out.W.col(i).tail<3>() = arm.cross(u);
    out.W_cm.col(i).head<3>() = u;
    out.W_cm.col(i).tail<3>() = (arm - com).cross(u);
  }
}

Mat6 t_cm(const PlatformModel& pm, const Mat3& Q) noexcept {
  const Mat3 R = Q * pm.ft_rot_PF;  // sensor axes -> G_g
  const Vec3 r = Q * (pm.ft_origin_PF - pm.com_PF);
  Mat6 T = Mat6::Zero();
  T.topLeftCorner<3, 3>() = R;
  T.bottomRightCorner<3, 3>() = R;
  T.bottomLeftCorner<3, 3>() = skew(r) * R;
  return T;
}

const char* to_string(DkpStatus s) noexcept {
  switch (s) {
    case DkpStatus::Ok:
      return "ok";
    case DkpStatus::Inconsistent:
      return "inconsistent";
    case DkpStatus::NotConverged:
      return "not-converged";
    case DkpStatus::BranchJump:
      return "branch-jump";
    case DkpStatus::BadInput:
      return "bad-input";
  }
  return "?";
}

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

double residual(const PlatformModel& pm, const Pose& x, const Lengths& rho_m, std::uint8_t ignored, Kinematics& k,
                Lengths& r) {
  ikp(pm, x, k);
  r = k.rho_m - rho_m;
  for (int i = 0; i < kCables; ++i) {
    if (((ignored >> i) & 1U) != 0U) r(i) = 0.0;
  }
  return r.squaredNorm();
}

Pose retract(const Pose& x, const Vec6& d) {
  Pose y;
  y.p = x.p + d.head<3>();
  y.Q = rotvec_exp(d.tail<3>()) * x.Q;
  // Re-orthonormalize so that thousands of warm-started cycles do not drift off SO(3).
  const Eigen::Quaterniond q(y.Q);
  y.Q = q.normalized().toRotationMatrix();
  return y;
}

}  // namespace

DkpResult dkp(const PlatformModel& pm, const Lengths& rho_measured_m, const Pose& warm,
              const DkpOptions& opt) noexcept {
  DkpResult res;
  res.pose = warm;
  const std::uint8_t ignored = opt.ignored_cables;
  int n_ignored = 0;
  for (int i = 0; i < kCables; ++i) n_ignored += static_cast<int>((ignored >> i) & 1U);
  if (!rho_measured_m.allFinite() || (rho_measured_m.array() <= 0.0).any() || !warm.p.allFinite() ||
      !warm.Q.allFinite() || n_ignored > 2) {
    res.status = DkpStatus::BadInput;
    return res;
  }
  Kinematics k;
  Lengths r;
  Pose x = warm;
  double cost = residual(pm, x, rho_measured_m, ignored, k, r);
  double mu = 1e-9;  // almost Gauss-Newton: warm starts converge quadratically
  bool converged = false;
  int it = 0;
  while (it < opt.max_iterations) {
    ++it;
    // J = d rho / d[p; theta] = -W^T (W about the F/T origin, which is what p moves).
    Eigen::Matrix<double, kCables, 6> J = -k.W.transpose();
    for (int i = 0; i < kCables; ++i) {
      if (((ignored >> i) & 1U) != 0U) J.row(i).setZero();
    }
    Mat6 A = J.transpose() * J;
    const Vec6 g = J.transpose() * r;
    const Vec6 diag = A.diagonal();
    A.diagonal() += mu * diag + Vec6::Constant(1e-15);
    const Vec6 d = -A.ldlt().solve(g);
    if (!d.allFinite()) break;
    const Pose y = retract(x, d);
    Kinematics ky;
    Lengths ry;
    const double cy = residual(pm, y, rho_measured_m, ignored, ky, ry);
    const double step = d.head<3>().norm() + d.tail<3>().norm();
    if (cy <= cost) {
      // No measurable decrease left (noisy lengths leave a nonzero minimum): converged.
      const bool flat = cost - cy <= 1e-10 * cost;
      x = y;
      k = ky;
      r = ry;
      cost = cy;
      mu = std::fmax(mu * 0.1, 1e-12);
      if (step < opt.step_tol || flat) {
        converged = true;
        break;
      }
    } else {
      mu *= 10.0;
      if (step < opt.step_tol) {  // no decrease at machine precision: at the minimum
        converged = true;
        break;
      }
    }
  }
  res.pose = x;
  res.iterations = it;
  res.residual_m = r;
  res.residual_max_m = r.cwiseAbs().maxCoeff();
  res.residual_rms_m = std::sqrt(r.squaredNorm() / static_cast<double>(kCables - n_ignored));
  if (!converged) {
    res.status = DkpStatus::NotConverged;
  } else if ((x.p - warm.p).norm() > opt.max_jump_m ||
             Eigen::AngleAxisd(x.Q * warm.Q.transpose()).angle() > opt.max_jump_rad) {
    res.status = DkpStatus::BranchJump;
  } else if (res.residual_max_m > opt.residual_tol_m) {
    res.status = DkpStatus::Inconsistent;
  } else {
    res.status = DkpStatus::Ok;
  }
  return res;
}

DkpResult dkp_cold(const PlatformModel& pm, const Lengths& rho_measured_m, const DkpOptions& opt) noexcept {
  // Bounded multi-start: the workspace centre, then its 8 tilted variants; the first consistent
  // solution wins, else the smallest residual.
  DkpOptions o = opt;
  o.max_jump_m = 1e9;
  o.max_jump_rad = 1e9;
  const Vec3 c = (pm.ws.lo + pm.ws.hi) / 2;
  DkpResult best;
  best.residual_max_m = kInf;
  for (int s = 0; s < 9; ++s) {
    Pose start{c, Mat3::Identity()};
    if (s > 0) {
      const double t = pm.ws_tilt_rad;
      start.Q = rpy_to_matrix((s & 1) != 0 ? t : -t, (s & 2) != 0 ? t : -t, (s & 4) != 0 ? t : -t);
    }
    DkpResult r = dkp(pm, rho_measured_m, start, o);
    if (r.status == DkpStatus::Ok) return r;
    if (r.status != DkpStatus::BadInput && r.residual_max_m < best.residual_max_m) best = r;
  }
  return best;
}

Motion MotionEstimator::update(const Pose& pose, double t_s) noexcept {
  Motion m;
  if (n_ > 0 && !(t_s > t_[0])) {  // non-increasing time: restart rather than divide by <= 0
    n_ = 0;
  }
  if (n_ >= 2) {
    // Samples x0 (t0), x1 (t1), x2 (t2 = now); h1 = t1 - t0, h2 = t2 - t1, all measured.
    const double h1 = t_[0] - t_[1];
    const double h2 = t_s - t_[0];
    const Vec3 v1 = (prev_[0].p - prev_[1].p) / h1;  // mean velocity over [t0, t1]
    const Vec3 v2 = (pose.p - prev_[0].p) / h2;
    const Vec3 w1 = rotvec_log(prev_[0].Q * prev_[1].Q.transpose()) / h1;
    const Vec3 w2 = rotvec_log(pose.Q * prev_[0].Q.transpose()) / h2;
    const double hm = 0.5 * (h1 + h2);
    m.a_m_s2 = (v2 - v1) / hm;
    m.alpha_rad_s2 = (w2 - w1) / hm;
    // Mean velocity is the velocity at the interval's midpoint; extrapolate to now.
    m.v_m_s = v2 + m.a_m_s2 * (0.5 * h2);
    m.omega_rad_s = w2 + m.alpha_rad_s2 * (0.5 * h2);
    m.valid = true;
  }
  prev_[1] = prev_[0];
  t_[1] = t_[0];
  prev_[0] = pose;
  t_[0] = t_s;
  n_ = n_ < 2 ? n_ + 1 : 2;
  return m;
}

Calibration home_calibration(const PlatformModel& pm, const ReelModel& reel, const Counts& counts_at_home) noexcept {
  Calibration c;
  c.m_per_count = reel.m_per_count();
  Kinematics k;
  ikp(pm, pm.home, k);
  for (int i = 0; i < kCables; ++i) {
    c.offset_m(i) = k.rho_m(i) - static_cast<double>(counts_at_home(i)) * c.m_per_count;
  }
  return c;
}

namespace {
double stretch_factor(const ReelModel& reel, double tension_N) noexcept {
  const double t = (std::isfinite(tension_N) && tension_N > 0.0) ? tension_N : 0.0;
  return 1.0 + t / reel.cable_EA_N;
}
}  // namespace

Lengths stretched_lengths(const ReelModel& reel, const Lengths& paid_out_m, const Lengths& tension_N) noexcept {
  Lengths d;
  for (int i = 0; i < kCables; ++i) d(i) = paid_out_m(i) * stretch_factor(reel, tension_N(i));
  return d;
}

Lengths paid_out_lengths(const ReelModel& reel, const Lengths& geometric_m, const Lengths& tension_N) noexcept {
  Lengths x;
  for (int i = 0; i < kCables; ++i) x(i) = geometric_m(i) / stretch_factor(reel, tension_N(i));
  return x;
}

Calibration home_calibration(const PlatformModel& pm, const ReelModel& reel, const Counts& counts_at_home,
                             const Lengths& tension_at_home_N) noexcept {
  Calibration c;
  c.m_per_count = reel.m_per_count();
  Kinematics k;
  ikp(pm, pm.home, k);
  const Lengths x = paid_out_lengths(reel, k.rho_m, tension_at_home_N);
  for (int i = 0; i < kCables; ++i) {
    c.offset_m(i) = x(i) - static_cast<double>(counts_at_home(i)) * c.m_per_count;
  }
  return c;
}

Lengths lengths_from_counts(const Calibration& cal, const Counts& counts) noexcept {
  Lengths l;
  for (int i = 0; i < kCables; ++i) l(i) = cal.offset_m(i) + static_cast<double>(counts(i)) * cal.m_per_count;
  return l;
}

}  // namespace cdli::mech
