// SPDX-License-Identifier: Apache-2.0
#pragma once
// The simulated person on the machine. Each foot is bound to its platform (the foot pose IS the
// platform's G_PF pose) and acts on it with a wrench in G_g about the F/T origin, the input of
// MachinePlant::set_foot_wrench. Phase timing comes from the GaitSource (looped).
//
//  - Swing: a trajectory in the lab from the lift-off pose to a landing target ahead of the
//    hip: lift to `clearance_m` above the higher of lift-off and landing ground (the first 35 %
//    of the swing), advance (8-92 %, minimum jerk), land (from 45 %: a descent over half the
//    swing, so that the sole meets the ground at ~0.5 m/s behind the leg's lag, not ~1 m/s) with
//    zero velocity; the orientation turns from the lift-off one to flat on the terrain at the
//    landing point; the platform's lift-off velocity fades out of the reference
//    (v0 t e^(-t/0.05 s)) so the swing starts without a damping kick. Landing x = hip_x + v *
//    stance / 2 (so that a stance carried back at the gait speed v ends as far behind the hip), landing z = the terrain
//    height at the landing point in the world mapped into the lab. A leg impedance (stiffness and damping per axis,
//    rotational too) tracks it: the wrench is that impedance's force on the platform, K (x_d - x) + D (v_d - v), so a
//    transparent platform follows with a small force.
//  - Stance: the gait's h_a_PF, scaled by `wrench_scale`, rotated to G_g by the platform's Q.
//    The foot moves with the platform horizontally (the washout carries it back). Support rule:
//    the expected ground is the terrain under the foot; while the platform is less than
//    `sink_start_m` below it the wrench is the gait's; deeper, the vertical force blends
//    linearly into a leg impedance toward the expected ground (K_s e - D_s v_z, pulling up), fully
//    at `sink_full_m`: a foot with nothing under it slows down and is held near the ground
//    instead of pushing the platform to the floor. A soft floor sinking less than sink_start_m
//    is not affected.
//  - Transitions (heel strike, lift-off): over `transition_s` the wrench blends (smoothstep) from
//    the last wrench of the old phase to the new phase's law (the new law plus their difference
//    at the switch, faded out), so the new law's own rate is kept; the gait wrench is zero at
//    both ends of a stance.
//  - Start: the stance gait wrench ramps in over `start_ramp_s`.
//  - Bad input (a non-finite or non-rotation pose, twist, time, dt, transform or terrain value):
//    that foot's wrench is zero, the phase state is held, `bad_input` is set and counted.
// step() allocates nothing (the TerrainHeight is only called).
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <functional>
#include <limits>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/types.hpp"
#include "cdli/sim/gait_source.hpp"

