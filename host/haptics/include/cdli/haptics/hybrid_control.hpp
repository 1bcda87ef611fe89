// SPDX-License-Identifier: Apache-2.0
#pragma once
// The hybrid admittance / impedance / null-force law (5), per platform, in G_g with moments
// about the F/T origin:
//   T_cm^-J h_o = Pi (G_cp (P_d - P) + h_p) + (I - Pi)(G_ch (h_r + h_a) + h_r) + K_h h_a.
// Sign convention: h_a is the foot's action on the platform (the F/T reading), h_r the virtual
// object's reaction on the foot, h_o what the cables apply on the platform beyond the weight and
// inertia compensation. The seed writes h_r - h_a and -K_h h_a with h_a the platform's push on
// the foot, which is -h_a here: the law is the same. G_cp is a PID on the pose error, G_ch a PI
// on the wrench error, both with bounded integrators. A class switch (a change of Pi) does not
// make h_o jump: the incoming controller's integrators take over the last output in the
// switching directions (bumpless transfer, which also sets the initial conditions against
// bouncing, seed §3) and Pi itself is blended from the old to the new value over `blend_s`.
// Release (seed Table 1: impedance control is unstable when the user releases the device): when
// the foot's force falls under `release_N` while the object still reacts, the force loop has
// nothing to react against: m s^3 + (1 + kp) K s + ki K lacks its s^2 term, and the integrator
// winds up against a force no foot can supply. G_ch then fades out (P term scaled down, the
// integrators bled to zero with `release_tau_s`, both continuously in the force levels, so the
// output does not jump) and the impedance DOFs render h_r with a damping toward the desired
// twist (`release_damping`, about critical for the platform on a soft object): the object pushes
// the platform back to its surface and it comes to rest there instead of ringing or flying off.
// The release latches once an object has reacted (above 2 release_N) and holds until the foot
// pushes again, so it also holds the platform after it has left the surface. In free space
// without a preceding reaction nothing is faded: a swinging foot drives the null-force loop
// toward zero force, which a force threshold alone cannot tell from a released foot.
#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

struct HybridGains {
  // G_cp, admittance: N/m and N·m/rad; N·s/m and N·m·s/rad; 1/s on the P output.
  // Designed for the plate behind the loop's ~3 ms (host cycle, reel tension loop, status age):
  // 1.5 kg left by the inertia compensation, 0.025 kg m^2 in pitch; PD crossover about 150 rad/s,
  // phase margin ~40 deg (docs/control.md). The seed-era 4e4 N/m, 800 N s/m on 1.5 kg was a
  // 530 rad/s damper: it threw the plate off the floor at the first contact.
  Vec6 kp_pos{(Vec6() << 1.2e4, 1.2e4, 1.2e4, 400.0, 400.0, 400.0).finished()};
  Vec6 kd_pos{(Vec6() << 200.0, 200.0, 200.0, 5.0, 5.0, 5.0).finished()};
  Vec6 ki_pos{(Vec6() << 1.2e5, 1.2e5, 1.2e5, 8.0e3, 8.0e3, 8.0e3).finished()};
  Vec6 i_pos_max{(Vec6() << 600.0, 600.0, 1500.0, 150.0, 150.0, 150.0).finished()};  // N, N·m
  // G_ch, impedance: dimensionless proportional gain (below), integral gain 1/s.
  Vec6 ki_wr{(Vec6() << 20.0, 20.0, 20.0, 20.0, 20.0, 20.0).finished()};
  Vec6 i_wr_max{(Vec6() << 400.0, 400.0, 800.0, 80.0, 80.0, 80.0).finished()};  // N, N·m
  // The force loop's P gain: 1 in contact; in free space (every DOF null force: the swing) 2.5 on
  // the forces. The swing foot drags the plate's uncompensated 1.5 kg: the null-force loop
  // divides that mass by about 1 + kp, and the swing's 20-30 m/s^2 were felt as 30-33 N RMS with
  // kp 1 (the target is 20; 15-18 N with 2.5). In contact the loop closes through the object
  // too (docs/haptics.md).
  Vec6 kp_wr{(Vec6() << 1.0, 1.0, 1.0, 1.0, 1.0, 1.0).finished()};
  Vec6 kp_free{(Vec6() << 2.5, 2.5, 2.5, 1.0, 1.0, 1.0).finished()};
  // What holds the foot's load in the admittance directions. The seed puts the penetration wrench
  // h_p there: at rest it equals the foot's push, but it does so through a loop of the object's
  // stiffness (a rigid floor's 1e5 N/m, 500 N s/m on the plate's 1.5 kg is a 260 rad/s spring and
  // a 330 rad/s damper behind the reels' few ms: unstable, docs/control.md). The measured action
  // -h_a does the same without a loop: the position controller G_cp is left with the residual
  // only, so its gains are set by the plate's mass and the delay, not by the load.
  double adm_action_ff{1.0};         // share of -h_a fed forward in admittance directions
  double adm_h_p_scale{0.0};         // share of h_p in admittance directions (the seed: 1)
  double k_h{0.05};                  // anti-stick gain
  double blend_s{0.02};              // class-switch blend
  bool blend_into_admittance{true};  // false: directions entering admittance switch at once
  double switch_threshold{0.2};      // change of an entry of Pi_G that is a class switch
  double xfer_rate_N_s{1.0e4};       // release rate of the bumpless-transfer terms, forces
  double xfer_rate_Nm_s{2.0e3};      // and moments
  double xfer_depth_full_m{0.002};   // the impedance law's transfer: whole for a contact found
  double xfer_depth_none_m{0.005};   // at most this deep, none from this depth on
  double release_N{10.0};            // foot force under which the foot has let go (F/T noise 0.5 N)
  double release_tau_s{0.02};        // the wrench integrators bleed off with this once released
  Vec6 release_damping{(Vec6() << 250.0, 250.0, 250.0, 5.0, 5.0, 5.0).finished()};  // N·s/m, N·m·s/rad
  Vec6 out_max{(Vec6() << 3000.0, 3000.0, 3000.0, 400.0, 400.0, 400.0).finished()};
  // The platform's centre of mass in G_PF (REFERENCE-MACHINE: 0.04 m below the F/T origin).
  // Defined here until the mechanics issue exports the platform model.
  Vec3 r_cm_PF{0.0, 0.0, -0.04};
};

