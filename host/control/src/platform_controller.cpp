// SPDX-License-Identifier: Apache-2.0
#include "cdli/control/platform_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cdli::control {

namespace {

haptics::FootCycleConfig with_model(haptics::FootCycleConfig c, const mech::PlatformModel& pm) {
  // The hybrid law carries h_o to the centre of mass: use the configured one, not its default.
  c.gains.r_cm_PF = pm.com_PF;
  return c;
}

bool finite(const Wrench& w) {
  return w.allFinite();
}

bool set_is_sane(const haptics::ContactSet& s) {
  if (s.count < 0 || s.count > haptics::kMaxContacts) return false;
  const haptics::Material& m = s.material;
  if (!std::isfinite(m.stiffness_N_m) || !std::isfinite(m.damping_N_s_m) || !std::isfinite(m.inertia_kg) ||
      !std::isfinite(m.mu_s) || !std::isfinite(m.mu_c) || !std::isfinite(m.restitution)) {
    return false;
  }
  for (int i = 0; i < s.count; ++i) {
    const haptics::ContactPoint& p = s.points[static_cast<std::size_t>(i)];
    if (!p.q_PF.allFinite() || !p.n_PF.allFinite() || !p.t_PF.allFinite() || !std::isfinite(p.penetration_m)) {
      return false;
    }
    // The geometry divides by these: a unit normal and tangent, or the set is not usable.
    if (std::abs(p.n_PF.norm() - 1.0) > 1e-3 || std::abs(p.t_PF.norm() - 1.0) > 1e-3) return false;
  }
  return true;
}

}  // namespace

PlatformController::PlatformController(const mech::Machine& machine, int platform, const PlatformControllerConfig& cfg)
    : index_(static_cast<std::uint8_t>(platform & 1)),
      pm_(machine.platform[static_cast<std::size_t>(platform & 1)]),
      tau_min_N_(machine.tension_min_N),
      tau_max_N_(machine.tension_max_N),
      cable_EA_N_(machine.reel.cable_EA_N),
      cfg_(cfg),
      foot_(index_, with_model(cfg.haptics, pm_)) {
  cfg_.haptics = with_model(cfg.haptics, pm_);
  reset(pm_.home);
}

void PlatformController::reset(const Pose& pose) {
  last_good_ = pose;
  motion_.reset();
  imu_est_.reset();
  mech::ikp(pm_, pose, kin_);
  foot_ = haptics::FootHaptics(index_, cfg_.haptics);
  have_tau_ = false;
  hold_ = false;
  parked_ = cfg_.park_until_loaded;
  park_pose_ = pose;
  last_h_o_.setZero();
  tilt_stop_.setZero();
  last_h_a_PF_.setZero();
  filt_init_ = false;
  counters_.dkp_fail_run = 0;
  counters_.otd_infeasible_run = 0;
  out_ = PlatformOutputs{};
  out_.pose = pose;
}

void PlatformController::set_hold(bool on) {
  if (on && !hold_) {
    hold_pose_ = last_good_;
    hold_from_ = last_h_o_;
    hold_t_s_ = 0.0;
  }
  hold_ = on;
}

Wrench PlatformController::weight_hold_cm() const {
  return mech::compensation_cm(mech::weight_wrench_cm(pm_), Wrench::Zero());
}

