// SPDX-License-Identifier: Apache-2.0
#pragma once
// The 1 kHz cycle of one platform, in the order of ARCHITECTURE.md "Data through one host
// cycle": DKP from the 8 homed cable lengths (warm start, bounded iterations; a failure or a
// branch jump holds the last good pose and raises a flag), twist by second-order differences
// over the measured period, accelerations from the IMU (seed 2.3; left out, flagged, while the
// IMU is invalid), the foot's haptic cycle (haptics::FootHaptics), weight (2) and inertia (1)
// compensation -> h_c, limits (wrench magnitude, soft walls at the workspace box, velocity), and
// the OTD (3) with tension bounds shrunk by a margin. An infeasible wrench is scaled toward the
// weight compensation (the mechanics' policy: docs/mechanics.md) with a flag; a clipped
// remainder is never sent. Allocation-free after construction, bounded, errors as values.
//
// Frames and signs are the mechanics' and the haptics': pose = F/T origin p and Q (G_PF -> G_g);
// h_a the foot's action on the platform; h_r the object's reaction on the foot; h_o the
// controller's cable wrench at the centre of mass (G_g); h_c = h_o - (h_wPF + h_iPF) what the
// cables must produce, about the centre of mass (G_g), the OTD's right-hand side.
#include <array>
#include <cstdint>
#include <limits>
#include <numbers>

#include "cdli/haptics/contact_set.hpp"
#include "cdli/haptics/foot_cycle.hpp"
#include "cdli/mechanics/compensation.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "cdli/mechanics/otd.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::control {

using mech::kCables;
using mech::Mat3;
using mech::Pose;
using mech::Tensions;
using mech::Vec3;
using mech::Wrench;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// One reel's decoded status as the cycle sees it.
struct ReelInput {
  double length_m{0.0};  // homed cable length (ReelStatus.length_m): unstretched, from the encoder
  double tension_N{0.0};
  double velocity_m_s{0.0};
  protocol::ReelState state{protocol::ReelState::kBoot};
  std::uint16_t faults{0};
  bool valid{false};        // a status accepted recently enough (ReelLink age <= the limit)
  double setpoint_N{-1.0};  // the tension this reel was last told to hold (< 0: unknown)
};

struct PlatformInputs {
  std::array<ReelInput, kCables> reels{};
  Wrench ft_sensor{Wrench::Zero()};  // the F/T reading, sensor axes, about the sensor origin
  bool ft_valid{false};
  mech::ImuSample imu{};  // IMU axes; t_s on the cycle's clock
  bool imu_valid{false};
  const haptics::ContactSet* contact_set{nullptr};  // the newest set handed over this cycle, or none
  Vec6 twist_d_G{Vec6::Zero()};                     // desired twist of the admittance DOFs (washout)
  std::uint8_t equality_cables{0};                  // cables to hold at tau_min (interference)
  double now_s{0.0};                                // monotonic, the contact sets' clock
  double dt_s{1e-3};                                // the measured period
};

// Flags of one cycle (bits of PlatformOutputs::flags).
enum Flag : std::uint32_t {
  kFlagDkpFailed = 1U << 0U,        // not converged / bad input: the last good pose is held
  kFlagDkpBranchJump = 1U << 1U,    // converged too far from the warm start: held
  kFlagDkpInconsistent = 1U << 2U,  // converged, lengths disagree (offset, broken cable): used
  kFlagReelStale = 1U << 3U,        // a reel's status is not fresh (its last length is used)
  kFlagReelFault = 1U << 4U,        // a reel is latched (TIMEOUT/FAULT/ESTOP) or reports faults
  kFlagFtInvalid = 1U << 5U,        // no fresh F/T reading: the last good one is used
  kFlagFtRejected = 1U << 6U,       // a non-finite F/T reading: counted, not used
  kFlagFtOverLimit = 1U << 7U,      // the measured wrench is beyond the limits: not rendered
  kFlagImuInvalid = 1U << 8U,       // no IMU sample: no acceleration in the compensation
  kFlagContactRejected = 1U << 9U,  // a contact set with non-finite values or a bad count
  kFlagWrenchLimited = 1U << 10U,   // h_o scaled down to the force/moment limit
  kFlagSoftWall = 1U << 11U,        // a soft wall pushes back
  kFlagOutOfWorkspace = 1U << 12U,  // beyond the workspace box (or tilt limit) itself
  kFlagSpeedLimited = 1U << 13U,    // speed damping above the velocity limit
  kFlagOtdScaled = 1U << 14U,       // infeasible: scaled toward the weight compensation
  kFlagOtdInfeasible = 1U << 15U,   // even the weight is infeasible: last good tensions held
  kFlagMotionWarmup = 1U << 16U,    // fewer than 3 poses since reset: no twist yet
  kFlagBadDt = 1U << 17U,           // the measured period is not plausible: nominal used
  kFlagHolding = 1U << 18U,         // the safety hold overrides the haptic law
  kFlagParked = 1U << 19U,          // no foot has loaded the platform yet: its pose is held
};

