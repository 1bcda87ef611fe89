// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/foot_cycle.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <limits>

namespace cdli::haptics {

Vec6 penetration_correction_PF(const Contacts& c, const Penetrations& pen) {
  Mat6 JtJ = Mat6::Zero();
  Vec6 Jtb = Vec6::Zero();
  for (int i = 0; i < c.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    Vec6 row;
    row.head<3>() = c.points[k].n_PF;
    row.tail<3>() = c.points[k].q_PF.cross(c.points[k].n_PF);
    JtJ += row * row.transpose();
    // Signed: a margin point's gap is closed as a penetration is (only where the selection puts
    // the DOF in admittance, i.e. while the foot pushes toward the object).
    Jtb += row * pen[k].signed_m;
  }
  // The tiny ridge picks the least-norm displacement along the directions the contacts leave free.
  JtJ += 1e-9 * (JtJ.trace() + 1.0) * Mat6::Identity();
  return JtJ.ldlt().solve(Jtb);
}

Vec6 contact_rest_correction_PF(const Contacts& c, const Penetrations& pen, const Wrench& h_a_PF, const Vec6& k_diag,
                                int max_iterations) {
  Vec3 n_sum = Vec3::Zero();
  for (int i = 0; i < c.count; ++i) n_sum += c.points[static_cast<std::size_t>(i)].n_PF;
  if (c.count == 0 || n_sum.norm() < 1e-9) return Vec6::Zero();
  // The load that presses the sole onto its contacts: the normal force and the tilting moment.
  // The tangential force and the free moment are the friction's (the stick proxy's) to hold; in
  // w they would slide or twist the rest pose, which the ground's shape does not stop.
  const Vec3 n = n_sum.normalized();
  Vec6 w;
  w.head<3>() = n * n.dot(h_a_PF.head<3>());
  w.tail<3>() = h_a_PF.tail<3>() - n * n.dot(h_a_PF.tail<3>());
  // The spring's compliance in all six directions. (Kept to the admittance directions, so that
  // the rest pose needs no slide along a kink's inclined normal, the SIL walk's mean time to the
  // first stop over seeds 1-6 was 19.4 s against 21.0 s.)
  const Mat6 k_inv = k_diag.cwiseMax(1e-9).cwiseInverse().asDiagonal();
  // The dual: min 1/2 l^T H l + c^T l over l >= 0 (a force per contact), H = A M A^T,
  // c = A M w - b; then delta = M (w + A^T l). Lawson-Hanson's active set, exact for these <= 8
  // contacts, bounded by max_iterations; a ridge of 1e-12 tr(H) makes redundant contacts (a
  // sole's two corners of one edge) share their force instead of making H singular.
  using Mat8 = Eigen::Matrix<double, kMaxContacts, kMaxContacts>;
  using Vec8 = Eigen::Matrix<double, kMaxContacts, 1>;
  const int n_c = c.count;
  Eigen::Matrix<double, kMaxContacts, 6> A = Eigen::Matrix<double, kMaxContacts, 6>::Zero();
  Vec8 b = Vec8::Zero();
  for (int i = 0; i < n_c; ++i) {
    const auto k = static_cast<std::size_t>(i);
    A.row(i).head<3>() = c.points[k].n_PF.transpose();
    A.row(i).tail<3>() = c.points[k].q_PF.cross(c.points[k].n_PF).transpose();
    b(i) = pen[k].signed_m;
  }
  Mat8 H = A * k_inv * A.transpose();
  H += (1e-12 * (H.trace() + 1e-30)) * Mat8::Identity();
  const Vec8 cvec = A * (k_inv * w) - b;
  Vec8 lambda = Vec8::Zero();
  std::array<bool, kMaxContacts> free_set{};
  const double tol = 1e-12 * (H.diagonal().cwiseAbs().maxCoeff() + 1e-30) * 1e3 + 1e-15;
  auto solve_free = [&]() {
    Mat8 Hf = Mat8::Identity();
    Vec8 rf = Vec8::Zero();
    for (int i = 0; i < n_c; ++i) {
      if (!free_set[static_cast<std::size_t>(i)]) continue;
      rf(i) = -cvec(i);
      for (int j = 0; j < n_c; ++j) {
        if (free_set[static_cast<std::size_t>(j)]) Hf(i, j) = H(i, j);
      }
    }
    return Vec8(Hf.ldlt().solve(rf));
  };
  for (int it = 0; it < max_iterations; ++it) {
    const Vec8 g = H * lambda + cvec;
    int j_add = -1;
    double g_min = -tol;
    for (int i = 0; i < n_c; ++i) {
      if (!free_set[static_cast<std::size_t>(i)] && g(i) < g_min) {
        g_min = g(i);
        j_add = i;
      }
    }
    if (j_add < 0) break;  // KKT: every bound contact's gradient is >= 0
    free_set[static_cast<std::size_t>(j_add)] = true;
    for (int inner = 0; inner <= n_c; ++inner) {
      const Vec8 z = solve_free();
      double alpha = 1.0;
      int j_drop = -1;
      for (int i = 0; i < n_c; ++i) {
        if (free_set[static_cast<std::size_t>(i)] && z(i) <= 0.0) {
          const double den = lambda(i) - z(i);
          const double a_i = den > 0.0 ? lambda(i) / den : 0.0;
          if (a_i < alpha) {
            alpha = a_i;
            j_drop = i;
          }
        }
      }
      if (j_drop < 0) {
        lambda = z;
        break;
      }
      lambda += alpha * (z - lambda);
      for (int i = 0; i < n_c; ++i) {
        if (free_set[static_cast<std::size_t>(i)] && (i == j_drop || lambda(i) <= 0.0)) {
          free_set[static_cast<std::size_t>(i)] = false;
          lambda(i) = 0.0;
        }
      }
    }
  }
  Vec6 delta = k_inv * (w + A.transpose() * lambda);
  return delta;
}

FootHaptics::FootHaptics(std::uint8_t foot, const FootCycleConfig& cfg)
    : foot_(foot),
      cfg_(cfg),
      geometry_(cfg.geometry),
      fop_(cfg.fop),
      proxy_(cfg.proxy),
      hybrid_(cfg.gains),
      passivity_(cfg.passivity),
      wd_(foot, cfg.watchdog) {}

const FootCycleOutput& FootHaptics::step(double now_s, const ContactSet* new_set, const PlatformState& st,
                                         const Vec6& twist_d_G, double dt_s) {
  poses_[static_cast<std::size_t>(pose_head_)] = PoseAt{now_s, st.p_G, st.Q};
  pose_head_ = (pose_head_ + 1) % kPoseHistory;
  const Vec3 f_a = st.h_a_PF.head<3>();
  const double load_N = -f_a.z();
  FootCycleOutput& o = out_;
  o.vem = wd_.step(now_s, new_set != nullptr, load_N);
  if (new_set != nullptr && !o.vem.freeze && new_set->foot == foot_) {
    set_ = *new_set;
    contacts_ = merge_contacts(set_, cfg_.geometry.merge_distance_m);
    // The pose at the set's stamp: the newest recorded pose not after it.
    const double stamp_s = static_cast<double>(set_.stamp_ns) * 1e-9;
    Vec3 p_at = st.p_G;
    Mat3 Q_at = st.Q;
    for (int i = 0; i < kPoseHistory; ++i) {
      const PoseAt& h = poses_[static_cast<std::size_t>((pose_head_ - 1 - i + 2 * kPoseHistory) % kPoseHistory)];
      if (h.t_s < 0.0) break;
      if (h.t_s <= stamp_s + 1e-9) {
        p_at = h.p_G;
        Q_at = h.Q;
        break;
      }
    }
    proxy_.on_set(contacts_, set_.object_id, p_at, Q_at);
  }
  const Penetrations pen = proxy_.update(contacts_, st.p_G, st.Q, st.v_G, st.w_G, st.a_G, st.dw_G);
  bool approaching = false;
  double max_pen_m = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < contacts_.count; ++k) {
    const ContactPoint& cp = contacts_.points[static_cast<std::size_t>(k)];
    max_pen_m = std::max(max_pen_m, pen[static_cast<std::size_t>(k)].signed_m);
    if (pen[static_cast<std::size_t>(k)].signed_m >= -cfg_.geometry.approach_gap_m) {
      const Vec3 v_point_G = st.v_G + st.w_G.cross(st.Q * cp.q_PF);
      approaching = approaching || (-(st.Q * cp.n_PF).dot(v_point_G) > cfg_.geometry.approach_enter_m_s);
    }
  }
  o.selection = geometry_.select(contacts_, set_.material, st.h_a_PF, st.Q, approaching, max_pen_m);
  o.fop = fop_.solve(contacts_, o.selection, set_.material.mu_s, st.h_a_PF);
  o.hdr = render(contacts_, set_.material, o.fop, pen, cfg_.hdr);