namespace cdli::sim {

// The terrain of the virtual world: ground height (m, world z) at a world (x, y).
using TerrainHeight = std::function<double(double x_world_m, double y_world_m)>;

struct PlatformKinematics {
  mech::Pose pose;                     // G_PF in G_g (the foot's pose)
  mech::Vec3 v_G{mech::Vec3::Zero()};  // velocity of the F/T origin, G_g
  mech::Vec3 w_G{mech::Vec3::Zero()};  // angular velocity, G_g
};

struct WalkerConfig {
  // The hip, fixed in the lab (x, y; z is not used: heights come from the terrain).
  mech::Vec3 hip_G{0.0, 0.0, 0.95};
  std::array<double, 2> foot_y_G{0.10, -0.10};  // lateral line of each foot in the lab [left, right]
  double clearance_m{0.10};
  double landing_offset_m{0.0};  // added to the landing x
  // Vertical phases of the swing (fractions of its duration): rise to the apex until
  // `swing_rise_end`, hold, descend from `swing_descend_start` to the landing.
  double swing_rise_end{0.35};
  double swing_descend_start{0.45};
  // A rise higher than max_rise_speed_m_s allows within swing_rise_end (a stair up) ends later,
  // up to swing_rise_end_max, and its descent starts as much later; 0: off.
  double max_rise_speed_m_s{2.5};
  double swing_rise_end_max{0.6};
  // The foot lands flat on an incline up to this tilt; a steeper one (a stair's edge) level.
  double max_landing_tilt_rad{0.20};
  // Swing leg impedance (about the F/T origin, G_g axes).
  mech::Vec3 swing_K_N_m{3000.0, 3000.0, 3000.0};
  mech::Vec3 swing_D_N_s_m{150.0, 150.0, 150.0};
  mech::Vec3 swing_K_Nm_rad{60.0, 60.0, 60.0};
  mech::Vec3 swing_D_Nm_s_rad{2.0, 2.0, 2.0};
  // Stance support rule.
  double stance_K_N_m{5000.0};
  double stance_D_N_s_m{300.0};
  double sink_start_m{0.05};
  double sink_full_m{0.15};
  // The stance leg is a spring preloaded to the gait's force at the expected ground: with the
  // sole's lowest corner more than `leg_contact_tol_m` above that ground the leg extends and its
  // force falls by leg_K_N_m per metre (the gait wrench scales down, to zero), so a foot thrown
  // off the floor does not push the platform back down with the full stance force.
  double leg_K_N_m{30000.0};
  // 6 mm, not 2: a sole that lands on a slope ~50 ms before its gait's heel strike rests 3-5 mm
  // above the walker's ray-cast ground (the admittance holds it at the rendered surface), and
  // under the heel strike's first few newtons the leg unloaded entirely, so the contact was
  // rendered in null force and the plate turned freely until the load came (1.2 kN, over-speed).
  double leg_contact_tol_m{0.006};
  std::array<mech::Aabb, 2> foot_PF{mech::Aabb{mech::Vec3(-0.13, -0.05, 0.0), mech::Vec3(0.13, 0.05, 0.08)},
                                    mech::Aabb{mech::Vec3(-0.13, -0.05, 0.0), mech::Vec3(0.13, 0.05, 0.08)}};
  double transition_s{0.04};
  double start_ramp_s{0.5};
  double wrench_scale{1.0};
  // Loop time of the gait at t_s = 0; NaN: the gait's double_support_start_s().
  double start_loop_s{std::numeric_limits<double>::quiet_NaN()};
  // Keeping to the path: a person walking a straight path who finds themself off its line steps
  // back toward it. Each landing moves sideways (in the lab) by steer_gain x the avatar's lateral
  // offset from the line it started on, at most steer_max_m; the washout then recentres the walker
  // and the world moves under it. 0: no correction (the avatar drifts with the washout's
  // lateral belt).
  double steer_gain{0.2};
  double steer_max_m{0.05};
  // Footholds: a person on stairs puts the whole sole on one tread, not across a nosing (the toe
  // stubs the riser, or the heel hangs over the step below and the centre of pressure leaves the
  // support). Where the ground under the planned sole (its length plus foothold_margin_m at each
  // end) has a height step above foothold_step_m between samples 2 cm apart, the landing moves
  // along x by the smallest shift up to foothold_max_shift_m (shorter or longer step) that clears
  // it. The margin covers the error of the landing point's prediction (the belt's speed changes
  // over the swing: 5 cm measured); a planned foothold is kept while it clears the step by
  // foothold_keep_margin_m, so it does not flap. An incline is not a step (0.2 rad is 4 mm per
  // 2 cm). 0: off.
  double foothold_max_shift_m{0.20};
  double foothold_margin_m{0.07};
  double foothold_keep_margin_m{0.03};
  double foothold_step_m{0.02};
  // Until this fraction of the swing a foothold may move to another tread; later only along its
  // own (the foot's height is on its way to it: a late switch to the next tread hit its riser).
  double foothold_switch_until{0.3};
  // Risers on the way: a person lifts the toe over a stair's nosing before carrying it forward.
  // At lift-off (and while the foot has not begun to advance) the swing's advance start is put
  // off, in steps of 1 % of the swing up to its rise's end, until the planned sole keeps
  // riser_clearance_m above every ground higher than the lift-off's (by foothold_step_m) that is
  // under it or within riser_margin_m ahead of its toe. The margins cover the leg's tracking lag
  // in the fast stair rise (the sole 10 mm under its reference at 3 m/s, 2 mm behind it): without
  // them a toe brushed the nosing for 5 ms at 0.5 m/s (a 500 N reaction, a 700 N cable step).
  // riser_margin_m < 0: off (the advance starts at 8 %).
  double riser_margin_m{0.03};
  double riser_clearance_m{0.03};

