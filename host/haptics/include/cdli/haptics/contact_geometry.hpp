// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <limits>
// Seed §4: merge the contact points, pick the case (0, 1, 2, >= 3 points), build Q_c (12)-(14),
// S_c, S_o, and from them Pi (6)-(8) and Pi_o (9); apply the push-direction rule that decides
// admittance, impedance or null-force control per DOF of the contact frame.
#include "cdli/haptics/contact_set.hpp"
#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

// Contact points after merging; what every later stage works on.
struct Contacts {
  int count{0};
  std::array<ContactPoint, kMaxContacts> points{};
};

// Greedy merge: a point within `merge_distance_m` of a cluster's running mean joins it (mean
// position, mean normal renormalised, deepest penetration). Bounded: O(count^2), count <= 8.
Contacts merge_contacts(const ContactSet& set, double merge_distance_m = 0.010);

struct GeometryConfig {
  double merge_distance_m{0.010};
  // Push-direction rule with hysteresis: the foot pushes on the object when its normal force
  // exceeds enter, and stops pushing when it falls under exit (so the class does not chatter).
  double push_enter_N{10.0};
  double push_exit_N{4.0};
  // An impact counts as a push too: a sole point within approach_gap_m of the surface (or in it)
  // moving into the object faster than approach_enter_m_s. Otherwise a landing foot, which its
  // leg decelerates (it pulls), meets the floor under impedance control and a rigid floor's
  // stiffness behind the loop delay throws it back up before its weight arrives.
  double approach_gap_m{0.0};
  double approach_enter_m_s{0.05};
  // A foot pushes on an object only while it touches it: the VEM sends points up to its margin
  // ahead of the touch, and a foot pushing in the air above them must fall onto the object under
  // null-force control, not be held there in admittance. The push starts with a point at most
  // approach_gap_m from the surface and ends once every point is more than release_gap_m from
  // it (the hysteresis keeps a foot resting on a rigid floor from chattering).
  double release_gap_m{0.01};
  // The mean normal counts as the sole normal z_PF (the seed's cases 2 and 3) within this.
  double sole_normal_tol{1e-6};
};

struct Selection {
  int contact_case{0};  // 0, 1, 2, or 3 for three and more
  bool pushing{false};
  Vec3 n_mean_PF{Vec3::UnitZ()};
  Mat3 Qc{Mat3::Identity()};   // G_c -> G_PF (columns: the contact axes in G_PF)
  Vec6 Sc_diag{Vec6::Zero()};  // 1: admittance on that G_c DOF
  Vec6 So_diag{Vec6::Zero()};  // 1: the FOP constrains that G_c DOF
  Mat6 Pi_PF{Mat6::Zero()};    // Qg Sc Qg^T
  Mat6 Pio_PF{Mat6::Zero()};   // Qg So Qg^T
  Mat6 Pi_G{Mat6::Zero()};     // (6): Qo Qg Sc Qg^T Qo^T
  Mat6 Pio_G{Mat6::Zero()};    // (9)
  ClassVector classes{};       // per G_c DOF
};

// Selection matrices for one case, without the push rule (what §4.1-4.3 prescribe when the
// foot pushes on a rigid object).
void case_matrices(const Contacts& c, const GeometryConfig& cfg, Selection& out);

// Keeps the push-rule hysteresis state of one foot.
class ContactGeometry {
 public:
  explicit ContactGeometry(GeometryConfig cfg = {}) : cfg_(cfg) {}
  // h_a_PF: the foot's action on the platform at the F/T origin; Q: G_PF -> G_g; approaching:
  // the sole is landing on the object (see GeometryConfig::approach_gap_m), so it pushes;
  // max_signed_pen_m: the deepest point's signed penetration (negative: the gap to the surface;
  // +inf when unknown: touching).
  Selection select(const Contacts& c, const Material& m, const Wrench& h_a_PF, const Mat3& Q, bool approaching = false,
                   double max_signed_pen_m = std::numeric_limits<double>::infinity());
  void reset() { pushing_ = false; }
  [[nodiscard]] const GeometryConfig& config() const { return cfg_; }

 private:
  GeometryConfig cfg_;
  bool pushing_{false};
};

}  // namespace cdli::haptics
