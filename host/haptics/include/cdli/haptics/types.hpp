// SPDX-License-Identifier: Apache-2.0
#pragma once
// Fixed-size types of the haptics library. SI units. A name ending in _PF is in the platform
// frame G_PF (origin at the F/T sensor, the sole of the foot box at z = 0); _G is the global
// frame G_g (z up); _c is the contact frame G_c. Wrenches are [force; moment], the moment about
// the F/T origin unless the name says otherwise.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>

namespace cdli::haptics {

inline constexpr int kMaxContacts = 8;  // per foot, on the wire and in every fixed-size buffer
inline constexpr double kGravity_m_s2 = 9.80665;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Wrench = Vec6;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Block-diagonal rotation [Q 0; 0 Q] of (7) and (8).
inline Mat6 block_rotation(const Mat3& Q) {
  Mat6 r = Mat6::Zero();
  r.topLeftCorner<3, 3>() = Q;
  r.bottomRightCorner<3, 3>() = Q;
  return r;
}

// An orthonormal basis (t1, t2, n) with n the given unit vector; t1 follows `hint` projected on
// the plane normal to n when that is well defined.
inline Mat3 basis_from_normal(const Vec3& n, const Vec3& hint) {
  Vec3 t1 = hint - n * n.dot(hint);
  if (t1.norm() < 1e-6) {
    const Vec3 alt = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    t1 = alt - n * n.dot(alt);
  }
  t1.normalize();
  Mat3 b;
  b.col(0) = t1;
  b.col(1) = n.cross(t1);
  b.col(2) = n;
  return b;
}

// The platform's control class per DOF of the contact frame G_c (x, y, z force; x, y, z moment).
enum class ControlClass : std::uint8_t { kNullForce = 0, kImpedance = 1, kAdmittance = 2 };
using ClassVector = std::array<ControlClass, 6>;

}  // namespace cdli::haptics
