// SPDX-License-Identifier: Apache-2.0
#pragma once
// Fixed-size types shared by every mechanics header. SI units; vectors are in the global frame
// G_g unless the name says otherwise (_PF: platform frame at the F/T origin).
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cdli::mech {

inline constexpr int kCables = 8;  // per platform; the OTD's 2-D null space relies on it
inline constexpr double kGravity_m_s2 = 9.80665;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Wrench = Eigen::Matrix<double, 6, 1>;  // [force; moment]
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Tensions = Eigen::Matrix<double, kCables, 1>;
using Lengths = Eigen::Matrix<double, kCables, 1>;
using WrenchMatrix = Eigen::Matrix<double, 6, kCables>;
using CableDirs = Eigen::Matrix<double, 3, kCables>;

// Pose of G_PF in G_g: origin p (the F/T origin) and rotation Q (G_PF -> G_g).
struct Pose {
  Vec3 p{Vec3::Zero()};
  Mat3 Q{Mat3::Identity()};
};

// Roll-pitch-yaw (x, then y, then z, fixed axes): Q = Rz(yaw) Ry(pitch) Rx(roll).
inline Mat3 rpy_to_matrix(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

inline Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// exp map of a rotation vector (rad), allocation-free and exact at zero.
inline Mat3 rotvec_exp(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-12) return Mat3::Identity() + skew(w);
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

// log map: the rotation vector of R (rad), |result| <= pi.
inline Vec3 rotvec_log(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace cdli::mech
