// SPDX-License-Identifier: Apache-2.0
#pragma once
// One foot's haptic cycle at 1 kHz, composed in the order of ARCHITECTURE.md step 3-6: the
// newest contact set (or the frozen one when the VEM is silent), merge and selection, FOP,
// proxy penetrations and HDR, the pose error of the admittance DOFs, the hybrid law, the
// passivity controller on the impedance DOFs. No allocation, bounded, errors as values.
#include "cdli/haptics/contact_geometry.hpp"
#include "cdli/haptics/contact_set.hpp"
#include "cdli/haptics/fop.hpp"
#include "cdli/haptics/hdr.hpp"
#include "cdli/haptics/hybrid_control.hpp"
#include "cdli/haptics/passivity.hpp"
#include "cdli/haptics/vem_watchdog.hpp"

namespace cdli::haptics {

// Static friction on the sole (the stick proxy): while the foot pushes on an object, the
// friction DOFs (impedance, seed §4) hold an anchor pose that moves with the washout's desired
// twist; the spring-damper toward it is part of the object's reaction h_r, bounded by the
// friction cone (mu_s times the push; about the normal mu_s push r_torsion_m). Beyond the cone the
// anchor is dragged along so that the spring stays on the cone: the sole slides with kinetic
// friction. Without it, Coulomb friction (18) only cancels the foot's own tangential push: the
// plate under a standing foot has no tangential stiffness and drifts with every cable-wrench
// error. Gains: the impedance law renders (1 + kp_wr) times them, on the plate's 1.5 kg.
struct StickConfig {
  bool on{true};
  Vec6 kp{(Vec6() << 4.0e3, 4.0e3, 4.0e3, 40.0, 40.0, 40.0).finished()};  // N/m, N m/rad
  Vec6 kd{(Vec6() << 80.0, 80.0, 80.0, 0.8, 0.8, 0.8).finished()};        // N s/m, N m s/rad
  double r_torsion_m{0.06};
};

struct FootCycleConfig {
  StickConfig stick{};
  GeometryConfig geometry{};
  FopConfig fop{};
  HdrConfig hdr{};
  HybridGains gains{};
  // The damper is applied for one period on a plate behind the loop's ~3 ms, so its cap is the
  // plate's: a damping b changes the velocity by b dT / m in a period and reverses it beyond
  // b dT / m = 1 (m 1.5 kg left by the inertia compensation, 0.010-0.028 kg m^2 in rotation).
  // With the generic 2000 in pitch (89 times the limit) the observer's bursts threw a lifted
  // sole +55, +12, -22, +15 N m in successive cycles (a 390 N cable step). 500 N s/m and
  // 10 N m s/rad: b dT / m = 0.33 and 0.36-1.0.
  PassivityConfig passivity{500.0, 10.0, 0.05, 1e-6, 1e-2};
  VemWatchdogConfig watchdog{};
  ProxyKind proxy{ProxyKind::kDynamic};
  bool passivity_on{true};
  // The admittance's pose correction: where the sole comes to rest under the foot's load
  // (contact_rest_correction_PF, its spring the admittance's kp_pos); false: the least squares
  // of every point's signed depth (penetration_correction_PF), which at a slope's foot or top
  // flips its target by ~0.09 rad between one contact set and the next (docs/haptics.md).
  bool rest_correction{true};
  int rest_max_iterations{24};
};

struct PlatformState {
  Vec3 p_G{Vec3::Zero()};    // F/T origin
  Mat3 Q{Mat3::Identity()};  // G_PF -> G_g
  Vec3 v_G{Vec3::Zero()};
  Vec3 w_G{Vec3::Zero()};
  Vec3 a_G{Vec3::Zero()};
  Vec3 dw_G{Vec3::Zero()};
  Wrench h_a_PF{Wrench::Zero()};  // F/T reading: the foot's action on the platform
};

struct FootCycleOutput {
  Selection selection{};
  FopResult fop{};
  HdrResult hdr{};
  HybridOutput hybrid{};
  VemDecision vem{};
  Vec6 pose_err_G{Vec6::Zero()};
  Wrench h_stick_G{Wrench::Zero()};  // the stick proxy's part of h_r (G_g, at the F/T origin)
  bool sliding{false};               // the stick proxy is on its cone (the anchor is dragged)
  Wrench h_o_cm_G{Wrench::Zero()};   // what goes to compensation and OTD
};

// The small displacement [dp; dtheta] (G_PF) that brings every contact to zero penetration in
// the least-squares, least-norm sense: row i of J is [n_i^T, (q_i x n_i)^T], J delta = b.
Vec6 penetration_correction_PF(const Contacts& c, const Penetrations& pen);

// Where a rigid sole comes to rest under the foot's load: the displacement [dp; dtheta] (G_PF)
// that maximizes the load's work w^T delta less a servo spring 1/2 delta^T K delta, with no
// contact penetrating afterwards (row_i delta >= signed_i). w is the foot's normal force along the
// contacts' mean normal and its tilting moment (its tangential force and free moment are held
// by friction, not by the ground's shape). Unlike the least squares above it never pulls a point
// whose gap the sole cannot close, so a sole across a kink (a slope's foot or top) rests on the
// two faces its load presses it onto instead of a compromise that changes with every contact set.
// The dual (a force >= 0 per contact) is solved exactly by an active-set method of at most
// `max_iterations` steps: bounded time, no allocation. k_diag: N/m and N m/rad, > 0.
Vec6 contact_rest_correction_PF(const Contacts& c, const Penetrations& pen, const Wrench& h_a_PF, const Vec6& k_diag,
                                int max_iterations);

class FootHaptics {
 public:
  explicit FootHaptics(std::uint8_t foot, const FootCycleConfig& cfg = {});
  // new_set: the set the inbox handed over this cycle, or nullptr. now_s and the sets' stamp_ns
  // are on one monotonic clock: a set is anchored at the platform pose of its stamp (up to
  // kPoseHistory ms back), so the VEM's latency does not shift the proxy planes. twist_d_G: the desired twist
  // (washout) of the admittance DOFs.
  const FootCycleOutput& step(double now_s, const ContactSet* new_set, const PlatformState& st, const Vec6& twist_d_G,
                              double dt_s);
  [[nodiscard]] const FootCycleOutput& output() const { return out_; }
  [[nodiscard]] const Contacts& contacts() const { return contacts_; }
  [[nodiscard]] const VemWatchdog& watchdog() const { return wd_; }
  VemWatchdog& watchdog() { return wd_; }

 private:
  std::uint8_t foot_;
  FootCycleConfig cfg_;
  ContactGeometry geometry_;
  Fop fop_;
  PenetrationProxy proxy_;
  HybridController hybrid_;
  Passivity6 passivity_;
  VemWatchdog wd_;
  ContactSet set_{};
  Contacts contacts_{};
  bool holding_{false};
  bool sticking_{false};
  Vec3 stick_p_G_{Vec3::Zero()};
  Mat3 stick_Q_{Mat3::Identity()};
  Vec3 hold_p_G_{Vec3::Zero()};
  Mat3 hold_Q_{Mat3::Identity()};
  FootCycleOutput out_{};
  static constexpr int kPoseHistory = 128;
  struct PoseAt {
    double t_s{-1.0};
    Vec3 p_G{Vec3::Zero()};
    Mat3 Q{Mat3::Identity()};
  };
  std::array<PoseAt, kPoseHistory> poses_{};
  int pose_head_{0};
};

}  // namespace cdli::haptics
