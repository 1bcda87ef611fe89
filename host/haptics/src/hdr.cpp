// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/hdr.hpp"

#include <algorithm>

namespace cdli::haptics {

HdrResult render(const Contacts& c, const Material& m, const FopResult& fop, const Penetrations& pen,
                 const HdrConfig& cfg) {
  HdrResult r;
  r.count = c.count;
  const double e2 = m.restitution * m.restitution;
  // The material's stiffness, damping and inertia are the object's, not each point's: the
  // penetrating points share them, so that a flat sole on 4 or on 8 points renders the configured
  // stiffness (the soft-mat figure), and a first contact does not render n times the impact.
  int n_pen = 0;
  for (int i = 0; i < c.count; ++i) n_pen += pen[static_cast<std::size_t>(i)].depth_m > 0.0 ? 1 : 0;
  const double share = n_pen > 0 ? 1.0 / static_cast<double>(n_pen) : 1.0;
  int n_touch = 0;
  for (int i = 0; i < c.count; ++i) n_touch += pen[static_cast<std::size_t>(i)].signed_m >= -cfg.friction_gap_m ? 1 : 0;
  const bool any_touch = cfg.carry_margin_friction && n_touch > 0;
  for (int i = 0; i < c.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const ContactPoint& p = c.points[k];
    const Vec3& n = p.n_PF;
    const Penetration& b = pen[k];
    Vec3 gI = Vec3::Zero();
    Vec3 gM = Vec3::Zero();
    if (b.depth_m > 0.0) {
      // (17) along the normal; the normal part is clamped below so that it never pulls.
      double fI = share * (m.inertia_kg * b.accel_m_s2 + m.damping_N_s_m * b.rate_m_s + m.stiffness_N_m * b.depth_m);
      const double sigma =
          std::clamp((-b.rate_m_s - cfg.restitution_deadzone_m_s) / cfg.restitution_blend_m_s, 0.0, 1.0);
      double fM = -(1.0 - e2) * share * m.stiffness_N_m * b.depth_m * sigma;
      if (fI + fM < 0.0) {
        // Never pull: the normal force stops at zero (the restitution term takes what is left).
        if (fI < 0.0) fI = 0.0;
        fM = -fI;
      }
      gI = n * fI;
      gM = n * fM;
    }
    // (18), (19) with the sign of an outward normal: push = -n^T G_a >= 0 when the foot pushes.
    const Vec3& Ga = fop.gamma_a_PF[k];
    const double push = std::max(0.0, -n.dot(Ga));
    const Vec3 ta = Ga - n * n.dot(Ga);  // (I - n n^T) G_a
    Vec3 gf = Vec3::Zero();
    const double tnorm = ta.norm();
    if (b.signed_m < -cfg.friction_gap_m && !any_touch) {
      // Not touching yet (a margin point): no friction.
    } else if (tnorm >= m.mu_c * push && tnorm > 0.0) {
      // Kinetic: mu_c |push| against the foot's tangential action (the direction it slides).
      gf = -(m.mu_c * push / tnorm) * ta;
      r.kinetic[k] = true;
    } else {
      gf = -ta;
    }
    r.gamma_I_PF[k] = gI;
    r.gamma_f_PF[k] = gf;
    r.gamma_M_PF[k] = gM;
    r.gamma_r_PF[k] = gI + gf + gM;
    r.h_r_PF.head<3>() += r.gamma_r_PF[k];
    r.h_r_PF.tail<3>() += p.q_PF.cross(r.gamma_r_PF[k]);
    const Vec3 gp = gI + gM;
    r.h_p_PF.head<3>() += gp;
    r.h_p_PF.tail<3>() += p.q_PF.cross(gp);
  }
  return r;
}

void PenetrationProxy::on_set(const Contacts& c, std::uint32_t object_id, const Vec3& p_G, const Mat3& Q) {
  if (kind_ == ProxyKind::kStatic && anchored_ > 0 && c.count == anchored_ && object_id == object_) return;
  anchored_ = c.count;
  object_ = object_id;
  for (int i = 0; i < c.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const ContactPoint& cp = c.points[k];
    n_G_[k] = Q * cp.n_PF;
    surface_G_[k] = p_G + Q * cp.q_PF + n_G_[k] * cp.penetration_m;
  }
}

Penetrations PenetrationProxy::update(const Contacts& c, const Vec3& p_G, const Mat3& Q, const Vec3& v_G,
                                      const Vec3& w_G, const Vec3& a_G, const Vec3& dw_G) const {
  Penetrations out{};
  const int n = std::min(c.count, anchored_);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 r = Q * c.points[k].q_PF;
    const Vec3 x = p_G + r;
    const Vec3 v = v_G + w_G.cross(r);
    const Vec3 a = a_G + dw_G.cross(r) + w_G.cross(w_G.cross(r));
    const Vec3& nG = n_G_[k];
    out[k].signed_m = nG.dot(surface_G_[k] - x);
    out[k].depth_m = std::max(0.0, out[k].signed_m);
    out[k].rate_m_s = out[k].depth_m > 0.0 ? -nG.dot(v) : 0.0;
    out[k].accel_m_s2 = out[k].depth_m > 0.0 ? -nG.dot(a) : 0.0;
  }
  return out;
}

}  // namespace cdli::haptics
