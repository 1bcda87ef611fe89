// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/interference.hpp"

#include <cmath>

namespace cdli::mech {

double segment_distance2(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) noexcept {
  // Closest points of two segments (Ericson, Real-Time Collision Detection, 5.1.9).
  const Vec3 d1 = p1 - p0;
  const Vec3 d2 = q1 - q0;
  const Vec3 r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (a <= 1e-300 && e <= 1e-300) return r.squaredNorm();
  if (a <= 1e-300) {
    t = std::fmin(1.0, std::fmax(0.0, f / e));
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-300) {
      s = std::fmin(1.0, std::fmax(0.0, -c / a));
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;
      s = denom > 1e-18 * a * e ? std::fmin(1.0, std::fmax(0.0, (b * f - c * e) / denom)) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::fmin(1.0, std::fmax(0.0, -c / a));
      } else if (t > 1.0) {
        t = 1.0;
        s = std::fmin(1.0, std::fmax(0.0, (b - c) / a));
      }
    }
  }
  return (p0 + d1 * s - (q0 + d2 * t)).squaredNorm();
}

bool segment_hits_box(const Vec3& p0, const Vec3& p1, const Pose& pose, const Aabb& box_PF, double grow,
                      double skip_m) noexcept {
  // Slab test in the box frame.
  const Vec3 a = pose.Q.transpose() * (p0 - pose.p);
  const Vec3 b = pose.Q.transpose() * (p1 - pose.p);
  const Vec3 d = b - a;
  const double len = d.norm();
  double t0 = len > 0.0 ? skip_m / len : 0.0;
  double t1 = 1.0;
  if (t0 >= t1) return false;
  for (int i = 0; i < 3; ++i) {
    const double lo = box_PF.lo(i) - grow;
    const double hi = box_PF.hi(i) + grow;
    if (std::fabs(d(i)) < 1e-300) {
      if (a(i) < lo || a(i) > hi) return false;
      continue;
    }
    double ta = (lo - a(i)) / d(i);
    double tb = (hi - a(i)) / d(i);
    if (ta > tb) std::swap(ta, tb);
    t0 = std::fmax(t0, ta);
    t1 = std::fmin(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

Aabb world_aabb(const Pose& pose, const Aabb& box_PF) noexcept {
  const Vec3 c = pose.p + pose.Q * ((box_PF.lo + box_PF.hi) / 2);
  const Vec3 h = pose.Q.cwiseAbs() * ((box_PF.hi - box_PF.lo) / 2);
  return Aabb{c - h, c + h};
}

double aabb_gap(const Aabb& a, const Aabb& b) noexcept {
  const Vec3 sep = (a.lo - b.hi).cwiseMax(b.lo - a.hi);
  return sep.maxCoeff();
}

Leg leg_of(const WalkerModel& w, const PlatformModel& pm, const Pose& pose) noexcept {
  Leg leg;
  leg.radius_m = w.leg_radius_m;
  leg.ankle = pose.p + pose.Q * Vec3(0.0, 0.0, w.ankle_height_m);
  constexpr int kAlong = kLegSamples / 2;
  for (int i = 0; i < kAlong; ++i) {
    const double dx = w.hip_reach_x_m * (-1.0 + 2.0 * i / (kAlong - 1));
    for (int j = 0; j < 2; ++j) {
      const double hz = j == 0 ? w.hip_height_min_m : w.hip_height_m;
      leg.hip[2 * static_cast<std::size_t>(i) + static_cast<std::size_t>(j)] =
          Vec3(pose.p.x() + dx, pm.side * w.hip_half_width_m, pose.p.z() + hz);
    }
  }
  return leg;
}

namespace {

double cable_leg_distance(const Vec3& a, const Vec3& b, const Leg& leg) {
  double d2 = kInf;
  for (const Vec3& h : leg.hip) d2 = std::fmin(d2, segment_distance2(a, b, leg.ankle, h));
  return std::sqrt(d2) - leg.radius_m;
}

}  // namespace

OwnInterference own_interference(const Machine& m, const PlatformModel& pm, const Pose& pose,
                                 const Kinematics& k) noexcept {
  OwnInterference o;
  const double clr = m.cable_clearance_m;
  std::array<Vec3, kCables> start;
  for (int i = 0; i < kCables; ++i) start[static_cast<std::size_t>(i)] = pose.p + k.arm.col(i);
  for (int i = 0; i < kCables; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Vec3& a = start[ui];
    const Vec3& b = pm.anchor[ui];
    // The cable leaves its attachment: skip the first millimetre, then it must miss the body and,
    // with the clearance, the foot.
    if (segment_hits_box(a, b, pose, pm.body_PF, 0.0, 1e-3) || segment_hits_box(a, b, pose, pm.foot_PF, clr, 1e-3)) {
      o.cable_body = static_cast<std::uint8_t>(o.cable_body | (1U << ui));
    }
    for (int j = i + 1; j < kCables; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const double d = std::sqrt(segment_distance2(a, b, start[uj], pm.anchor[uj]));
      o.min_cable_cable_m = std::fmin(o.min_cable_cable_m, d);
      if (d < clr) o.cable_cable = static_cast<std::uint8_t>(o.cable_cable | (1U << ui) | (1U << uj));
    }
  }
  const Leg leg = leg_of(m.walker, pm, pose);
  for (int i = 0; i < kCables; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const double d = cable_leg_distance(start[ui], pm.anchor[ui], leg);
    o.min_cable_leg_m = std::fmin(o.min_cable_leg_m, d);
    if (d < clr) o.cable_leg = static_cast<std::uint8_t>(o.cable_leg | (1U << ui));
  }
  return o;
}

PairInterference pair_interference(const Machine& m, const Pose& left, const Kinematics& kl, const Pose& right,
                                   const Kinematics& kr) noexcept {
  PairInterference o;
  const PlatformModel& L = m.platform[0];
  const PlatformModel& R = m.platform[1];
  const double clr = m.cable_clearance_m;
  o.gap_m = aabb_gap(world_aabb(left, L.bounds_PF()), world_aabb(right, R.bounds_PF()));
  const Leg leg_l = leg_of(m.walker, L, left);
  const Leg leg_r = leg_of(m.walker, R, right);
  for (int i = 0; i < kCables; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const Vec3 la = left.p + kl.arm.col(i);
    const Vec3 ra = right.p + kr.arm.col(i);
    const std::uint8_t bit = static_cast<std::uint8_t>(1U << ui);
    if (segment_hits_box(la, L.anchor[ui], right, R.bounds_PF(), clr, 0.0)) o.left_flags |= bit;
    if (segment_hits_box(ra, R.anchor[ui], left, L.bounds_PF(), clr, 0.0)) o.right_flags |= bit;
    const double dl = cable_leg_distance(la, L.anchor[ui], leg_r);
    const double dr = cable_leg_distance(ra, R.anchor[ui], leg_l);
    o.min_cable_leg_m = std::fmin(o.min_cable_leg_m, std::fmin(dl, dr));
    if (dl < clr) o.left_flags |= bit;
    if (dr < clr) o.right_flags |= bit;
    for (int j = 0; j < kCables; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const double d = std::sqrt(segment_distance2(la, L.anchor[ui], right.p + kr.arm.col(j), R.anchor[uj]));
      o.min_cable_cable_m = std::fmin(o.min_cable_cable_m, d);
      if (d < clr) {
        o.left_flags |= bit;
        o.right_flags = static_cast<std::uint8_t>(o.right_flags | (1U << uj));
      }
    }
  }
  return o;
}

}  // namespace cdli::mech
