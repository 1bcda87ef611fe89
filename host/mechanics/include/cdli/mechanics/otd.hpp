// SPDX-License-Identifier: Apache-2.0
#pragma once
// Optimal tension distribution, seed (3)-(4): minimize 1/2 tau^T G tau subject to W tau = h and
// tau_min <= tau <= tau_max, for 8 cables and 6 DOF, exactly and in bounded time.
//
// Method (Gouttefarde et al., T-RO 2015): with G = S^2, sigma = S tau, every solution of
// W S^-1 sigma = h is sigma = sigma_p + N lambda, sigma_p the minimum-norm solution and N an
// orthonormal basis of the 2-D null space (from a pivoted elimination of (W S^-1)^T). The cost is
// |sigma_p|^2 + |lambda|^2, so the optimum is the point of the polygon {lambda : bounds} closest
// to the origin, found by a dual active-set method in 2-D (Goldfarb-Idnani: each step solves the
// active lines plus the most violated one exactly, at most 2 lines active). An empty polygon
// (an empty subproblem) proves that no feasible tau exists. A cable with tau_min == tau_max
// (flagged as interfering) is an equality: the polygon becomes a segment or a point.
//
// Margin: the largest eps such that some tau in [tau_min + eps, tau_max - eps] solves W tau = h
// (equality cables excluded), in N, negative when infeasible: a 3-variable LP (lambda, eps)
// solved by a bounded active-set method.
//
// Infeasible policy (docs/mechanics.md): with scale_from_ref set, the wrench is scaled toward a
// reference wrench known to be feasible (the platform's weight compensation): the largest
// s in [0, 1] with h_ref + s (h - h_ref) feasible, exactly (another 3-variable LP), status
// Scaled. Without it, status Infeasible and tau is tau_min, not a solution: the caller flags the
// safety manager and must not send it. A clipped tau is never returned.
#include <cstdint>

#include "cdli/mechanics/types.hpp"

namespace cdli::mech {

enum class OtdStatus : std::uint8_t { Ok, Scaled, Infeasible, BadInput };

[[nodiscard]] const char* to_string(OtdStatus s) noexcept;

struct OtdProblem {
  WrenchMatrix W{WrenchMatrix::Zero()};
  Wrench h{Wrench::Zero()};
  Tensions tau_min{Tensions::Zero()};
  Tensions tau_max{Tensions::Zero()};
  Tensions g{Tensions::Ones()};  // diagonal of G, > 0
  bool scale_from_ref{false};
  Wrench h_ref{Wrench::Zero()};
  // Diagnostics for tools (cdli-otd): also count the feasible polygon's vertices by clipping.
  // Off on the 1 kHz path, where it would cost a third of the solve.
  bool count_polygon_vertices{false};
};

struct OtdResult {
  Tensions tau{Tensions::Zero()};
  OtdStatus status{OtdStatus::BadInput};
  double margin_N{0.0};  // for the requested h
  double scale{1.0};     // h_used = h_ref + scale (h - h_ref) when Scaled
  Wrench h_used{Wrench::Zero()};
  int polygon_vertices{-1};  // of the feasible null-space polygon (0 when empty), -1 unless counted
  int lp_iterations{0};
  bool margin_exact{true};  // false only if the LP hit its iteration bound
};

[[nodiscard]] OtdResult solve_otd(const OtdProblem& prob) noexcept;

// Feasibility test used for tolerance decisions: constraint slack >= -feas_tol(prob).
[[nodiscard]] double otd_feasibility_tol(const OtdProblem& prob) noexcept;

}  // namespace cdli::mech