void PlatformController::limits(const Vec6& twist, const Wrench& h_a_G, double dt_s, Wrench& h_o) {
  const LimitsConfig& L = cfg_.limits;
  const Vec3 p = last_good_.p;
  const Vec3 v = twist.head<3>();
  const Vec3 w = twist.tail<3>();
  Vec3 f_wall = Vec3::Zero();
  for (int i = 0; i < 3; ++i) {
    const double lo = pm_.ws.lo(i);
    const double hi = pm_.ws.hi(i);
    if (p(i) < lo || p(i) > hi) out_.flags |= kFlagOutOfWorkspace;
    const double lo_in = lo + L.wall_width_m;
    const double hi_in = hi - L.wall_width_m;
    if (p(i) < lo_in) {
      f_wall(i) += L.wall_stiffness_N_m * (lo_in - p(i)) - (v(i) < 0.0 ? L.wall_damping_N_s_m * v(i) : 0.0);
      out_.flags |= kFlagSoftWall;
    } else if (p(i) > hi_in) {
      f_wall(i) -= L.wall_stiffness_N_m * (p(i) - hi_in) + (v(i) > 0.0 ? L.wall_damping_N_s_m * v(i) : 0.0);
      out_.flags |= kFlagSoftWall;
    }
  }
  // Tilt: the rotation vector's components stand for roll, pitch and yaw (within 1 % at 15 deg).
  const Vec3 th = mech::rotvec_log(last_good_.Q);
  Vec3 m_wall = Vec3::Zero();
  const double lim = pm_.ws_tilt_rad;
  const double lim_in = lim - L.wall_width_rad;
  // The moment that turns the platform, about its centre of mass: the cables' h_o and the foot's.
  const Vec3 m_turn = h_o.tail<3>() + haptics::wrench_ft_to_cm(h_a_G, last_good_.Q, pm_.com_PF).tail<3>();
  const double ds = L.wall_stop_rate_per_s * dt_s;
  for (int i = 0; i < 3; ++i) {
    const double a = std::abs(th(i));
    const double side = th(i) < 0.0 ? -1.0 : 1.0;
    if (a > lim) out_.flags |= kFlagOutOfWorkspace;
    const bool outward = side * m_turn(i) > 0.0;
    const double a_ahead = a + std::max(0.0, side * w(i)) * L.wall_stop_lookahead_s;
    double target = tilt_stop_(i) > 0.0 ? 1.0 : 0.0;  // hysteresis: engaged stays engaged
    if (a_ahead > lim_in && outward) target = 1.0;
    if (!outward || a_ahead < lim_in - L.wall_stop_release_rad) target = 0.0;
    tilt_stop_(i) =
        target > tilt_stop_(i) ? std::min(target, tilt_stop_(i) + ds) : std::max(target, tilt_stop_(i) - ds);
    if (outward) m_wall(i) -= tilt_stop_(i) * m_turn(i);
    const bool walled = a > lim_in || tilt_stop_(i) > 0.0;
    if (walled && side * w(i) > 0.0) m_wall(i) -= L.wall_damping_Nm_s_rad * w(i);
    if (a > lim_in) m_wall(i) -= side * L.wall_stiffness_Nm_rad * (a - lim_in);
    if (walled) out_.flags |= kFlagSoftWall;
  }
  h_o.head<3>() += f_wall;
  h_o.tail<3>() += m_wall;
  const double speed = v.norm();
  if (speed > L.max_speed_m_s) {
    h_o.head<3>() -= L.speed_damping_N_s_m * (speed - L.max_speed_m_s) * (v / speed);
    out_.flags |= kFlagSpeedLimited;
  }
  const double ang = w.norm();
  if (ang > L.max_ang_speed_rad_s) {
    h_o.tail<3>() -= L.ang_speed_damping_Nm_s_rad * (ang - L.max_ang_speed_rad_s) * (w / ang);
    out_.flags |= kFlagSpeedLimited;
  }
  // Magnitude last: whatever asked for it, the controller's wrench stays within the limits, with
  // its direction kept (a uniform scale, never a per-axis clip).
  const double fn = h_o.head<3>().norm();
  const double mn = h_o.tail<3>().norm();
  double s = 1.0;
  if (fn > L.max_force_N) s = L.max_force_N / fn;
  if (mn > L.max_moment_Nm) s = std::min(s, L.max_moment_Nm / mn);
  if (s < 1.0) {
    h_o *= s;
    out_.flags |= kFlagWrenchLimited;
  }
}