  const Mat6 Qo = block_rotation(st.Q);
  const Vec6 corr_PF = cfg_.rest_correction ? contact_rest_correction_PF(contacts_, pen, st.h_a_PF, cfg_.gains.kp_pos,
                                                                         cfg_.rest_max_iterations)
                                            : penetration_correction_PF(contacts_, pen);
  o.pose_err_G = Qo * corr_PF;
  Mat6 Pi_G = o.selection.Pi_G;
  if (o.vem.hold_admittance) {
    // Silent VEM under a loaded foot: hold the normal force and both tilts in admittance at the
    // pose of the moment the VEM fell silent, whatever the frozen set says.
    if (!holding_) {
      holding_ = true;
      hold_p_G_ = st.p_G;
      hold_Q_ = st.Q;
    }
    Vec6 s;
    s << 0, 0, 1, 1, 1, 0;
    const Mat6 Pi_hold = Qo * Mat6(s.asDiagonal()) * Qo.transpose();
    // Keep what the frozen selection already holds, add the hold directions.
    Pi_G = Pi_hold + Pi_G - Pi_hold * Pi_G;
    Pi_G = 0.5 * (Pi_G + Pi_G.transpose());
    o.pose_err_G.head<3>() = hold_p_G_ - st.p_G;
    const Eigen::AngleAxisd aa(hold_Q_ * st.Q.transpose());
    o.pose_err_G.tail<3>() = aa.angle() * aa.axis();
  } else {
    holding_ = false;
  }
  Vec6 twist;
  twist << st.v_G, st.w_G;
  o.h_stick_G.setZero();
  o.sliding = false;
  const double push_N = std::max(0.0, -o.selection.n_mean_PF.dot(st.h_a_PF.head<3>()));
  if (cfg_.stick.on && o.selection.pushing && contacts_.count > 0 && set_.material.mu_s > 0.0) {
    if (!sticking_) {
      sticking_ = true;
      stick_p_G_ = st.p_G;
      stick_Q_ = st.Q;
    }
    // The anchor rides on the washout's belt.
    const Vec6 td = twist_d_G * o.vem.motion_scale;
    stick_p_G_ += td.head<3>() * dt_s;
    const Vec3 dth = td.tail<3>() * dt_s;
    if (dth.norm() > 0.0) stick_Q_ = Eigen::AngleAxisd(dth.norm(), dth.normalized()).toRotationMatrix() * stick_Q_;
    // The friction DOFs: constrained by the FOP, not held by admittance, and of those only the
    // ones friction holds: the translations across the contact's mean normal and the turn about
    // it. Along the normal and in tilt the object itself reacts (h_r): a soft mat is rendered in
    // impedance, so Pio - Pi held its normal too, and the stick spring (anchored where the sole
    // first touched) added its 4 kN/m to the mat's 5 kN/m (9.1 kN/m measured at the plant).
    const Vec3 n_G = (st.Q * o.selection.n_mean_PF).normalized();
    Mat6 P_fric = Mat6::Zero();
    if (n_G.allFinite()) {
      P_fric.topLeftCorner<3, 3>() = Mat3::Identity() - n_G * n_G.transpose();
      P_fric.bottomRightCorner<3, 3>() = n_G * n_G.transpose();
    }
    const Mat6 S = P_fric * (o.selection.Pio_G - o.selection.Pi_G) * P_fric;
    Vec6 e;
    e.head<3>() = stick_p_G_ - st.p_G;
    const Eigen::AngleAxisd aa(stick_Q_ * st.Q.transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    const Vec6 es = S * e;
    // The damper acts on the sole's velocity relative to its anchor (the belt), like the spring:
    // on the lab twist it would brake a sole that the belt carries at its own speed.
    Vec6 h = S * (cfg_.stick.kp.cwiseProduct(es) - cfg_.stick.kd.cwiseProduct(S * (twist - td)));
    const double f_max = set_.material.mu_s * push_N;
    const double m_max = f_max * cfg_.stick.r_torsion_m;
    const double f = h.head<3>().norm();
    const double m = h.tail<3>().norm();
    if (f > f_max) {
      h.head<3>() *= f_max / f;
      // Drag the anchor so that the spring alone sits on the cone.
      const double ks = std::max(cfg_.stick.kp(0), 1e-9);
      const double el = es.head<3>().norm();
      if (el * ks > f_max && el > 0.0) stick_p_G_ -= es.head<3>() * (1.0 - f_max / (el * ks));
      o.sliding = true;
    }
    if (m > m_max) {
      h.tail<3>() *= m_max / m;
      const double kr = std::max(cfg_.stick.kp(5), 1e-9);
      const double er = es.tail<3>().norm();
      if (er * kr > m_max && er > 0.0) {
        const Vec3 back = es.tail<3>() * (1.0 - m_max / (er * kr));
        stick_Q_ = Eigen::AngleAxisd(back.norm(), back.normalized()).toRotationMatrix().transpose() * stick_Q_;
      }
      o.sliding = true;
    }
    o.h_stick_G = h;
  } else {
    sticking_ = false;
  }
  HybridInput in;
  in.Pi_G = Pi_G;
  in.pose_err_G = o.pose_err_G;
  in.twist_err_G = twist_d_G * o.vem.motion_scale - twist;
  in.h_p_G = Qo * o.hdr.h_p_PF;
  // The reaction is rendered in the directions the contact constrains (Pi_o, (9)) only. Its
  // moments are about the F/T origin: for a line or point contact the reaction has a moment about
  // the origin in the free rotation (about the line), which the null-force law would otherwise
  // render. At a heel-first landing that was 120-200 N m of pitch from the floor's impact
  // damping, the plate slapped down at 6 rad/s and the transfer into admittance carried it on.
  // (Not pushing, the contact is eliminated and Pi_o is zero: the reaction is then rendered as it
  // is, so a foot resting on the floor below the push threshold still meets it.)
  const Wrench h_r_G = Qo * o.hdr.h_r_PF;
  in.h_r_G = (o.selection.pushing ? Wrench(o.selection.Pio_G * h_r_G) : h_r_G) + o.h_stick_G;
  in.h_a_G = Qo * st.h_a_PF;
  in.Q = st.Q;
  in.dt_s = dt_s;
  in.contact_depth_m = contacts_.count > 0 ? std::max(0.0, max_pen_m) : 0.0;
  in.free_space = true;
  for (const ControlClass c : o.selection.classes) in.free_space = in.free_space && c == ControlClass::kNullForce;
  o.hybrid = hybrid_.step(in);
  Wrench h_ft = o.hybrid.h_o_ft_G;
  if (contacts_.count == 0) {
    // No object: the port to the virtual environment is closed; the free-space (null-force)
    // law may assist the foot, which is not the environment's energy.
    passivity_.reset();
  } else if (cfg_.passivity_on) {
    std::array<bool, 6> active{};
    for (int j = 0; j < 6; ++j) active[static_cast<std::size_t>(j)] = o.hybrid.Pi_eff(j, j) < 0.5;
    // The virtual object is at rest in the virtual world, which moves in the lab at the washout's
    // desired twist (the belt): the port's power is the force times the velocity relative to it.
    // Judged on the lab twist, a floor carrying the stance foot back at the belt speed looks like
    // an energy source, and the observer's damping holds the platform back against the belt.
    const Vec6 twist_obj = twist - twist_d_G * o.vem.motion_scale;
    h_ft = passivity_.impedance(h_ft, twist_obj, active, dt_s);
  }
  o.h_o_cm_G = wrench_ft_to_cm(h_ft, st.Q, cfg_.gains.r_cm_PF);
  return o;
}

}  // namespace cdli::haptics