struct LimitsConfig {
  double max_force_N{3000.0};  // |force of h_o|
  double max_moment_Nm{400.0};
  double wall_width_m{0.05};  // soft walls start this far inside the workspace box
  double wall_stiffness_N_m{2.0e4};
  double wall_damping_N_s_m{400.0};  // on the outward velocity inside the wall
  double wall_width_rad{0.05};       // and this far inside the tilt limit
  // 0.045 kg m^2 in pitch: 2e3 N m/rad would be a 210 rad/s wall, unstable behind the loop's
  // few milliseconds; 300 is 80 rad/s.
  double wall_stiffness_Nm_rad{300.0};
  // The tilt wall is also an end stop: a spring alone cannot hold the walker's toe-off moment
  // (the gait's CoP at the toe is 40-80 N m; 300 N m/rad gives 15 N m at the limit) and a
  // null-force DOF amplifies that push, so the live walk ran through 15 deg at 4.8 rad/s. Inside
  // the wall, while the moment on the platform (foot plus cables, about the centre of mass) turns
  // it outward, that outward moment is cancelled; the share cancelled rises and falls at
  // wall_stop_rate_per_s (a blend in time, not in angle: one in angle would be a stiff spring
  // behind the loop's delay) and lets go once the moment turns inward or the tilt is
  // wall_stop_release_rad back inside the wall. It engages early by the tilt the platform will
  // have turned within wall_stop_lookahead_s (the loop's few ms of delay and the braking: at the
  // live walk's 4.8 rad/s a stop engaged at the wall's edge ran through the last 0.05 rad). The
  // damping brakes the outward turn while the stop is engaged or inside the wall.
  double wall_damping_Nm_s_rad{3.0};
  double wall_stop_rate_per_s{200.0};
  double wall_stop_release_rad{0.02};
  double wall_stop_lookahead_s{0.015};
  // Above the gait's swing (the real gait's 0.44 m in 84 % of a 0.43 s swing peaks at 2.3 m/s in
  // the lab; at 2 m/s the limit's damping braked every swing with up to 90 N) and below the
  // reels' 3.1 m/s of cable, the firmware's over-speed fault.
  double max_speed_m_s{2.5};
  double speed_damping_N_s_m{500.0};  // on the speed above the limit
  double max_ang_speed_rad_s{8.0};
  double ang_speed_damping_Nm_s_rad{10.0};
  double ft_max_force_N{2500.0};  // a measured wrench beyond these is not rendered (a spike)
  double ft_max_moment_Nm{300.0};
};