  // Hip at the centre of the platforms' common workspace, feet on lines +-max(hip half width,
  // half the platforms' minimum centre distance), so the two bounding boxes keep their gap.
  static WalkerConfig from_machine(const mech::Machine& m);
};

struct FootOutput {
  mech::Wrench wrench_G{mech::Wrench::Zero()};       // to MachinePlant::set_foot_wrench
  mech::Wrench gait_wrench_G{mech::Wrench::Zero()};  // the gait's h_a in G_g (zero in swing)
  bool stance{false};
  double phase_since_s{0.0};
  double phase_duration_s{0.0};
  mech::Pose desired;                          // desired foot pose (stance: x, y of the platform)
  mech::Vec3 v_desired_G{mech::Vec3::Zero()};  // desired twist
  mech::Vec3 w_desired_G{mech::Vec3::Zero()};
  double ground_z_G{0.0};     // expected ground under the foot (stance) or at the landing (swing), lab
  double support{1.0};        // stance: 1 = the gait wrench, 0 = the support impedance only
  double leg_contact{1.0};    // stance: 1 = the sole is on the ground, 0 = the leg pushes on nothing
  bool terrain_held{false};   // the terrain gave no finite height: the last good one is used
  bool bad_input{false};      // this foot's kinematics were rejected: zero wrench, state held
  double foothold_dx_m{0.0};  // swing: the landing's shift onto one level (WalkerConfig::foothold_*)
};

struct WalkerOutput {
  std::array<FootOutput, 2> foot{};
  mech::Vec3 hip_world{mech::Vec3::Zero()};  // the avatar: world_from_lab * hip
  double intended_advance_m{0.0};            // the gait's own advance, speed * t
  double loop_s{0.0};                        // gait loop time
  bool bad_input{false};
};

class Walker {
 public:
  Walker(const WalkerConfig& cfg, GaitSource gait);

  // One control step at time t_s (monotonic). `platforms` [0] left, [1] right.
  WalkerOutput step(double t_s, const std::array<PlatformKinematics, 2>& platforms,
                    const Eigen::Isometry3d& world_from_lab, const TerrainHeight& terrain, double dt_s);

  void reset();
  [[nodiscard]] const GaitSource& gait() const { return gait_; }
  [[nodiscard]] const WalkerConfig& config() const { return cfg_; }
  [[nodiscard]] std::uint64_t rejected_inputs() const { return rejected_; }

  // The leg impedance wrench of a pose and twist error (exposed for tests): force
  // K (p_d - p) + D (v_d - v), moment K_r log(Q_d Q^T) + D_r (w_d - w), G_g axes.
  [[nodiscard]] static mech::Wrench impedance(const mech::Vec3& K, const mech::Vec3& D, const mech::Vec3& Kr,
                                              const mech::Vec3& Dr, const mech::Pose& desired, const mech::Vec3& v_d,
                                              const mech::Vec3& w_d, const PlatformKinematics& actual);

