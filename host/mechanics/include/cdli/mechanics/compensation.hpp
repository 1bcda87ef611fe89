// SPDX-License-Identifier: Apache-2.0
#pragma once
// Compensation of the platform's own weight and inertia, seed (1)-(2), and the IMU estimate of
// the centre-of-mass acceleration that (1) needs (seed 2.3: an IMU near the centre of mass, not
// the encoders and not the F/T sensor).
//
// Signs: h_wPF and h_iPF are the wrenches that gravity and d'Alembert inertia exert on the
// platform (g = (0, 0, -9.81) m/s^2), as in (1)-(2). The cables must supply their negative on
// top of the controller's wrench: h_c = h_o - (h_wPF + h_iPF), which is (4) with both counted,
// as the seed does, as loads to be balanced. Every wrench here is in G_g about the centre of
// mass, where the OTD works ((2) as printed is about the F/T origin: weight_wrench_ft).
#include "cdli/mechanics/geometry.hpp"

namespace cdli::mech {

// (2) about the centre of mass: [m g; 0].
[[nodiscard]] Wrench weight_wrench_cm(const PlatformModel& pm) noexcept;
// (2) as printed: about the F/T origin, [m g; Q r_cm x m g].
[[nodiscard]] Wrench weight_wrench_ft(const PlatformModel& pm, const Mat3& Q) noexcept;

// (1): -[m a_cm; Q I Q^T omega_dot + omega x Q I Q^T omega].
[[nodiscard]] Wrench inertia_wrench_cm(const PlatformModel& pm, const Mat3& Q, const Vec3& a_cm_m_s2,
                                       const Vec3& omega_rad_s, const Vec3& omega_dot_rad_s2) noexcept;

// (1), third row: acceleration of a point at r_PF (from a reference point with acceleration a_ref).
[[nodiscard]] Vec3 point_acceleration(const Vec3& a_ref_m_s2, const Vec3& omega_rad_s, const Vec3& omega_dot_rad_s2,
                                      const Mat3& Q, const Vec3& r_ref_to_point_PF) noexcept;

// The cable wrench that cancels the platform's weight and inertia: -(h_wPF + h_iPF).
[[nodiscard]] inline Wrench compensation_cm(const Wrench& h_wPF, const Wrench& h_iPF) noexcept {
  return -(h_wPF + h_iPF);
}

// One IMU sample in the IMU's own axes: specific force (accelerometer, m/s^2, what it reads at
// rest is +g up) and angular rate.
struct ImuSample {
  Vec3 specific_force_imu_m_s2{Vec3::Zero()};
  Vec3 gyro_imu_rad_s{Vec3::Zero()};
  double t_s{0.0};
};

struct CmMotion {
  Vec3 a_cm_m_s2{Vec3::Zero()};
  Vec3 omega_rad_s{Vec3::Zero()};
  Vec3 omega_dot_rad_s2{Vec3::Zero()};
  bool valid{false};  // omega_dot needs two samples with increasing times
};

// Centre-of-mass acceleration from the IMU, with omega_dot from gyro samples over the measured
// period. Q is the platform orientation (DKP) at the sample.
class ImuEstimator {
 public:
  void reset() noexcept {
    have_prev_ = false;
    dot_valid_ = false;
  }
  // A sample with the time of the previous one is that sample again: its omega_dot stands (it is
  // not differentiated against itself); an earlier time starts again.
  CmMotion update(const PlatformModel& pm, const Mat3& Q, const ImuSample& s) noexcept;

 private:
  Vec3 prev_gyro_{Vec3::Zero()};      // IMU axes
  Vec3 omega_dot_imu_{Vec3::Zero()};  // IMU axes
  double prev_t_{0.0};
  bool have_prev_{false};
  bool dot_valid_{false};
};

}  // namespace cdli::mech