struct PlatformControllerConfig {
  haptics::FootCycleConfig haptics{};
  mech::DkpOptions dkp{};
  LimitsConfig limits{};
  // The OTD works in [tau_min + margin, tau_max - margin]: the room the reels' tension loops
  // need around the plan. 80 N, not 5: with 5 every cable of the SIL walk spent 4-6 s of 60 below
  // tau_min (the lowest planned cables dip under the foot's impacts and the platform's fast
  // turns, the loops' RMS error is 5 N but their transients are tens), and the walk stopped at the
  // stairs on a slack cable. With 80 (a planned minimum of 110 N, 5 % of tau_max) 11 of 12 seeds
  // walk the 60 s with every cable above 47 N (docs/sil.md). Doubled on 1 kHz reels
  // (match_reel_bandwidth).
  double otd_margin_N{80.0};
  double nominal_dt_s{1e-3};
  double max_dt_s{0.05};  // a longer measured period is not plausible
  // True: accelerations from the IMU, and none (flagged) when it is invalid. False: from the
  // second differences of the DKP poses (exact on smooth motion, noisy on measured lengths).
  bool imu_acceleration{true};
  // Share of the inertia compensation (1) applied, 0..1 (1: the seed's full compensation). The
  // compensation feeds the measured acceleration back positively: with share s the platform
  // keeps (1 - s) of its mass, and behind the reels' lag the loop needs that mass. In the SIL
  // (docs/sil.md) a free platform under the null-force law stays ACTIVE with s = 0.5 and a
  // 30 Hz filter, and diverges within 0.1 s at s = 1 and within 1.5 s at s = 0.7.
  double inertia_compensation_scale{0.5};
  // The rotational part's own share (the moments I omega_dot + omega x I omega): NaN, the same.
  double inertia_compensation_scale_rot{std::numeric_limits<double>::quiet_NaN()};
  // First-order low-pass of the IMU's centre-of-mass acceleration (Hz, 0: none): the filtered
  // feedback's gain s |L(jw)| stays below s at every frequency, and the IMU's noise is cut.
  double imu_accel_filter_hz{30.0};
  // The free guard: while every DOF is null force (no contact: swing, or no foot at all), a weak
  // spring toward level in roll and pitch and a light damping on every DOF. A 3 kg plate with
  // 0.02-0.055 kg m^2 about its centre of mass drifts on any moment error under a pure null-force
  // law (0.25 N m of cable-wrench error tilts it 0.25 rad in 0.3 s in the SIL), and the tilt
  // walls that would then catch it must be soft to stay stable behind the reels' lag. At swing
  // speeds (1.5 m/s, 3 rad/s) the guard costs the foot under 10 N and 1 N m.
  double free_level_Nm_rad{2.0};
  double free_damping_N_s_m{5.0};
  double free_damping_Nm_s_rad{0.3};
  // The reels measure unstretched cable (encoder); the DKP needs the geometric length,
  // rho = l (1 + T / EA) (k = EA / l). False: rho = l.
  bool elastic_correction{true};
  // T for that correction: the measured tension (exact: d = l (1 + T / EA) holds at every
  // instant), or with this set the reel's setpoint (noise-free, but off by the reel's tracking
  // error in transients). 1.5 N of sensor noise is 37 um on a 3.7 m cable, ~50 mm/s of
  // velocity noise when differentiated at 1 kHz. On the fixed-cable firmware rig the setpoint
  // variant drifts the pose and the measured one does not (docs/control.md); the closed loop
  // on the plant decides.
  bool stretch_from_setpoint{false};
  // The twist the haptics and the limits use, from the IMU when it is valid: its gyro is the
  // angular velocity (the DKP's rotation differenced at 1 kHz is noise on this plate: 37 um of
  // length noise over its 0.12 m width is 0.6 mrad, 0.6 rad/s per cycle, which the roll servo's
  // damping turned into +-40 N of setpoint noise per cycle); the linear velocity is the DKP's
  // through a complementary filter with the IMU's acceleration (crossover velocity_fusion_hz).
  bool gyro_rate{true};
  double velocity_fusion_hz{20.0};
  // The safety hold (a controlled stop): a PD on the pose at the moment the hold began, in every
  // DOF (admittance), replacing h_o after a blend of hold_blend_s. Its crossover (kd over the
  // mass or the inertia) must stay below the reels' tension bandwidth (220-440 rad/s,
  // tension_control.cpp): the loop closes through them and through the DKP's estimate. Per axis
  // that is 600 / 3 kg = 200 rad/s, and 3 / 0.020 kg m^2 = 150 rad/s about x (0.045 and 0.055
  // about y and z). With 15 N m s/rad (750 rad/s) every controlled stop of a still platform
  // diverged within 0.1 s and latched the reels' cut detectors (30 still does)
  // (SilLoop.AControlledStopOfAStillPlatformHoldsAndDisarmsWithoutAReelFault).
  double hold_kp_N_m{3.0e4};
  double hold_kd_N_s_m{600.0};
  double hold_kp_Nm_rad{300.0};
  double hold_kd_Nm_s_rad{3.0};
  double hold_blend_s{0.02};
  // Parked: from reset until a foot first loads the platform (its measured force above
  // park_release_N), the hold's PD keeps the pose of the reset. The null-force law with nothing
  // on the platform holds no pose: a cable-wrench error of a fraction of a N m tilted both
  // platforms 1.4-2.7 deg in the 0.6 s before the walker's first step, and that step then
  // pitched them to the tilt limit (every SIL seed with the walk 1.5 s after ACTIVE; 2 of 6
  // live runs 0.7-1.2 s after ACTIVE). Once loaded, the haptic law holds for good.
  bool park_until_loaded{true};
  double park_release_N{20.0};
};

