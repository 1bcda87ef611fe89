// SPDX-License-Identifier: Apache-2.0
#pragma once
// Replays a converted gait through selection, FOP and HDR on a rigid floor under the four
// bottom corners of the foot box (the seed's §5.3 set-up). The floor is taken in static
// equilibrium: each corner's penetration is its normal force over the floor stiffness, so
// that G_I carries the FOP's normal force and h_r shows what the walker would feel.
#include <vector>

#include "cdli/haptics/contact_set.hpp"
#include "cdli/haptics/fop.hpp"
#include "cdli/haptics/gait.hpp"
#include "cdli/haptics/hdr.hpp"

namespace cdli::haptics::gait {

struct ReplayConfig {
  Material floor{};
  double half_length_m{0.13};  // the 0.26 m x 0.10 m foot box of REFERENCE-MACHINE
  double half_width_m{0.05};
};

struct ReplaySample {
  double t_s{0.0};
  bool stance{false};
  Wrench h_a_PF{Wrench::Zero()};
  Wrench h_r_PF{Wrench::Zero()};
  FopStatus status{FopStatus::kNoContact};
  std::array<Vec3, 4> gamma_a{};
  std::array<Vec3, 4> gamma_r{};
  std::array<Vec3, 4> gamma_f{};
  std::array<double, 4> cone_cos{};
  std::array<bool, 4> slip{};
  double residual{0.0};      // |Pi_o (h_a - R G_a)|
  double normal_sum_N{0.0};  // sum of the contacts' normal forces
  double vertical_N{0.0};    // the file's vertical force, scaled
};

ContactSet replay_contacts(const ReplayConfig& cfg);
std::vector<ReplaySample> replay(const Gait& g, const ReplayConfig& cfg);

}  // namespace cdli::haptics::gait
