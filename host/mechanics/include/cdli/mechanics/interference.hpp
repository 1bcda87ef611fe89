// SPDX-License-Identifier: Apache-2.0
#pragma once
// Cable interference: cable-cable, cable-platform, cable-leg (the walker's legs as capsules from
// the ankle to the hip) and left-right. Allocation-free; the per-cycle entry point returns the
// cables to flag for the OTD (tau_max = tau_min).
#include <cstdint>

#include "cdli/mechanics/kinematics.hpp"

namespace cdli::mech {

// Squared distance between segments [p0, p1] and [q0, q1].
[[nodiscard]] double segment_distance2(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) noexcept;

// Does segment [p0, p1] enter the box (in its own frame: pose, box_PF grown by `grow` on every
// side) beyond the first `skip_m` metres from p0? skip_m lets a cable leave its own attachment.
[[nodiscard]] bool segment_hits_box(const Vec3& p0, const Vec3& p1, const Pose& pose, const Aabb& box_PF, double grow,
                                    double skip_m) noexcept;

// Axis-aligned bounds in G_g of a box carried by a pose.
[[nodiscard]] Aabb world_aabb(const Pose& pose, const Aabb& box_PF) noexcept;
// Gap between two axis-aligned boxes: > 0 apart (largest separating axis), <= 0 overlapping.
[[nodiscard]] double aabb_gap(const Aabb& a, const Aabb& b) noexcept;

// The leg of the foot on `pm` at `pose`: from the ankle to the hip. The hip is anywhere within
// hip_reach_x_m of the foot along x, between hip_height_min_m and hip_height_m above it, at
// y = side * hip_half_width_m; the leg is sampled as kLegSamples capsule axes over that range.
inline constexpr int kLegSamples = 10;
struct Leg {
  Vec3 ankle{Vec3::Zero()};
  std::array<Vec3, kLegSamples> hip;
  double radius_m{0.0};
};
[[nodiscard]] Leg leg_of(const WalkerModel& w, const PlatformModel& pm, const Pose& pose) noexcept;

struct OwnInterference {
  double min_cable_cable_m{1e9};
  double min_cable_leg_m{1e9};  // surface of the leg capsule to the cable
  std::uint8_t cable_body{0};   // cables that enter their own platform or foot (+ clearance)
  std::uint8_t cable_cable{0};  // cables closer than the clearance to another of the same platform
  std::uint8_t cable_leg{0};    // cables closer than the clearance to the own leg
  [[nodiscard]] bool any() const { return (cable_body | cable_cable | cable_leg) != 0; }
};

[[nodiscard]] OwnInterference own_interference(const Machine& m, const PlatformModel& pm, const Pose& pose,
                                               const Kinematics& k) noexcept;

struct PairInterference {
  double gap_m{0.0};              // between the two bounding boxes
  double min_cable_cable_m{1e9};  // left cable to right cable
  double min_cable_leg_m{1e9};    // a cable to the other foot's leg
  std::uint8_t left_flags{0};     // left cables that touch the right platform, cables or leg
  std::uint8_t right_flags{0};
  [[nodiscard]] bool any() const { return (left_flags | right_flags) != 0; }
};

// Per cycle: which cables of each platform interfere with the other platform (its body, its
// cables, its walker's leg). Flagged cables go to the OTD with tau_max = tau_min.
[[nodiscard]] PairInterference pair_interference(const Machine& m, const Pose& left, const Kinematics& kl,
                                                 const Pose& right, const Kinematics& kr) noexcept;

}  // namespace cdli::mech