// The shipped haptic gains are tuned against the MCU's reels: a 5 kHz tension loop crossing over
// at 440 rad/s (fw::tension_bandwidth_rad_s). The rotational admittance is the host loop nearest
// that bandwidth (400 N m/rad on the 0.0225 kg m^2 of pitch the half inertia compensation leaves:
// 133 rad/s), and on slower reels its phase margin goes: on the Linux boards' 1 kHz reels
// (324 rad/s) a sole rocking over the slope's kink oscillated in pitch at ~8 Hz until a cable went
// slack, and 0 of 12 SIL walks lasted the 60 s. This scales its crossover with the reels':
// kp by r^2, kd by r, ki by r^3, r = reel / reference bandwidth, at most 1 (10 of 12 walk the
// 60 s then; scaling the translational admittance too measured worse, 7 of 12; docs/control.md).
// It also widens the OTD's margin over the tension limits, which is the room the reels' tracking
// error needs: from otd_margin_N at the reference bandwidth to twice that at the 1 kHz reels'
// 324 rad/s, linear in the bandwidth between, twice below. Measured in the SIL on 1 kHz reels,
// seeds 1-24: with 80 N 19 walk the 60 s and the cables dip under tau_min on 21 of 24 (to 0 N on
// 6); with 160 N 18-21 walk it and every walk that lasts keeps every cable above 58 N; with 148 N
// 17; with 200 N 22, but two tilt out of the workspace at the first step (docs/control.md).
inline constexpr double kReferenceReelBandwidth_rad_s = 2.0 * std::numbers::pi * 70.0;
inline constexpr double kMarginDoubledBandwidth_rad_s = 324.0;  // fw::tension_bandwidth_rad_s(1000)
void match_reel_bandwidth(PlatformControllerConfig& c, double reel_bandwidth_rad_s);

struct PlatformOutputs {
  Tensions tau_N{Tensions::Zero()};  // setpoints, each in [tau_min, tau_max]
  bool tau_fresh{false};             // false: tau_N repeats the last good solution (OTD infeasible, or none yet)
  Pose pose{};
  Vec6 twist_G{Vec6::Zero()};          // [v of the F/T origin; omega], G_g
  Vec6 accel_G{Vec6::Zero()};          // [a of the F/T origin; omega dot], G_g
  Wrench h_a_PF{Wrench::Zero()};       // the F/T reading in G_PF at the F/T origin (as rendered)
  Wrench h_a_G{Wrench::Zero()};        // the same in G_g
  Wrench h_r_G{Wrench::Zero()};        // HDR reaction on the foot, G_g, at the F/T origin
  Wrench h_o_cm_G{Wrench::Zero()};     // the controller's cable wrench after the limits
  Wrench h_c_cm_G{Wrench::Zero()};     // what the OTD was asked for
  Wrench h_used_cm_G{Wrench::Zero()};  // what it produced (h_c unless scaled)
  haptics::ClassVector classes{};      // control class per DOF of the contact frame
  int contact_case{0};
  haptics::VemState vem{haptics::VemState::kWaiting};
  bool vem_event{false};  // the VEM watchdog raised its event this cycle
  double load_N{0.0};     // the foot's normal load (-f_z of h_a in G_PF)
  mech::OtdStatus otd_status{mech::OtdStatus::BadInput};
  double otd_margin_N{0.0};
  double otd_scale{1.0};
  mech::DkpStatus dkp_status{mech::DkpStatus::BadInput};
  double dkp_residual_max_m{0.0};
  int dkp_iterations{0};
  std::uint32_t flags{0};
};

