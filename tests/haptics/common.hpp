// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared fixtures of the haptics tests: the four corners of the sole, materials, contact sets.
#include "cdli/haptics/contact_geometry.hpp"
#include "cdli/haptics/contact_set.hpp"

namespace cdli::haptics::testing {

inline Material rigid_floor() {
  Material m;
  m.id = 1;
  m.kind = MaterialKind::kRigid;
  m.stiffness_N_m = 1.0e5;
  m.damping_N_s_m = 300.0;
  m.inertia_kg = 0.0;
  m.mu_s = 0.6;
  m.mu_c = 0.5;
  m.restitution = 0.3;
  return m;
}

inline Material soft_mat() {
  Material m = rigid_floor();
  m.id = 2;
  m.kind = MaterialKind::kSoft;
  m.stiffness_N_m = 5.0e3;
  m.damping_N_s_m = 50.0;
  return m;
}

// The four bottom vertices of the 0.26 m x 0.10 m foot box, on a floor with normal +z_PF.
inline ContactSet sole_set(const Material& m, double depth_m = 0.0, int count = 4) {
  ContactSet s;
  s.material = m;
  s.object_id = 7;
  s.count = count;
  const double xs[4] = {0.13, 0.13, -0.13, -0.13};
  const double ys[4] = {0.05, -0.05, -0.05, 0.05};
  for (int i = 0; i < count && i < 4; ++i) {
    auto& p = s.points[static_cast<std::size_t>(i)];
    p.q_PF = Vec3(xs[i], ys[i], 0.0);
    p.n_PF = Vec3::UnitZ();
    p.t_PF = Vec3::UnitX();
    p.penetration_m = depth_m;
  }
  return s;
}

inline Contacts to_contacts(const ContactSet& s) {
  return merge_contacts(s, 0.010);
}

}  // namespace cdli::haptics::testing