 private:
  struct Swing {
    bool valid{false};
    double t0_s{0.0};
    double t1_s{0.0};
    mech::Pose start;
    mech::Vec3 target{mech::Vec3::Zero()};
    mech::Mat3 target_Q{mech::Mat3::Identity()};  // the landing orientation (flat on the terrain)
    mech::Vec3 v0{mech::Vec3::Zero()};            // platform velocity at lift-off
    double apex_z{0.0};
    double foothold_dx_m{0.0};       // the landing's shift along x onto one level (cfg foothold_*)
    double foothold_plan_dx_m{0.0};  // the shift chosen; foothold_dx_m moves toward it at a bounded rate
    double advance_start{0.08};      // fraction of the swing where the advance begins (risers)
    double rise_end{0.35};           // this swing's vertical phases (cfg swing_rise_end, max_rise_speed_m_s)
    double descend_start{0.45};
    double hold_s{0.0};                     // > 0: held back over this time (a riser), see swing_reference
    mech::Vec3 hold_v{mech::Vec3::Zero()};  // the hold's peak lab velocity
    double lift_ground_z{0.0};              // the ground under the sole at lift-off (lab)
    // The ground along the foot's line at lift-off (lab x at that time, 1 cm apart): where the
    // risers are, so that the advance plan needs no terrain query per cycle.
    static constexpr int kProfileMax = 160;
    std::array<double, kProfileMax> profile_z{};
    int profile_n{0};
    double profile_x0_m{0.0};
    double profile_dx_m{0.01};
    mech::Vec3 profile_wfl_p{mech::Vec3::Zero()};  // world_from_lab when it was sampled
    mech::Mat3 profile_R{mech::Mat3::Identity()};
  };
  struct FootState {
    bool initialised{false};
    bool stance{false};
    double switch_t_s{-1e9};                  // time of the last phase change
    mech::Wrench from{mech::Wrench::Zero()};  // offset: old phase's last wrench - new law
    bool switch_law_pending{false};
    mech::Wrench last_out{mech::Wrench::Zero()};
    Swing swing;
    double last_ground_z{0.0};
  };
  static bool ground_lab_z(const Eigen::Isometry3d& wfl, const TerrainHeight& terrain, double x, double y,
                           double z_guess, double& z_out);
  // The swing's reference at t_s, with its own vertical phases (rise_end, descend_start).
  static void swing_reference(const Swing& sw, double t_s, mech::Pose& p_d, mech::Vec3& v_d, mech::Vec3& w_d);
  // The least margin (m) by which the planned sole clears the risers of sw's profile from t_s on
  // with the advance starting at `advance_start`; +inf when no riser is near it.
  // shift_now: where a lab point of now is on the profile's lab (the avatar's advance since it was
  // sampled); belt_lab: the world's velocity in that lab.
  double riser_clearance(const Swing& sw, const mech::Aabb& sole, const mech::Vec3& shift_now,
                         const mech::Vec3& belt_lab, double t_s, double advance_start, bool hold) const;
  // The earliest advance start (from now, 1 % steps up to the rise's end) that clears them.
  // At lift-off it also chooses whether to hold back; later, until the advance begins, it only
  // puts the advance off further if the newest belt says the plan no longer clears.
  void plan_advance(Swing& sw, const mech::Aabb& sole, const Eigen::Isometry3d& world_from_lab,
                    const mech::Vec3& belt_world, double t_s) const;

  WalkerConfig cfg_;
  GaitSource gait_;
  std::array<FootState, 2> st_{};
  std::uint64_t rejected_{0};
  bool have_wfl_{false};
  double wfl_t_s_{0.0};
  mech::Vec3 wfl_prev_{mech::Vec3::Zero()};
  mech::Vec3 belt_world_{mech::Vec3::Zero()};  // filtered velocity of world_from_lab's translation
  bool have_line_{false};                      // the avatar's start line (world): a point and a heading
  mech::Vec3 line_p_{mech::Vec3::Zero()};
  double line_yaw_{0.0};
};

}  // namespace cdli::sim
