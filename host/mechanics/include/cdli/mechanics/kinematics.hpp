// SPDX-License-Identifier: Apache-2.0
#pragma once
// IKP (lengths, unit vectors, wrench matrix W, T_cm), DKP (pose from 8 lengths), twist and
// acceleration from poses at measured times, and the homing calibration of relative encoders.
// Every function here is allocation-free and noexcept; failures are status values.
#include <cstdint>

#include "cdli/mechanics/geometry.hpp"

namespace cdli::mech {

struct Kinematics {
  Lengths rho_m{Lengths::Zero()};           // cable lengths, attachment to anchor
  CableDirs u{CableDirs::Zero()};           // unit vectors, attachment -> anchor (tension direction)
  CableDirs arm{CableDirs::Zero()};         // Q b_i: attachment relative to the F/T origin
  WrenchMatrix W{WrenchMatrix::Zero()};     // tensions -> wrench about the F/T origin
  WrenchMatrix W_cm{WrenchMatrix::Zero()};  // tensions -> wrench about the centre of mass (OTD)
};

void ikp(const PlatformModel& pm, const Pose& pose, Kinematics& out) noexcept;

// T_cm: maps the F/T sensor's wrench (sensor axes, about its origin) to G_g about the centre of
// mass, h_cm = T_cm h_ft.
[[nodiscard]] Mat6 t_cm(const PlatformModel& pm, const Mat3& Q) noexcept;

// Moves a global wrench from point `from` to point `to`: same force, moment + (from - to) x f.
[[nodiscard]] inline Wrench shift_wrench(const Wrench& h, const Vec3& from, const Vec3& to) noexcept {
  Wrench o = h;
  o.tail<3>() += (from - to).cross(h.head<3>());
  return o;
}

enum class DkpStatus : std::uint8_t {
  Ok,            // converged, residual within tolerance, no jump
  Inconsistent,  // converged but the lengths disagree by more than residual_tol_m (offset, broken cable)
  NotConverged,  // iteration bound reached
  BranchJump,    // converged to a pose further from the warm start than one period allows
  BadInput,      // non-finite or non-positive lengths
};

[[nodiscard]] const char* to_string(DkpStatus s) noexcept;

struct DkpOptions {
  int max_iterations{20};
  double step_tol{1e-11};       // |dp| (m) + |dtheta| (rad) to stop
  double residual_tol_m{5e-4};  // max |rho(pose) - rho_measured| to accept
  double max_jump_m{0.05};      // 1 ms at 3 m/s of cable, with margin, gives ~3 mm: 50 mm is a branch change
  double max_jump_rad{0.2};
  // Cables whose length is left out (bit i: cable i), e.g. a reel whose status is stale: its old
  // length would pull the pose back and jump it forward when a fresh one arrives. At most 2 (6
  // lengths fix 6 DOF); more is BadInput.
  std::uint8_t ignored_cables{0};
};

struct DkpResult {
  Pose pose;
  Lengths residual_m{Lengths::Zero()};  // rho(pose) - rho_measured
  double residual_max_m{0.0};
  double residual_rms_m{0.0};
  int iterations{0};
  DkpStatus status{DkpStatus::BadInput};
};

// Levenberg-Marquardt on [dp; rotation-vector increment], Q <- exp(dtheta) Q, from `warm`.
[[nodiscard]] DkpResult dkp(const PlatformModel& pm, const Lengths& rho_measured_m, const Pose& warm,
                            const DkpOptions& opt = {}) noexcept;

// Cold start (no valid last pose: start-up, after a fault): a bounded multi-start from the
// workspace centre and 8 tilted variants of it, 60 iterations each at most.
[[nodiscard]] DkpResult dkp_cold(const PlatformModel& pm, const Lengths& rho_measured_m,
                                 const DkpOptions& opt = DkpOptions{60}) noexcept;

// Twist and acceleration of G_PF from successive DKP poses at their measured times (seed 2.5:
// the period is measured, not nominal). Second order for uneven steps: exact on quadratics.
struct Motion {
  Vec3 v_m_s{Vec3::Zero()};
  Vec3 omega_rad_s{Vec3::Zero()};  // G_g
  Vec3 a_m_s2{Vec3::Zero()};
  Vec3 alpha_rad_s2{Vec3::Zero()};
  bool valid{false};  // needs three samples with increasing times
};

class MotionEstimator {
 public:
  void reset() noexcept { n_ = 0; }
  Motion update(const Pose& pose, double t_s) noexcept;

 private:
  Pose prev_[2];
  double t_[2]{0.0, 0.0};
  int n_{0};
};

// Reel encoders are relative: at the homing pose (a fixture), offset = IKP length - counts * m/count.
using Counts = Eigen::Matrix<std::int64_t, kCables, 1>;

struct Calibration {
  Lengths offset_m{Lengths::Zero()};
  double m_per_count{0.0};
};

[[nodiscard]] Calibration home_calibration(const PlatformModel& pm, const ReelModel& reel,
                                           const Counts& counts_at_home) noexcept;
// The same with the tensions held at the fixture: the encoders measure paid-out (unstretched)
// cable, so the offset is taken against the IKP length shrunk by the stretch at those tensions;
// lengths_from_counts then gives paid-out lengths for stretched_lengths().
[[nodiscard]] Calibration home_calibration(const PlatformModel& pm, const ReelModel& reel, const Counts& counts_at_home,
                                           const Lengths& tension_at_home_N) noexcept;
[[nodiscard]] Lengths lengths_from_counts(const Calibration& cal, const Counts& counts) noexcept;

// Cable stretch. An encoder counts paid-out cable x; under tension T the cable between drum exit
// and attachment is d = x (1 + T / EA) long (Hooke with k = EA / x, the plant's model). At
// tau_max = 2000 N that is 1.3 % -- 40 mm on a 3 m cable -- so the DKP takes stretched lengths.
// A negative or non-finite tension is taken as 0 (a slack cable is no longer than its paid-out
// length; the DKP residual then shows the inconsistency).
[[nodiscard]] Lengths stretched_lengths(const ReelModel& reel, const Lengths& paid_out_m,
                                        const Lengths& tension_N) noexcept;
// The inverse: the paid-out length that is d long under T.
[[nodiscard]] Lengths paid_out_lengths(const ReelModel& reel, const Lengths& geometric_m,
                                       const Lengths& tension_N) noexcept;

}  // namespace cdli::mech