struct PlatformCounters {
  std::uint64_t cycles{0};
  std::uint64_t dkp_failures{0};  // failed or branch jump (pose held)
  std::uint64_t ft_rejected{0};
  std::uint64_t ft_over_limit{0};
  std::uint64_t contact_rejected{0};
  std::uint64_t otd_scaled{0};
  std::uint64_t otd_infeasible{0};
  std::uint32_t dkp_fail_run{0};        // consecutive cycles with the pose held
  std::uint32_t otd_infeasible_run{0};  // consecutive cycles without a fresh solution
};

class PlatformController {
 public:
  // `platform` is 0 (left) or 1 (right): the index into machine.platform and the haptics foot.
  PlatformController(const mech::Machine& machine, int platform, const PlatformControllerConfig& cfg = {});

  // The pose is known (homing fixture, or a cold DKP): warm start, estimators and haptics reset.
  void reset(const Pose& pose);
  const PlatformOutputs& step(const PlatformInputs& in);

  // The safety hold: while on, h_o is a PD toward the pose at the moment it was switched on.
  void set_hold(bool on);
  [[nodiscard]] bool holding() const { return hold_; }
  [[nodiscard]] bool parked() const { return parked_; }

  [[nodiscard]] const PlatformOutputs& output() const { return out_; }
  [[nodiscard]] const PlatformCounters& counters() const { return counters_; }
  [[nodiscard]] const mech::Kinematics& kinematics() const { return kin_; }
  [[nodiscard]] const haptics::FootHaptics& haptics() const { return foot_; }
  haptics::FootHaptics& haptics() { return foot_; }
  [[nodiscard]] const mech::PlatformModel& model() const { return pm_; }
  // The weight compensation at the current pose: the OTD's scaling reference.
  [[nodiscard]] Wrench weight_hold_cm() const;

 private:
  void limits(const Vec6& twist, const Wrench& h_a_G, double dt_s, Wrench& h_o);

  std::uint8_t index_;
  mech::PlatformModel pm_;
  double tau_min_N_;
  double tau_max_N_;
  double cable_EA_N_;
  PlatformControllerConfig cfg_;
  haptics::FootHaptics foot_;
  mech::MotionEstimator motion_{};
  mech::ImuEstimator imu_est_{};
  mech::Kinematics kin_{};
  Pose last_good_{};
  Wrench last_h_a_PF_{Wrench::Zero()};
  Tensions last_tau_N_{Tensions::Zero()};
  bool have_tau_{false};
  bool hold_{false};
  bool parked_{false};
  Pose park_pose_{};
  double hold_t_s_{0.0};
  Pose hold_pose_{};
  Wrench hold_from_{Wrench::Zero()};
  Wrench last_h_o_{Wrench::Zero()};
  Vec3 tilt_stop_{Vec3::Zero()};  // 0..1 per rotation-vector axis: the end stop's share
  Vec3 a_cm_filt_{Vec3::Zero()};
  Vec3 omega_dot_filt_{Vec3::Zero()};
  Vec3 v_fused_G_{Vec3::Zero()};
  bool v_fused_ok_{false};
  bool filt_init_{false};
  PlatformOutputs out_{};
  PlatformCounters counters_{};
};

}  // namespace cdli::control