const PlatformOutputs& PlatformController::step(const PlatformInputs& in) {
  PlatformOutputs& o = out_;
  o.flags = 0;
  ++counters_.cycles;
  double dt = in.dt_s;
  if (!std::isfinite(dt) || dt <= 0.0 || dt > cfg_.max_dt_s) {
    dt = cfg_.nominal_dt_s;
    o.flags |= kFlagBadDt;
  }

  // 1. Cable lengths -> DKP, warm-started from the last good pose.
  mech::Lengths rho;
  std::uint8_t stale = 0;
  int n_stale = 0;
  for (int i = 0; i < kCables; ++i) {
    const ReelInput& r = in.reels[static_cast<std::size_t>(i)];
    const bool use_sp = cfg_.stretch_from_setpoint && std::isfinite(r.setpoint_N) && r.setpoint_N >= 0.0;
    const double t_raw = use_sp ? r.setpoint_N : r.tension_N;
    const double t_N = std::isfinite(t_raw) ? std::max(0.0, t_raw) : 0.0;
    rho(i) = (cfg_.elastic_correction && cable_EA_N_ > 0.0) ? r.length_m * (1.0 + t_N / cable_EA_N_) : r.length_m;
    if (!r.valid) {
      o.flags |= kFlagReelStale;
      stale = static_cast<std::uint8_t>(stale | (1U << i));
      ++n_stale;
    }
    const bool latched = r.state == protocol::ReelState::kTimeout || r.state == protocol::ReelState::kFault ||
                         r.state == protocol::ReelState::kEStop;
    if (latched || r.faults != 0) o.flags |= kFlagReelFault;
  }
  // A stale reel's last length is left out while 6 others remain: it would hold the pose back and
  // jump it forward when the reel is heard again (a velocity spike through the twist estimate).
  mech::DkpOptions dkp_opt = cfg_.dkp;
  if (n_stale <= 2) dkp_opt.ignored_cables = static_cast<std::uint8_t>(dkp_opt.ignored_cables | stale);
  // More stale than that: the pose is the old lengths', not a measurement. No velocity from it,
  // and none across the gap when the reels are heard again (the motion of the whole silence in one
  // period would be a velocity spike: the live run's kick after a 12 ms stall of every reel).
  const bool blind = n_stale > 2;
  const mech::DkpResult d = mech::dkp(pm_, rho, last_good_, dkp_opt);
  o.dkp_status = d.status;
  o.dkp_residual_max_m = d.residual_max_m;
  o.dkp_iterations = d.iterations;
  const bool pose_ok = d.status == mech::DkpStatus::Ok || d.status == mech::DkpStatus::Inconsistent;
  if (pose_ok) {
    last_good_ = d.pose;
    counters_.dkp_fail_run = 0;
    if (d.status == mech::DkpStatus::Inconsistent) o.flags |= kFlagDkpInconsistent;
  } else {
    o.flags |= (d.status == mech::DkpStatus::BranchJump) ? kFlagDkpBranchJump : kFlagDkpFailed;
    ++counters_.dkp_failures;
    ++counters_.dkp_fail_run;
    // The held pose is not a measurement: no velocity from it.
    motion_.reset();
  }
  mech::ikp(pm_, last_good_, kin_);
  const Mat3& Q = last_good_.Q;

  // 2. Twist from the measured times; accelerations from the IMU when it is valid.
  Vec6 twist = Vec6::Zero();
  Vec6 accel = Vec6::Zero();
  mech::Motion mo{};
  if (blind) motion_.reset();
  if (pose_ok && !blind) mo = motion_.update(last_good_, in.now_s);
  if (mo.valid) {
    twist << mo.v_m_s, mo.omega_rad_s;
    accel << mo.a_m_s2, mo.alpha_rad_s2;
  } else {
    o.flags |= kFlagMotionWarmup;
  }
  Vec3 a_cm = mech::point_acceleration(accel.head<3>(), twist.tail<3>(), accel.tail<3>(), Q, pm_.com_PF);
  Vec3 omega = twist.tail<3>();
  Vec3 omega_dot = accel.tail<3>();
  bool imu_used = false;
  if (cfg_.imu_acceleration && in.imu_valid && in.imu.specific_force_imu_m_s2.allFinite() &&
      in.imu.gyro_imu_rad_s.allFinite() && std::isfinite(in.imu.t_s)) {
    const mech::CmMotion cm = imu_est_.update(pm_, Q, in.imu);
    if (cm.valid) {
      a_cm = cm.a_cm_m_s2;
      omega_dot = cm.omega_dot_rad_s2;
      imu_used = true;
      // The F/T origin's acceleration for the penetration rates: (1)'s third row back from the CoM.
      accel.head<3>() = mech::point_acceleration(a_cm, cm.omega_rad_s, omega_dot, Q, -pm_.com_PF);
      accel.tail<3>() = omega_dot;
      if (cfg_.gyro_rate && mo.valid) {
        twist.tail<3>() = cm.omega_rad_s;
        omega = cm.omega_rad_s;
        // Complementary: the IMU's acceleration integrated, pulled toward the DKP's velocity.
        const double k = std::clamp(2.0 * std::numbers::pi * cfg_.velocity_fusion_hz * dt, 0.0, 1.0);
        if (v_fused_ok_) {
          v_fused_G_ += accel.head<3>() * dt;
          v_fused_G_ += k * (mo.v_m_s - v_fused_G_);
        } else {
          v_fused_G_ = mo.v_m_s;
        }
        v_fused_ok_ = true;
        twist.head<3>() = v_fused_G_;
      }
    }
  }
  if (!imu_used || !mo.valid) v_fused_ok_ = false;
  if (!imu_used) {
    o.flags |= kFlagImuInvalid;
    if (cfg_.imu_acceleration) {
      // No IMU this cycle: twice-differentiated DKP poses are noise (0.1 mm of jitter is
      // 100 m/s^2 at 1 kHz), so the inertia compensation leaves out the accelerations rather
      // than feed that noise to the cables; the velocity terms stay.
      a_cm.setZero();
      omega_dot.setZero();
      accel.setZero();
    }
  }

  // 3. The foot's action, sensor axes -> G_PF about the F/T origin (the G_PF origin).
  Wrench h_a_PF = last_h_a_PF_;
  if (!in.ft_valid) {
    o.flags |= kFlagFtInvalid;
  } else if (!finite(in.ft_sensor)) {
    o.flags |= kFlagFtRejected;
    ++counters_.ft_rejected;
  } else {
    Wrench h;
    const Mat3& R = pm_.ft_rot_PF;
    h.head<3>() = R * in.ft_sensor.head<3>();
    h.tail<3>() = R * in.ft_sensor.tail<3>() + pm_.ft_origin_PF.cross(h.head<3>());
    if (h.head<3>().norm() > cfg_.limits.ft_max_force_N || h.tail<3>().norm() > cfg_.limits.ft_max_moment_Nm) {
      o.flags |= kFlagFtOverLimit;
      ++counters_.ft_over_limit;
    } else {
      h_a_PF = h;
      last_h_a_PF_ = h;
    }
  }

  // 4. The contact set: a set the cycle cannot use is counted and treated as none.
  const haptics::ContactSet* set = in.contact_set;
  if (set != nullptr && !set_is_sane(*set)) {
    set = nullptr;
    o.flags |= kFlagContactRejected;
    ++counters_.contact_rejected;
  }

  // 5. Haptics: selection, FOP, HDR, hybrid law (5), passivity.
  haptics::PlatformState st;
  st.p_G = last_good_.p;
  st.Q = Q;
  st.v_G = twist.head<3>();
  st.w_G = twist.tail<3>();
  st.a_G = accel.head<3>();
  st.dw_G = accel.tail<3>();
  st.h_a_PF = h_a_PF;
  Vec6 twist_d = in.twist_d_G;
  if (!twist_d.allFinite()) twist_d.setZero();
  const haptics::FootCycleOutput& hc = foot_.step(in.now_s, set, st, twist_d, dt);
  Wrench h_o = hc.h_o_cm_G;
  const Mat6 Qo = haptics::block_rotation(Q);
  const Wrench h_a_G = Qo * h_a_PF;

  // 6. The safety hold: a PD on the pose of the moment, against the foot's measured action,
  // blended in from the last haptic output (no step).
  const auto pd_toward = [&](const Pose& target) {
    Wrench pd;
    pd.head<3>() = cfg_.hold_kp_N_m * (target.p - last_good_.p) - cfg_.hold_kd_N_s_m * twist.head<3>();
    pd.tail<3>() =
        cfg_.hold_kp_Nm_rad * mech::rotvec_log(target.Q * Q.transpose()) - cfg_.hold_kd_Nm_s_rad * twist.tail<3>();
    return Wrench(haptics::wrench_ft_to_cm(pd - h_a_G, Q, pm_.com_PF));
  };
  if (parked_ && h_a_PF.head<3>().norm() > cfg_.park_release_N) parked_ = false;
  if (hold_) {
    hold_t_s_ += dt;
    const double s = cfg_.hold_blend_s > 0.0 ? std::min(1.0, hold_t_s_ / cfg_.hold_blend_s) : 1.0;
    h_o = (1.0 - s) * hold_from_ + s * pd_toward(hold_pose_);
    o.flags |= kFlagHolding;
  } else if (parked_) {
    h_o = pd_toward(park_pose_);
    o.flags |= kFlagParked;
  }
  if (!h_o.allFinite()) h_o.setZero();
  bool all_free = !hold_ && !parked_;
  for (const auto c : hc.selection.classes) all_free = all_free && c == haptics::ControlClass::kNullForce;
  if (all_free) {
    const Vec3 th = mech::rotvec_log(Q);
    Wrench g = Wrench::Zero();
    g.head<3>() = -cfg_.free_damping_N_s_m * twist.head<3>();
    g.tail<3>() = -cfg_.free_damping_Nm_s_rad * twist.tail<3>();
    g(3) -= cfg_.free_level_Nm_rad * th.x();
    g(4) -= cfg_.free_level_Nm_rad * th.y();
    h_o += haptics::wrench_ft_to_cm(g, Q, pm_.com_PF);
  }

  // 7. Limits, then compensation (1)-(2): h_c = h_o - (h_wPF + h_iPF).
  limits(twist, h_a_G, dt, h_o);
  last_h_o_ = h_o;
  const Wrench h_w = mech::weight_wrench_cm(pm_);
  if (cfg_.imu_accel_filter_hz > 0.0) {
    const double alpha = 1.0 - std::exp(-2.0 * 3.14159265358979323846 * cfg_.imu_accel_filter_hz * dt);
    if (!filt_init_) {
      a_cm_filt_ = a_cm;
      omega_dot_filt_ = omega_dot;
      filt_init_ = true;
    }
    a_cm_filt_ += alpha * (a_cm - a_cm_filt_);
    omega_dot_filt_ += alpha * (omega_dot - omega_dot_filt_);
    a_cm = a_cm_filt_;
    omega_dot = omega_dot_filt_;
  }
  Wrench h_i = cfg_.inertia_compensation_scale * mech::inertia_wrench_cm(pm_, Q, a_cm, omega, omega_dot);
  if (std::isfinite(cfg_.inertia_compensation_scale_rot)) {
    h_i.tail<3>() =
        cfg_.inertia_compensation_scale_rot * mech::inertia_wrench_cm(pm_, Q, Vec3::Zero(), omega, omega_dot).tail<3>();
  }
  if (!h_i.allFinite()) h_i.setZero();
  const Wrench h_c = h_o + mech::compensation_cm(h_w, h_i);

  // 8. OTD (3) within the margin; an infeasible wrench is scaled toward the weight hold.
  mech::OtdProblem prob;
  prob.W = kin_.W_cm;
  prob.h = h_c;
  const double lo = tau_min_N_ + cfg_.otd_margin_N;
  const double hi = tau_max_N_ - cfg_.otd_margin_N;
  prob.tau_min.setConstant(lo);
  prob.tau_max.setConstant(hi);
  for (int i = 0; i < kCables; ++i) {
    if ((in.equality_cables & (1U << i)) != 0U) prob.tau_max(i) = lo;
  }
  prob.scale_from_ref = true;
  prob.h_ref = weight_hold_cm();
  const mech::OtdResult r = mech::solve_otd(prob);
  o.otd_status = r.status;
  o.otd_margin_N = r.margin_N;
  o.otd_scale = r.scale;
  bool fresh = (r.status == mech::OtdStatus::Ok || r.status == mech::OtdStatus::Scaled) && r.tau.allFinite();
  if (fresh) {
    for (int i = 0; i < kCables; ++i) {
      // The solver snaps rounding to the bounds; anything beyond that is not a solution.
      if (r.tau(i) < tau_min_N_ || r.tau(i) > tau_max_N_) fresh = false;
    }
  }
  if (fresh) {
    last_tau_N_ = r.tau;
    have_tau_ = true;
    counters_.otd_infeasible_run = 0;
    o.h_used_cm_G = r.h_used;
    if (r.status == mech::OtdStatus::Scaled) {
      o.flags |= kFlagOtdScaled;
      ++counters_.otd_scaled;
    }
  } else {
    o.flags |= kFlagOtdInfeasible;
    ++counters_.otd_infeasible;
    ++counters_.otd_infeasible_run;
    if (!have_tau_) last_tau_N_.setConstant(lo);
    o.h_used_cm_G = kin_.W_cm * last_tau_N_;
  }
  o.tau_N = last_tau_N_;
  o.tau_fresh = fresh;

  o.pose = last_good_;
  o.twist_G = twist;
  o.accel_G = accel;
  o.h_a_PF = h_a_PF;
  o.h_a_G = h_a_G;
  o.h_r_G = Qo * hc.hdr.h_r_PF;
  o.h_o_cm_G = h_o;
  o.h_c_cm_G = h_c;
  o.classes = hc.selection.classes;
  o.contact_case = hc.selection.contact_case;
  o.vem = hc.vem.state;
  o.vem_event = hc.vem.raise;
  o.load_N = -h_a_PF(2);
  return o;
}

void match_reel_bandwidth(PlatformControllerConfig& c, double reel_bandwidth_rad_s) {
  if (!std::isfinite(reel_bandwidth_rad_s) || !(reel_bandwidth_rad_s > 0.0)) return;
  const double r = std::clamp(reel_bandwidth_rad_s / kReferenceReelBandwidth_rad_s, 0.1, 1.0);
  auto& g = c.haptics.gains;
  g.kp_pos.tail<3>() *= r * r;
  g.kd_pos.tail<3>() *= r;
  g.ki_pos.tail<3>() *= r * r * r;
  const double widen = (kReferenceReelBandwidth_rad_s - reel_bandwidth_rad_s) /
                       (kReferenceReelBandwidth_rad_s - kMarginDoubledBandwidth_rad_s);
  c.otd_margin_N *= 1.0 + std::clamp(widen, 0.0, 1.0);
}

}  // namespace cdli::control
