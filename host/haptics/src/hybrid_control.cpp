// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/hybrid_control.hpp"

#include <algorithm>
#include <cmath>

namespace cdli::haptics {

Wrench wrench_ft_to_cm(const Wrench& h_ft_G, const Mat3& Q, const Vec3& r_cm_PF) {
  Wrench h = h_ft_G;
  h.tail<3>() -= (Q * r_cm_PF).cross(h_ft_G.head<3>());
  return h;
}

void HybridController::reset() {
  started_ = false;
  pi_target_.setZero();
  pi_from_.setZero();
  pi_eff_.setZero();
  blend_t_ = 0.0;
  i_pos_.setZero();
  xfer_.setZero();
  xfer_imp_.setZero();
  i_wr_.setZero();
  last_u_.setZero();
  release_latch_ = 0.0;
}

HybridOutput HybridController::step(const HybridInput& in) {
  const Mat6 I6 = Mat6::Identity();
  const double dt = in.dt_s > 0.0 ? in.dt_s : 1e-3;
  auto adm = [&](const Mat6& Pi) {
    const Vec6 e = Pi * in.pose_err_G;
    const Vec6 de = Pi * in.twist_err_G;
    return Vec6(g_.kp_pos.cwiseProduct(e) + g_.kd_pos.cwiseProduct(de) + i_pos_ + xfer_ + g_.adm_h_p_scale * in.h_p_G -
                g_.adm_action_ff * in.h_a_G);
  };
  // Released: the foot's force is gone after the object reacted. The object's part latches (it
  // ramps in with the reaction, and holds once the platform has left the object's surface) until
  // the foot pushes again; both factors are continuous, so the output does not jump.
  const double foot_N = in.h_a_G.head<3>().norm();
  const double object_N = in.h_r_G.head<3>().norm();
  const double release_N = std::max(g_.release_N, 1e-9);
  if (g_.release_N <= 0.0 || foot_N >= release_N) {  // release_N = 0: no release handling
    release_latch_ = 0.0;
  } else {
    release_latch_ = std::max(release_latch_, std::clamp(object_N / release_N - 1.0, 0.0, 1.0));
  }
  const double released = release_latch_ * std::clamp(1.0 - foot_N / release_N, 0.0, 1.0);
  const double engaged = 1.0 - released;
  auto imp = [&](const Mat6& Pi) {
    const Vec6 e = (I6 - Pi) * (in.h_r_G + in.h_a_G);
    const Vec6 damp = released * g_.release_damping.cwiseProduct((I6 - Pi) * in.twist_err_G);
    const Vec6& kp = in.free_space ? g_.kp_free : g_.kp_wr;
    return Vec6(in.h_r_G + engaged * kp.cwiseProduct(e) + i_wr_ + damp + xfer_imp_);
  };
  if (!started_) {
    started_ = true;
    pi_target_ = pi_from_ = pi_eff_ = in.Pi_G;
    blend_t_ = g_.blend_s;
  }
  // A class switch changes entries of Pi by O(1); the platform's rotation moves Pi_G (a G_PF
  // selection seen in G_g) by about its angular step each cycle, which must neither restart the
  // blend nor count as a switch: the target follows it.
  const bool switched = (in.Pi_G - pi_target_).cwiseAbs().maxCoeff() > g_.switch_threshold;
  Mat6 into_adm = Mat6::Zero();
  Mat6 into_imp = Mat6::Zero();
  if (switched) {
    into_adm = in.Pi_G * (I6 - pi_eff_);
    into_imp = (I6 - in.Pi_G) * pi_eff_;
    // Directions entering admittance take it at once (the transfer term already keeps the output
    // continuous there): blending them would leave the impedance law rendering the rigid object's
    // stiffness h_r behind the loop delay for blend_s, the impact the switch is there to avoid.
    pi_from_ = g_.blend_into_admittance ? pi_eff_ : Mat6(pi_eff_ + 0.5 * (into_adm + into_adm.transpose()));
    pi_target_ = in.Pi_G;
    blend_t_ = 0.0;
  } else {
    pi_target_ = in.Pi_G;
  }
  HybridOutput out;
  if (blend_t_ < g_.blend_s) {
    blend_t_ += dt;
    const double s = std::min(1.0, blend_t_ / g_.blend_s);
    pi_eff_ = pi_from_ + s * (pi_target_ - pi_from_);
    out.blending = s < 1.0;
  } else {
    pi_eff_ = pi_target_;
  }
  const Mat6& Pi = pi_eff_;
  if (switched) {
    // Bumpless transfer: the law that takes over a direction starts from the output that
    // direction had, each law evaluated on the selection of this cycle (the blend's first step),
    // so that their mixture is the last output there.
    // Into admittance the difference goes to a transfer term that is released at a bounded rate
    // (not to the PID's integrator, which only unwinds at ki times the pose error): the output
    // reaches the admittance law within tens of ms, no step above xfer_rate * dt per cycle.
    xfer_ += into_adm * (last_u_ - adm(Pi));
    // The impedance law keeps these directions while Pi blends; it starts from the last output
    // too, for a contact that begins at the surface. One found deep (behind a late contact set)
    // is a reaction that must come through: the share falls from 1 at xfer_depth_full_m to 0 at
    // xfer_depth_none_m.
    const double share = std::clamp(
        (g_.xfer_depth_none_m - in.contact_depth_m) / std::max(g_.xfer_depth_none_m - g_.xfer_depth_full_m, 1e-9), 0.0,
        1.0);
    xfer_imp_ += share * (into_adm * (last_u_ - imp(Pi)));
    // Into impedance the PI's integrator takes over the last output.
    i_wr_ += into_imp * (last_u_ - imp(in.Pi_G));
    i_pos_ = i_pos_.cwiseMax(-g_.i_pos_max).cwiseMin(g_.i_pos_max);
    i_wr_ = i_wr_.cwiseMax(-g_.i_wr_max).cwiseMin(g_.i_wr_max);
  } else {
    // The transfer terms are released from the cycle after the switch on.
    for (int j = 0; j < 6; ++j) {
      const double r = (j < 3 ? g_.xfer_rate_N_s : g_.xfer_rate_Nm_s) * dt;
      xfer_(j) = std::clamp(0.0, xfer_(j) - r, xfer_(j) + r);
      xfer_imp_(j) = std::clamp(0.0, xfer_imp_(j) - r, xfer_imp_(j) + r);
    }
  }
  // Integrators, bounded, integrating only their own directions.
  i_pos_ += dt * g_.ki_pos.cwiseProduct(Pi * in.pose_err_G);
  i_wr_ += engaged * dt * g_.ki_wr.cwiseProduct((I6 - Pi) * (in.h_r_G + in.h_a_G));
  if (released > 0.0) i_wr_ *= std::exp(-released * dt / std::max(g_.release_tau_s, 1e-6));
  i_pos_ = i_pos_.cwiseMax(-g_.i_pos_max).cwiseMin(g_.i_pos_max);
  i_wr_ = i_wr_.cwiseMax(-g_.i_wr_max).cwiseMin(g_.i_wr_max);

  const Vec6 u = Pi * adm(Pi) + (I6 - Pi) * imp(Pi);
  last_u_ = u;
  Vec6 h = u + g_.k_h * in.h_a_G;
  const Vec6 clamped = h.cwiseMax(-g_.out_max).cwiseMin(g_.out_max);
  out.saturated = (clamped - h).cwiseAbs().maxCoeff() > 0.0;
  out.h_o_ft_G = clamped;
  out.h_o_cm_G = wrench_ft_to_cm(clamped, in.Q, g_.r_cm_PF);
  out.Pi_eff = Pi;
  out.released = released;
  return out;
}

}  // namespace cdli::haptics
