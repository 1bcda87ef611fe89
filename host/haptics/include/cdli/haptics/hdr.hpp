// SPDX-License-Identifier: Apache-2.0
#pragma once
// Haptic display rendering (15)-(19): per contact G_r = G_I + G_f + G_M, the reaction h_r on
// the foot. G_I = A b'' + B b' + K b along the normal, on the penetration b measured against a
// proxy; G_f Coulomb friction from the FOP's action forces with mu_c; G_M the restitution term
// (the seed leaves it out): during the rebound (b' < 0) the spring returns only e^2 of its
// force, G_M = -(1 - e^2) K b n sigma(b'), so that an undamped contact gives back e^2 of the
// stored energy, i.e. an exit speed e times the entry speed; sigma ramps from 0 to 1 over
// `restitution_blend_m_s` of rebound speed so that h_r has no jump at the deepest point.
// The normal part never pulls.
#include "cdli/haptics/contact_geometry.hpp"
#include "cdli/haptics/fop.hpp"

namespace cdli::haptics {

struct Penetration {
  double depth_m{0.0};     // b >= 0 into the object
  double rate_m_s{0.0};    // b', > 0 going deeper
  double accel_m_s2{0.0};  // b''
  // The signed distance along the normal: b when in, minus the gap to the surface when the point
  // is still outside (a VEM's contact margin). Admittance closes that gap; nothing is rendered.
  double signed_m{0.0};
};
using Penetrations = std::array<Penetration, kMaxContacts>;

struct HdrConfig {
  double restitution_blend_m_s{0.02};
  // Rebound speeds below this are a held load's jitter, not a rebound: sigma starts above it. A
  // sole held on a soft mat moves by +-0.01-0.03 m/s of loop noise; with sigma from 0 m/s each
  // upward jiggle returned 1 % of the foam's force (e = 0.1) and each downward one all of it, so
  // the sole ratcheted down through the mat (docs/haptics.md).
  double restitution_deadzone_m_s{0.02};
  // A point at most this far outside the surface touches: the admittance holds the sole at the
  // surface within its tracking error, and a margin point further out is not touching. No
  // friction while no point of the set touches.
  double friction_gap_m{0.002};
  // While any point touches, the friction is rendered at every point of the set: the FOP spreads
  // the foot's tangential action over all of them, margin points included, and dropping the
  // margin points' shares rendered a fraction of the friction (2 of 6 for a sole landing on a
  // slope's top edge), so that the loaded sole slid sideways at up to 1 m/s.
  bool carry_margin_friction{true};
};

struct HdrResult {
  int count{0};
  std::array<Vec3, kMaxContacts> gamma_r_PF{};
  std::array<Vec3, kMaxContacts> gamma_I_PF{};
  std::array<Vec3, kMaxContacts> gamma_f_PF{};
  std::array<Vec3, kMaxContacts> gamma_M_PF{};
  std::array<bool, kMaxContacts> kinetic{};  // (18) held: the friction is mu_c |push|
  Wrench h_r_PF{Wrench::Zero()};             // (15): reaction on the foot, at the F/T origin
  Wrench h_p_PF{Wrench::Zero()};             // the penetration (impedance + restitution) part
};

HdrResult render(const Contacts& c, const Material& m, const FopResult& fop, const Penetrations& pen,
                 const HdrConfig& cfg = {});

// The proxy that measures b at 1 kHz between 100 Hz contact sets: the surface plane of each
// contact is fixed in G_g when a set arrives (the contact point moved out along n by its depth)
// and the depth follows the platform's motion until the next set. Static proxy: the planes are
// kept while the same object stays in contact (b grows as the foot sinks, whatever the VEM
// reports later); dynamic proxy: the planes are re-anchored at every set (the VEM's proxy).
enum class ProxyKind : std::uint8_t { kStatic, kDynamic };

class PenetrationProxy {
 public:
  explicit PenetrationProxy(ProxyKind kind = ProxyKind::kDynamic) : kind_(kind) {}
  // A new set arrived, with the platform pose (p_G of the F/T origin, Q: G_PF -> G_g) now.
  void on_set(const Contacts& c, std::uint32_t object_id, const Vec3& p_G, const Mat3& Q);
  // Every cycle: depth, rate and acceleration of each contact from the platform's motion
  // (twist at the F/T origin v_G, w_G; accelerations a_G, dw_G).
  Penetrations update(const Contacts& c, const Vec3& p_G, const Mat3& Q, const Vec3& v_G, const Vec3& w_G,
                      const Vec3& a_G, const Vec3& dw_G) const;
  void reset() { anchored_ = 0; }

 private:
  ProxyKind kind_;
  int anchored_{0};
  std::uint32_t object_{0};
  std::array<Vec3, kMaxContacts> surface_G_{};
  std::array<Vec3, kMaxContacts> n_G_{};
};

}  // namespace cdli::haptics
