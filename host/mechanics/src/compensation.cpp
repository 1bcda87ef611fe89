// SPDX-License-Identifier: Apache-2.0
#include "cdli/mechanics/compensation.hpp"

namespace cdli::mech {

namespace {
const Vec3 kG(0.0, 0.0, -kGravity_m_s2);
}

Wrench weight_wrench_cm(const PlatformModel& pm) noexcept {
  Wrench h = Wrench::Zero();
  h.head<3>() = pm.mass_kg * kG;
  return h;
}

Wrench weight_wrench_ft(const PlatformModel& pm, const Mat3& Q) noexcept {
  Wrench h;
  h.head<3>() = pm.mass_kg * kG;
  h.tail<3>() = (Q * pm.com_PF).cross(pm.mass_kg * kG);
  return h;
}

Wrench inertia_wrench_cm(const PlatformModel& pm, const Mat3& Q, const Vec3& a_cm_m_s2, const Vec3& omega_rad_s,
                         const Vec3& omega_dot_rad_s2) noexcept {
  const Mat3 I = Q * pm.inertia_cm_PF * Q.transpose();
  Wrench h;
  h.head<3>() = -pm.mass_kg * a_cm_m_s2;
  h.tail<3>() = -(I * omega_dot_rad_s2 + omega_rad_s.cross(I * omega_rad_s));
  return h;
}

Vec3 point_acceleration(const Vec3& a_ref_m_s2, const Vec3& omega_rad_s, const Vec3& omega_dot_rad_s2, const Mat3& Q,
                        const Vec3& r_ref_to_point_PF) noexcept {
  const Vec3 r = Q * r_ref_to_point_PF;
  return a_ref_m_s2 + omega_dot_rad_s2.cross(r) + omega_rad_s.cross(omega_rad_s.cross(r));
}

CmMotion ImuEstimator::update(const PlatformModel& pm, const Mat3& Q, const ImuSample& s) noexcept {
  CmMotion m;
  const Mat3 R = Q * pm.imu_rot_PF;  // IMU axes -> G_g
  m.omega_rad_s = R * s.gyro_imu_rad_s;
  const Vec3 a_imu = R * s.specific_force_imu_m_s2 + kG;
  if (!have_prev_ || s.t_s < prev_t_) {
    // First sample, or a clock that went back: start again.
    dot_valid_ = false;
    prev_gyro_ = s.gyro_imu_rad_s;
    prev_t_ = s.t_s;
    have_prev_ = true;
  } else if (s.t_s > prev_t_) {
    // Differentiated in the IMU's axes: d(R w)/dt = R dw/dt, since dR/dt w = (R w) x (R w) = 0.
    // In G_g the DKP's orientation noise (R) would enter the difference as well.
    omega_dot_imu_ = (s.gyro_imu_rad_s - prev_gyro_) / (s.t_s - prev_t_);
    dot_valid_ = true;
    prev_gyro_ = s.gyro_imu_rad_s;
    prev_t_ = s.t_s;
  }
  // s.t_s == prev_t_: the same sample again; its derivative stands.
  if (dot_valid_) {
    m.omega_dot_rad_s2 = R * omega_dot_imu_;
    m.valid = true;
  }
  m.a_cm_m_s2 = point_acceleration(a_imu, m.omega_rad_s, m.omega_dot_rad_s2, Q, pm.com_PF - pm.imu_PF);
  return m;
}

}  // namespace cdli::mech
