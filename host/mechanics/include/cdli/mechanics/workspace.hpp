// SPDX-License-Identifier: Apache-2.0
#pragma once
// Wrench-feasible workspace: the design wrench set (foot action, platform weight and inertia at
// gait accelerations) must be produced with tau in [tau_min, tau_max] at every pose.
//
// The margin at a pose is the smallest OTD margin (N) over the whole design set, computed
// exactly by the hyperplane-shifting description of the available-wrench zonotope: with 8
// cables in 6-D every facet normal n is orthogonal to 5 columns of W, found from the null space
// (the 3 remaining rows of N give r = W^T n as a cross product). For each facet pair the worst
// design wrench is found in closed form (the set is a Minkowski sum of a multilinear foot set,
// a box and a point), so no vertex is enumerated.
#include <cstdint>

#include "cdli/mechanics/kinematics.hpp"

namespace cdli::mech {

struct DesignLoad {
  double vertical_N{0.0};  // push down, max
  double lift_N{0.0};      // pull up, max
  double shear_N{0.0};     // +- x and y of G_PF
  double cop_x_m{0.0};
  double cop_y_m{0.0};
  double free_moment_Nm{0.0};
  Vec3 inertia_force_N{Vec3::Zero()};  // +- m a_max per global axis
  double ang_acc_rad_s2{0.0};
  double ang_vel_rad_s{0.0};
};

[[nodiscard]] DesignLoad design_load(const Machine& m, const PlatformModel& pm) noexcept;

// The foot's action on the platform (G_PF, about the F/T origin, sole at z = 0 of G_PF).
[[nodiscard]] Wrench foot_wrench_PF(double fx, double fy, double push_down, double cop_x, double cop_y,
                                    double free_moment) noexcept;

struct CapacityMargin {
  double margin_N{0.0};  // >= 0: the whole design set is feasible with tau in the bounds
  int facets{0};         // facet pairs used (56 for W in general position)
  bool singular{false};
};

[[nodiscard]] CapacityMargin design_margin(const Machine& m, const PlatformModel& pm, const Pose& pose,
                                           const Kinematics& k, const DesignLoad& load) noexcept;

// The same with the cables of `flagged` (bit i: cable i) held at tau_min, as the OTD does with a
// cable that interferes (seed (3): tau_max = tau_min): the available set is the zonotope of the
// free cables shifted by the flagged ones at tau_min, its facets orthogonal to 5 free columns
// (generalised cross products). The margin counts the free cables only; with fewer than 6 free
// cables the set is flat and the result `singular`. flagged = 0 gives design_margin's value.
[[nodiscard]] CapacityMargin design_margin_flagged(const Machine& m, const PlatformModel& pm, const Pose& pose,
                                                   const Kinematics& k, const DesignLoad& load,
                                                   std::uint8_t flagged) noexcept;

}  // namespace cdli::mech