struct HybridInput {
  Mat6 Pi_G{Mat6::Zero()};         // (6), target value
  Vec6 pose_err_G{Vec6::Zero()};   // P_d - P: [dp; rotation vector]
  Vec6 twist_err_G{Vec6::Zero()};  // desired twist - measured twist
  Wrench h_p_G{Wrench::Zero()};
  Wrench h_r_G{Wrench::Zero()};
  Wrench h_a_G{Wrench::Zero()};
  Mat3 Q{Mat3::Identity()};     // G_PF -> G_g
  double dt_s{1e-3};            // the measured period
  bool free_space{false};       // every DOF null force: the swing's force loop (kp_free)
  double contact_depth_m{0.0};  // the contact set's deepest penetration (>= 0)
};

struct HybridOutput {
  Wrench h_o_ft_G{Wrench::Zero()};  // at the F/T origin
  Wrench h_o_cm_G{Wrench::Zero()};  // carried to the centre of mass (T_cm), what OTD uses
  Mat6 Pi_eff{Mat6::Zero()};
  bool blending{false};
  bool saturated{false};
  double released{0.0};  // 0: the foot pushes or free space; 1: released against a reacting object
};

// T_cm: the same wrench with its moment about the centre of mass instead of the F/T origin.
Wrench wrench_ft_to_cm(const Wrench& h_ft_G, const Mat3& Q, const Vec3& r_cm_PF);

class HybridController {
 public:
  explicit HybridController(const HybridGains& g = {}) : g_(g) {}
  HybridOutput step(const HybridInput& in);
  void reset();
  [[nodiscard]] const HybridGains& gains() const { return g_; }
  [[nodiscard]] const Vec6& integral_pos() const { return i_pos_; }
  [[nodiscard]] const Vec6& integral_wrench() const { return i_wr_; }

 private:
  HybridGains g_;
  bool started_{false};
  Mat6 pi_target_{Mat6::Zero()};
  Mat6 pi_from_{Mat6::Zero()};
  Mat6 pi_eff_{Mat6::Zero()};
  double blend_t_{0.0};
  Vec6 xfer_{Vec6::Zero()};
  Vec6 xfer_imp_{Vec6::Zero()};  // the impedance law's own, in directions blending into admittance
  Vec6 i_pos_{Vec6::Zero()};
  Vec6 i_wr_{Vec6::Zero()};
  Wrench last_u_{Wrench::Zero()};  // last output without the anti-stick term
  double release_latch_{0.0};      // 0..1: an object reacted since the foot last pushed
};

}  // namespace cdli::haptics
