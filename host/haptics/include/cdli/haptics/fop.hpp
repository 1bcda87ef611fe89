// SPDX-License-Identifier: Apache-2.0
#pragma once
// The force optimisation problem (20)-(23): distribute the action wrench h_a over the contact
// points,
//   minimise 1/2 sum h_i |G_i|^2  subject to  Pi_o h_a = Pi_o R G,  G_i in the cone of angle
//   alpha_i about -n_i, tan(alpha_i) = mu_s,
// on the exact (second-order) cones. Method: the problem is the projection of 0 onto an affine
// set intersected with cones, so G = Proj_K(R^T Pi_o y) for the multiplier y in R^6 that solves
// the 6-D dual; the dual is solved by a semismooth Newton method with an Armijo line search,
// warm-started from the last cycle. If no sticking solution exists (the dual diverges), the
// slipping formulation replaces each cone by its half-space (push, never pull; tangential force
// free; the contacts outside their cone are flagged as slipping). If even that has no solution
// (a pull, or the centre of pressure outside the support), an elastic version gives the pushing
// forces closest to equilibrium and the result says Unbalanced. Bounded iterations, no allocation.
#include "cdli/haptics/contact_geometry.hpp"
#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

enum class FopStatus : std::uint8_t {
  kNoContact = 0,  // no contact or the foot does not push: G = 0
  kSingle,         // one contact, (10)-(11)
  kStick,          // every force inside its friction cone
  kSlip,           // equilibrium only with some forces outside their cone (flagged)
  kUnbalanced,     // no pushing forces balance Pi_o h_a; the closest ones, residual > 0
  kBadInput,       // a non-finite wrench, point, normal or friction coefficient: G = 0
};
const char* to_string(FopStatus s);

struct FopConfig {
  int max_newton{40};
  int max_line_search{30};
  double tol_rel{1e-10};                                             // |Pi_o (R G - h_a)| <= tol_rel (1 + |Pi_o h_a|)
  double elastic_weight{1e6};                                        // stage 3: weight of the residual against |G|^2
  std::array<double, kMaxContacts> weights{1, 1, 1, 1, 1, 1, 1, 1};  // h_i of H = diag(h_i)
};

struct FopResult {
  FopStatus status{FopStatus::kNoContact};
  int count{0};
  std::array<Vec3, kMaxContacts> gamma_a_PF{};  // the foot's action at each contact
  std::array<bool, kMaxContacts> slip{};        // outside the static cone
  std::array<double, kMaxContacts> cone_cos{};  // -n^T G / |G| (1 for G = 0), vs cos(alpha)
  double residual{0.0};                         // |Pi_o (h_a - R G)|
  int iterations{0};                            // Newton iterations, all stages
};

// The equilibrium residual Pi_o (h_a - R G) in G_PF, for tests and checks.
Wrench fop_residual(const Contacts& c, const Selection& s, const Wrench& h_a_PF, const FopResult& r);

class Fop {
 public:
  explicit Fop(FopConfig cfg = {}) : cfg_(cfg) {}
  FopResult solve(const Contacts& c, const Selection& s, double mu_s, const Wrench& h_a_PF);
  void reset() { warm_valid_ = false; }
  [[nodiscard]] const FopConfig& config() const { return cfg_; }

 private:
  enum class Cone : std::uint8_t { kLorentz, kHalfSpace };
  struct Problem;
  bool newton(const Problem& p, Cone cone, double inv_weight, Vec6& y, int& iters) const;

  FopConfig cfg_;
  bool warm_valid_{false};
  int warm_count_{-1};
  int warm_case_{-1};
  Vec6 warm_y_{Vec6::Zero()};
};

// (10)-(11), the single-contact case: the force along the lever arm q plus the least-norm force
// that carries the moment's part normal to q (skew(q)^+ m, the pseudo-inverse the seed writes
// skew(q)^-T), or zero when the foot does not push on the object.
Vec3 single_contact_force(const ContactPoint& p, const Wrench& h_a_PF);

}  // namespace cdli::haptics
