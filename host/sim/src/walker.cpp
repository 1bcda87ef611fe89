// SPDX-License-Identifier: Apache-2.0
#include "cdli/sim/walker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace cdli::sim {

using mech::Mat3;
using mech::Pose;
using mech::Vec3;
using mech::Wrench;

namespace {

// Minimum jerk 10 s^3 - 15 s^4 + 6 s^5 and its derivative, s clamped to [0, 1].
double mj(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}
double mj_d(double s) {
  if (s <= 0.0 || s >= 1.0) return 0.0;
  return 30.0 * s * s * (1.0 - s) * (1.0 - s);
}
double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

bool finite(const Vec3& v) {
  return v.allFinite();
}

bool valid(const PlatformKinematics& k) {
  if (!finite(k.pose.p) || !k.pose.Q.allFinite() || !finite(k.v_G) || !finite(k.w_G)) return false;
  return (k.pose.Q.transpose() * k.pose.Q - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-3 &&
         k.pose.Q.determinant() > 0.0;
}

// Phases of the swing (fractions of its duration): the advance spans 84 % of the swing so that the real gait's (0.43 m
// in 0.43 s) peaks at 19 m/s^2, inside the walker's 20 m/s^2 fore-aft design box (cdli.yaml walker.max_lin_acc_m_s2).
constexpr double kAdvanceStart = 0.08;
constexpr double kAdvanceEnd = 0.92;
// Landing height re-planned with the latest terrain until this fraction, then frozen.
constexpr double kReplanUntil = 0.8;
constexpr double kReplanRate_m_s = 1.0;  // the planned landing height moves at most this fast
constexpr double kReplanTiltUntil = 0.8;
constexpr double kReplanTilt_rad_s = 1.0;  // the planned landing tilt turns at most this fast
constexpr double kMinSwing_s = 0.15;       // a swing entered with less left holds its pose
constexpr double kBeltFilter_s = 0.1;
// The swing starts at the platform's lift-off velocity v0 (carried by the belt), so the leg's
// damping does not kick it: v0 t exp(-t / tau) is added, zero at both ends, 1 cm at most.
constexpr double kLiftOffTau_s = 0.05;
// A swing held back for a riser moves back in the lab at up to this times the world's speed
// toward it (the bump's mean is 0.53 of its peak: the toe then nears the riser at a fifth of it).
constexpr double kHoldGain = 1.5;
// Over 0.15 s the bump's acceleration peaks at 3.1 kHoldGain v / kHold_s: 17 m/s^2 at the real
// gait's 0.55 m/s, inside the walker's 20 m/s^2 design box.
constexpr double kHold_s = 0.15;

}  // namespace

WalkerConfig WalkerConfig::from_machine(const mech::Machine& m) {
  WalkerConfig c;
  const mech::Aabb& ws0 = m.platform[0].ws;
  const mech::Aabb& ws1 = m.platform[1].ws;
  const Vec3 lo = ws0.lo.cwiseMax(ws1.lo);
  const Vec3 hi = ws0.hi.cwiseMin(ws1.hi);
  const Vec3 centre = 0.5 * (lo + hi);
  c.hip_G = Vec3(centre.x(), centre.y(), lo.z() + m.walker.hip_height_m);
  for (std::size_t k = 0; k < 2; ++k) c.foot_PF[k] = m.platform[k].foot_PF;
  double half_w = 0.0;
  for (const auto& p : m.platform) {
    const mech::Aabb b = p.bounds_PF();
    half_w = std::max({half_w, -b.lo.y(), b.hi.y()});
  }
  // Half the least centre distance that keeps the gap, plus 1 cm for the platforms' sway.
  const double line = std::max(m.walker.hip_half_width_m, half_w + 0.5 * m.min_platform_gap_m + 0.01);
  for (std::size_t k = 0; k < 2; ++k) c.foot_y_G[k] = centre.y() + m.platform[k].side * line;
  return c;
}

Walker::Walker(const WalkerConfig& cfg, GaitSource gait) : cfg_(cfg), gait_(std::move(gait)) {
  if (!std::isfinite(cfg_.start_loop_s)) cfg_.start_loop_s = gait_.double_support_start_s();
}

void Walker::reset() {
  st_ = {};
  rejected_ = 0;
  have_wfl_ = false;
  belt_world_ = Vec3::Zero();
  have_line_ = false;
}

Wrench Walker::impedance(const Vec3& K, const Vec3& D, const Vec3& Kr, const Vec3& Dr, const Pose& desired,
                         const Vec3& v_d, const Vec3& w_d, const PlatformKinematics& actual) {
  Wrench w;
  w.head<3>() = K.cwiseProduct(desired.p - actual.pose.p) + D.cwiseProduct(v_d - actual.v_G);
  const Vec3 rot_err = mech::rotvec_log(desired.Q * actual.pose.Q.transpose());
  w.tail<3>() = Kr.cwiseProduct(rot_err) + Dr.cwiseProduct(w_d - actual.w_G);
  return w;
}

// The lab height of the terrain under lab (x, y): solves z in (world_from_lab (x, y, z)).z =
// terrain(world x, y); exact in one pass for a yaw-only transform, a second pass for a tilt.
bool Walker::ground_lab_z(const Eigen::Isometry3d& wfl, const TerrainHeight& terrain, double x, double y,
                          double z_guess, double& z_out) {
  const Mat3 R = wfl.linear();
  if (!(R(2, 2) > 0.5)) return false;
  double z = z_guess;
  for (int pass = 0; pass < 2; ++pass) {
    const Vec3 w = wfl * Vec3(x, y, z);
    const double h = terrain(w.x(), w.y());
    if (!std::isfinite(h)) return false;
    z = (h - wfl.translation().z() - R(2, 0) * x - R(2, 1) * y) / R(2, 2);
  }
  if (!std::isfinite(z)) return false;
  z_out = z;
  return true;
}

void Walker::swing_reference(const Swing& sw, double t_s, Pose& p_d, Vec3& v_d, Vec3& w_d) {
  const double rise_end = sw.rise_end;
  const double descend_start = sw.descend_start;
  const double T = std::max(sw.t1_s - sw.t0_s, 1e-6);
  const double s = std::clamp((t_s - sw.t0_s) / T, 0.0, 1.0);
  const double a0 = std::clamp(sw.advance_start, 0.0, kAdvanceEnd - 0.1);
  const double sh = (s - a0) / (kAdvanceEnd - a0);
  const double a = mj(sh);
  const double a_d = mj_d(sh) / ((kAdvanceEnd - a0) * T);
  const Vec3 d = sw.target - sw.start.p;
  p_d.p.head<2>() = sw.start.p.head<2>() + a * d.head<2>();
  v_d.head<2>() = a_d * d.head<2>();
  const double z0 = sw.start.p.z();
  if (s < rise_end) {
    const double r = s / rise_end;
    p_d.p.z() = z0 + (sw.apex_z - z0) * mj(r);
    v_d.z() = (sw.apex_z - z0) * mj_d(r) / (rise_end * T);
  } else if (s < descend_start) {
    p_d.p.z() = sw.apex_z;
    v_d.z() = 0.0;
  } else {
    const double r = (s - descend_start) / (1.0 - descend_start);
    p_d.p.z() = sw.apex_z + (sw.target.z() - sw.apex_z) * mj(r);
    v_d.z() = (sw.target.z() - sw.apex_z) * mj_d(r) / ((1.0 - descend_start) * T);
  }
  const double tl = std::max(t_s - sw.t0_s, 0.0);
  const double e = std::exp(-tl / kLiftOffTau_s);
  p_d.p += sw.v0 * tl * e;
  v_d += sw.v0 * (1.0 - tl / kLiftOffTau_s) * e;
  if (sw.hold_s > 0.0) {
    // Held back for a riser: over hold_s the foot moves back in the lab with the bump
    // hold_v 16 u^2 (1 - u)^2 (zero velocity and slope at both ends), against the world coming
    // toward it; the advance makes up that distance, hold_v hold_s 16 / 30.
    const double u = std::min(tl / sw.hold_s, 1.0);
    const double bump = 16.0 * u * u * (1.0 - u) * (1.0 - u);
    const double area = 16.0 * u * u * u * (1.0 / 3.0 - u * (0.5 - 0.2 * u));
    const Vec3 total = sw.hold_v * (sw.hold_s * 16.0 / 30.0);
    p_d.p += sw.hold_v * (sw.hold_s * area) - a * total;
    v_d += sw.hold_v * bump - a_d * total;
  }
  // Orientation: from the lift-off one to the landing one, Q = Q0 exp(a w), world rate Q0 w a_d.
  const Vec3 rv = mech::rotvec_log(sw.start.Q.transpose() * sw.target_Q);
  p_d.Q = sw.start.Q * mech::rotvec_exp(a * rv);
  w_d = sw.start.Q * rv * a_d;
}

double Walker::riser_clearance(const Swing& sw, const mech::Aabb& sole, const Vec3& shift_now, const Vec3& belt_lab,
                               double t_s, double advance_start, bool hold) const {
  constexpr int kSamples = 24;
  double worst = std::numeric_limits<double>::infinity();
  if (sw.profile_n < 2) return worst;
  const double T = std::max(sw.t1_s - sw.t0_s, 1e-6);
  const double s_end = sw.descend_start;  // from there on the sole goes down to its tread
  const double s_now = std::clamp((t_s - sw.t0_s) / T, 0.0, 1.0);
  if (s_now >= s_end) return worst;
  Swing cand = sw;
  cand.advance_start = advance_start;
  cand.hold_s = hold ? kHold_s : 0.0;
  if (s_now <= 1e-9) cand.hold_v = Vec3(-kHoldGain * belt_lab.x(), -kHoldGain * belt_lab.y(), 0.0);
  const double riser_z = sw.lift_ground_z + cfg_.foothold_step_m;
  // The profile is in the lab of its sampling time: a lab point now is shift_now further on it
  // (the avatar's measured advance since then), and belt_lab dt more at a later time.
  auto toe_at = [&](double t, Pose& p_d) {
    Vec3 v_d;
    Vec3 w_d;
    swing_reference(cand, t, p_d, v_d, w_d);
    return p_d.p.x() + sole.hi.x() + shift_now.x() + belt_lab.x() * (t - t_s);
  };
  Pose p_d;
  const double toe_now = toe_at(sw.t0_s + T * s_now, p_d);
  for (int j = 1; j <= kSamples; ++j) {
    const double t = sw.t0_s + T * (s_now + (s_end - s_now) * j / kSamples);
    const double toe = toe_at(t, p_d);
    const double heel = toe - (sole.hi.x() - sole.lo.x());
    const int i0 = std::max(0, static_cast<int>(std::floor((heel - sw.profile_x0_m) / sw.profile_dx_m)));
    const int i1 =
        std::min(sw.profile_n - 1,
                 static_cast<int>(std::ceil((toe + cfg_.riser_margin_m - sw.profile_x0_m) / sw.profile_dx_m)) + 1);
    const double z_sole = p_d.p.z() + sole.lo.z() + shift_now.z() + belt_lab.z() * (t - t_s);
    for (int i = i0; i <= i1; ++i) {
      const double h = sw.profile_z[static_cast<std::size_t>(i)];
      if (!(h > riser_z)) continue;
      // The riser is between this sample and the one before it: at the earlier one, to be safe.
      // One the toe is already nearer than twice the margin keeps half that distance; one
      // behind the toe at lift-off is the sampling's, not a riser on the way.
      const double x_r = sw.profile_x0_m + sw.profile_dx_m * (i - 1);
      if (x_r <= toe_now) continue;
      if (x_r > toe + std::min(cfg_.riser_margin_m, 0.5 * (x_r - toe_now))) continue;
      worst = std::min(worst, z_sole - h - cfg_.riser_clearance_m);
    }
  }
  return worst;
}

void Walker::plan_advance(Swing& sw, const mech::Aabb& sole, const Eigen::Isometry3d& world_from_lab,
                          const Vec3& belt_world, double t_s) const {
  const double T = std::max(sw.t1_s - sw.t0_s, 1e-6);
  const double s_now = (t_s - sw.t0_s) / T;
  if (cfg_.riser_margin_m < 0.0 || sw.profile_n < 2 || s_now >= sw.advance_start) return;  // advancing: fixed
  const Vec3 shift_now = sw.profile_R.transpose() * (world_from_lab.translation() - sw.profile_wfl_p);
  const Vec3 belt_lab = sw.profile_R.transpose() * belt_world;
  constexpr double kStep = 0.01;
  // At lift-off the hold is chosen too; later (the advance not yet begun) the advance may only be
  // put off further, with the hold as chosen: either keeps the reference where it is, a = 0.
  const bool lift_off = s_now <= 1e-9;
  const double first = lift_off ? std::max(kAdvanceStart, s_now) : sw.advance_start;
  const int n = std::max(0, static_cast<int>((sw.rise_end - first) / kStep + 1e-9));
  double best = first;
  bool best_hold = lift_off ? false : sw.hold_s > 0.0;
  double best_margin = -std::numeric_limits<double>::infinity();
  // At lift-off first as planned, then held back with the advance put off further and further.
  for (int c = 0; c <= n + (lift_off ? 1 : 0); ++c) {
    const bool hold = lift_off ? c > 0 : sw.hold_s > 0.0;
    const double a0 = first + kStep * (lift_off ? std::max(c - 1, 0) : c);
    const double m = riser_clearance(sw, sole, shift_now, belt_lab, t_s, a0, hold);
    if (m >= 0.0) {
      best = a0;
      best_hold = hold;
      break;
    }
    if (m > best_margin + 1e-9) {  // none clears: the one that comes nearest
      best_margin = m;
      best = a0;
      best_hold = hold;
    }
  }
  sw.advance_start = best;
  if (lift_off) {
    sw.hold_s = best_hold ? kHold_s : 0.0;
    sw.hold_v = Vec3(-kHoldGain * belt_lab.x(), -kHoldGain * belt_lab.y(), 0.0);
  }
}

WalkerOutput Walker::step(double t_s, const std::array<PlatformKinematics, 2>& platforms,
                          const Eigen::Isometry3d& world_from_lab, const TerrainHeight& terrain, double dt_s) {
  WalkerOutput out;
  const bool global_bad = !std::isfinite(t_s) || !std::isfinite(dt_s) || !(dt_s > 0.0) ||
                          !world_from_lab.matrix().allFinite() || !(world_from_lab.linear()(2, 2) > 0.5) ||
                          !static_cast<bool>(terrain);
  out.intended_advance_m = std::isfinite(t_s) ? gait_.speed_m_s() * t_s : 0.0;
  const double T = gait_.period_s();
  const double u = std::isfinite(t_s) ? cfg_.start_loop_s + t_s : cfg_.start_loop_s;
  out.loop_s = std::fmod(std::fmod(u, T) + T, T);
  if (global_bad) {
    out.bad_input = true;
    for (auto& f : out.foot) f.bad_input = true;
    ++rejected_;
    return out;
  }
  out.hip_world = world_from_lab * cfg_.hip_G;
  // The avatar's velocity in the world (the belt), for predicting where a swing lands.
  if (have_wfl_ && t_s > wfl_t_s_) {
    const Vec3 v = (world_from_lab.translation() - wfl_prev_) / (t_s - wfl_t_s_);
    const double a = std::min(1.0, (t_s - wfl_t_s_) / kBeltFilter_s);
    belt_world_ += a * (v - belt_world_);
  }
  wfl_prev_ = world_from_lab.translation();
  wfl_t_s_ = t_s;
  have_wfl_ = true;

  // The sideways step back toward the start line, in the lab.
  const Mat3& Rw = world_from_lab.linear();
  if (!have_line_) {
    have_line_ = true;
    line_p_ = out.hip_world;
    line_yaw_ = std::atan2(Rw(1, 0), Rw(0, 0));
  }
  Vec3 step_back_G = Vec3::Zero();
  if (cfg_.steer_gain > 0.0 && cfg_.steer_max_m > 0.0) {
    const Vec3 off = out.hip_world - line_p_;
    const Vec3 left_W(-std::sin(line_yaw_), std::cos(line_yaw_), 0.0);
    const double lateral = left_W.dot(off);  // > 0: left of the line
    const double s = std::clamp(-cfg_.steer_gain * lateral, -cfg_.steer_max_m, cfg_.steer_max_m);
    step_back_G = Rw.transpose() * (left_W * s);
    step_back_G.z() = 0.0;
  }
  const double ramp = cfg_.start_ramp_s > 0.0 ? smoothstep(t_s / cfg_.start_ramp_s) : 1.0;
  const Mat3 R_lab_from_world = world_from_lab.linear().transpose();
  bool any_bad = false;
  for (std::size_t k = 0; k < 2; ++k) {
    const int foot = static_cast<int>(k);
    FootOutput& fo = out.foot[k];
    const PlatformKinematics& pk = platforms[k];
    if (!valid(pk)) {
      fo.bad_input = true;
      any_bad = true;
      continue;
    }
    FootState& fs = st_[k];
    const GaitPhase ph = gait_.phase(foot, u);
    fo.stance = ph.stance;
    fo.phase_since_s = ph.since_s;
    fo.phase_duration_s = ph.duration_s;
    const double remaining = ph.duration_s - ph.since_s;
    // Expected ground under the foot.
    double ground = fs.last_ground_z;
    if (ground_lab_z(world_from_lab, terrain, pk.pose.p.x(), pk.pose.p.y(), pk.pose.p.z(), ground)) {
      fs.last_ground_z = ground;
    } else {
      ground = fs.initialised ? fs.last_ground_z : pk.pose.p.z();
      fo.terrain_held = true;
    }
    // The sole's corners, tilted as the platform is, in the lab relative to the F/T origin.
    const mech::Aabb& sole = cfg_.foot_PF[k];
    auto corner = [&sole](int c) {
      return Vec3((c & 1) != 0 ? sole.hi.x() : sole.lo.x(), (c & 2) != 0 ? sole.hi.y() : sole.lo.y(), sole.lo.z());
    };
    // The height of the F/T origin at which the sole, at (x, y) with orientation Q, rests on the
    // ground: the highest of the ground under its centre and corners, each less the corner's
    // height below the origin (a tilted sole rests on its lowest corner; a convex kink, the top
    // of a slope, holds the sole up off the centre's ground).
    // below_m: only ground at most this far above the given height counts (the sole's own, in
    // stance): ground higher than that is a riser the toe is against, not a ground under it.
    auto rest_z = [&](double x, double y, const Mat3& Q, double z_centre,
                      double below_m = std::numeric_limits<double>::infinity()) {
      double z = z_centre;
      for (int c = 0; c < 4; ++c) {
        const Vec3 o = Q * corner(c);
        double h = z_centre;
        if (ground_lab_z(world_from_lab, terrain, x + o.x(), y + o.y(), z_centre + o.z(), h) && h - o.z() <= below_m) {
          z = std::max(z, h - o.z());
        }
      }
      return z;
    };
    // In stance the sole stays on its tread: a toe that drifts a few cm over the next riser (the
    // platform carried back slower than the world moves) once raised the expected ground by the
    // step's 0.15 m, and the support rule pushed the loaded plate up with 390 N.
    ground = rest_z(pk.pose.p.x(), pk.pose.p.y(), pk.pose.Q, ground,
                    ph.stance && (!fs.initialised || fs.stance) ? pk.pose.p.z() + cfg_.foothold_step_m
                                                                : std::numeric_limits<double>::infinity());
    // Landing target in the lab and its ground, the world point predicted at touch-down.
    const Vec3 target_base(
        cfg_.hip_G.x() + 0.5 * gait_.speed_m_s() * gait_.stance_s(foot) + cfg_.landing_offset_m + step_back_G.x(),
        cfg_.foot_y_G[k] + step_back_G.y(), 0.0);
    Vec3 target_xy = target_base;
    if (!ph.stance && fs.swing.valid) target_xy.x() += fs.swing.foothold_dx_m;
    auto landing_z = [&](double t_left_s, double fallback, double dx = 0.0, double dy = 0.0) {
      const Vec3 shift = R_lab_from_world * (belt_world_ * std::max(t_left_s, 0.0));
      double z = fallback;
      if (!ground_lab_z(world_from_lab, terrain, target_xy.x() + shift.x() + dx, target_xy.y() + shift.y() + dy,
                        fallback, z)) {
        fo.terrain_held = true;
        return fallback;
      }
      return z;
    };
    // The sole lands flat on a slope: the incline under the sole's length and width at the landing
    // point. A height step under the sole (a stair's edge) is no incline: the foot lands level.
    auto landing_tilt = [&](double t_left_s, double z_c) {
      const double hl = 0.5 * (sole.hi.x() - sole.lo.x());
      const double hw = 0.5 * (sole.hi.y() - sole.lo.y());
      const double dzx = landing_z(t_left_s, z_c, hl, 0.0) - landing_z(t_left_s, z_c, -hl, 0.0);
      const double dzy = landing_z(t_left_s, z_c, 0.0, hw) - landing_z(t_left_s, z_c, 0.0, -hw);
      const Vec3 n = Vec3(2.0 * hl, 0.0, dzx).cross(Vec3(0.0, 2.0 * hw, dzy)).normalized();
      if (!n.allFinite() || n.z() < std::cos(cfg_.max_landing_tilt_rad)) return Mat3(Mat3::Identity());
      return Mat3(Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), n).toRotationMatrix());
    };
    // The landing height: where the sole, tilted as planned, rests at the predicted landing point.
    auto landing_height = [&](double t_left_s, double fallback, const Mat3& Q_land) {
      const Vec3 shift = R_lab_from_world * (belt_world_ * std::max(t_left_s, 0.0));
      return rest_z(target_xy.x() + shift.x(), target_xy.y() + shift.y(), Q_land, landing_z(t_left_s, fallback));
    };
    // A height step under the sole landing at lab x + dx (world point predicted t_left_s ahead):
    // any two ground samples 2 cm apart along its length (and margins), on its centre line and
    // both edges, differing by more than foothold_step_m.
    auto step_under_sole = [&](double t_left_s, double dx, double z_guess, double margin_m) {
      const Vec3 shift = R_lab_from_world * (belt_world_ * std::max(t_left_s, 0.0));
      const double x0 = target_base.x() + shift.x() + dx + sole.lo.x() - margin_m;
      const double x1 = target_base.x() + shift.x() + dx + sole.hi.x() + margin_m;
      constexpr double kSample_m = 0.02;
      const int n = std::clamp(static_cast<int>(std::ceil((x1 - x0) / kSample_m)), 1, 40);
      for (int e = 0; e < 3; ++e) {
        const double y = target_base.y() + shift.y() + (e == 0 ? 0.0 : (e == 1 ? sole.lo.y() : sole.hi.y()));
        double prev = 0.0;
        for (int i = 0; i <= n; ++i) {
          double h = z_guess;
          if (!ground_lab_z(world_from_lab, terrain, x0 + (x1 - x0) * i / n, y, z_guess, h)) return false;
          if (i > 0 && std::fabs(h - prev) > cfg_.foothold_step_m) return true;
          prev = h;
        }
      }
      return false;
    };
    // The ground's height under the sole's centre landing at x + dx (the tread it lands on).
    auto level_at = [&](double t_left_s, double dx, double z_guess) {
      const Vec3 shift = R_lab_from_world * (belt_world_ * std::max(t_left_s, 0.0));
      double h = z_guess;
      (void)ground_lab_z(world_from_lab, terrain, target_base.x() + shift.x() + dx, target_base.y() + shift.y(),
                         z_guess, h);
      return h;
    };
    // The shift nearest to `plan_dx` (2 cm steps, the shorter step first) that puts the sole on one
    // level; `plan_dx` itself while it still does (by keep_margin_m). Searching near the plan, not
    // near the gait's own landing, keeps a foothold from jumping to the next tread mid-swing as
    // the prediction moves.
    // keep_level: late in the swing the foot is on its way to one tread (its height is planned),
    // and a switch to the next one then hit its riser: only shifts onto the plan's level count.
    auto foothold = [&](double t_left_s, double plan_dx, double z_guess, double keep_margin_m, bool keep_level) {
      if (cfg_.foothold_max_shift_m <= 0.0 || !step_under_sole(t_left_s, plan_dx, z_guess, keep_margin_m)) {
        return plan_dx;
      }
      const double plan_level = level_at(t_left_s, plan_dx, z_guess);
      const double lim = cfg_.foothold_max_shift_m;
      const int n = static_cast<int>(2.0 * lim / 0.02 + 1e-9);
      for (int i = 1; i <= n; ++i) {
        for (int sgn = -1; sgn <= 1; sgn += 2) {
          const double dx = plan_dx + sgn * 0.02 * i;
          if (std::fabs(dx) > lim + 1e-9) continue;
          if (keep_level && std::fabs(level_at(t_left_s, dx, z_guess) - plan_level) > cfg_.foothold_step_m) continue;
          if (!step_under_sole(t_left_s, dx, z_guess, cfg_.foothold_margin_m)) return dx;
        }
      }
      return plan_dx;  // no level foothold within reach: step where planned
    };
    if (!fs.initialised || ph.stance != fs.stance) {
      fs.switch_t_s = fs.initialised ? t_s : -1e9;
      fs.from = fs.last_out;
      fs.switch_law_pending = true;
      fs.stance = ph.stance;
      fs.initialised = true;
      if (!ph.stance) {
        Swing& sw = fs.swing;
        sw.t0_s = t_s;
        sw.t1_s = t_s + remaining;
        sw.start = pk.pose;
        sw.v0 = pk.v_G;
        sw.foothold_dx_m = 0.0;
        sw.foothold_plan_dx_m = 0.0;
        if (remaining >= kMinSwing_s) {
          sw.foothold_dx_m = foothold(remaining, 0.0, ground, cfg_.foothold_margin_m, false);
          sw.foothold_plan_dx_m = sw.foothold_dx_m;
          target_xy.x() = target_base.x() + sw.foothold_dx_m;
          const double zc = landing_z(remaining, ground);
          sw.target_Q = landing_tilt(remaining, zc);
          sw.target = Vec3(target_xy.x(), target_xy.y(), landing_height(remaining, zc, sw.target_Q));
        } else {
          sw.target = pk.pose.p;  // too late to step: hold
          sw.target_Q = Mat3::Identity();
        }
        sw.apex_z = std::max(sw.start.p.z(), sw.target.z()) + (remaining >= kMinSwing_s ? cfg_.clearance_m : 0.0);
        sw.valid = true;
        sw.advance_start = kAdvanceStart;
        // A high rise (a stair up) takes longer: its minimum-jerk peak speed is 1.875 h / t_rise,
        // and at the default 35 % a 0.25 m rise peaked at 3.1 m/s, the reels' cable-speed limit.
        sw.rise_end = cfg_.swing_rise_end;
        sw.descend_start = cfg_.swing_descend_start;
        if (remaining >= kMinSwing_s && cfg_.max_rise_speed_m_s > 0.0) {
          const double need = 1.875 * (sw.apex_z - sw.start.p.z()) / (cfg_.max_rise_speed_m_s * remaining);
          sw.rise_end = std::clamp(need, cfg_.swing_rise_end, cfg_.swing_rise_end_max);
          sw.descend_start =
              std::max(cfg_.swing_descend_start, sw.rise_end + (cfg_.swing_descend_start - cfg_.swing_rise_end));
          sw.descend_start = std::min(sw.descend_start, 0.85);
        }
        // The ground along the foot's line, from behind the heel to beyond the farthest toe the
        // swing can reach in the world (a foothold's shift and the belt's advance over the swing).
        sw.hold_s = 0.0;
        sw.lift_ground_z = ground;
        sw.profile_n = 0;
        sw.profile_wfl_p = world_from_lab.translation();
        sw.profile_R = world_from_lab.linear();
        if (remaining >= kMinSwing_s && cfg_.riser_margin_m >= 0.0) {
          const double reach = std::fabs((R_lab_from_world * belt_world_).x()) * remaining;
          sw.profile_x0_m = std::min(sw.start.p.x(), sw.target.x()) + sole.lo.x() - 0.05;
          const double x1 = std::max(sw.start.p.x(), sw.target.x()) + cfg_.foothold_max_shift_m + sole.hi.x() +
                            cfg_.riser_margin_m + reach + 0.05;
          const int n =
              std::clamp(static_cast<int>(std::ceil((x1 - sw.profile_x0_m) / 0.01)) + 1, 2, Swing::kProfileMax);
          sw.profile_dx_m = (x1 - sw.profile_x0_m) / (n - 1);
          for (int i = 0; i < n; ++i) {
            double h = -std::numeric_limits<double>::infinity();
            if (!ground_lab_z(world_from_lab, terrain, sw.profile_x0_m + sw.profile_dx_m * i, sw.start.p.y(),
                              sw.start.p.z(), h)) {
              h = -std::numeric_limits<double>::infinity();  // no ground: no riser there
            }
            sw.profile_z[static_cast<std::size_t>(i)] = h;
          }
          sw.profile_n = n;
          plan_advance(sw, sole, world_from_lab, belt_world_, t_s);
        }
      }
    }
    // Re-plan the landing height with the newest terrain during the first half of the swing.
    if (!ph.stance && fs.swing.valid && remaining >= 0.0 &&
        (t_s - fs.swing.t0_s) < kReplanUntil * (fs.swing.t1_s - fs.swing.t0_s) &&
        fs.swing.t1_s - fs.swing.t0_s >= kMinSwing_s) {
      Swing& sw = fs.swing;
      // The foothold follows the newest prediction of the landing point too, at the height's
      // rate, so that the reference does not jump.
      const bool keep_level = (t_s - sw.t0_s) > cfg_.foothold_switch_until * (sw.t1_s - sw.t0_s);
      sw.foothold_plan_dx_m =
          foothold(remaining, sw.foothold_plan_dx_m, sw.target.z(), cfg_.foothold_keep_margin_m, keep_level);
      const double dx_step = kReplanRate_m_s * dt_s;
      sw.foothold_dx_m += std::clamp(sw.foothold_plan_dx_m - sw.foothold_dx_m, -dx_step, dx_step);
      target_xy.x() = target_base.x() + sw.foothold_dx_m;
      sw.target.x() = target_xy.x();
      const double z_new = landing_height(remaining, sw.target.z(), sw.target_Q);
      const double step = kReplanRate_m_s * dt_s;
      sw.target.z() += std::clamp(z_new - sw.target.z(), -step, step);
      sw.apex_z = std::max(sw.start.p.z(), sw.target.z()) + cfg_.clearance_m;
      plan_advance(sw, sole, world_from_lab, belt_world_, t_s);
    }
    // The landing tilt follows the newest prediction of the landing point for most of the swing
    // (at lift-off the point is a belt's prediction 0.4 s ahead, and a slope's foot is a seam),
    // rate-limited so that the reference's orientation does not jump.
    if (!ph.stance && fs.swing.valid && remaining >= 0.0 &&
        (t_s - fs.swing.t0_s) < kReplanTiltUntil * (fs.swing.t1_s - fs.swing.t0_s) &&
        fs.swing.t1_s - fs.swing.t0_s >= kMinSwing_s) {
      Swing& sw = fs.swing;
      const Vec3 d = mech::rotvec_log(landing_tilt(remaining, sw.target.z()) * sw.target_Q.transpose());
      const double step = kReplanTilt_rad_s * dt_s;
      const double dn = d.norm();
      const Vec3 turn = dn > step ? Vec3(d * (step / dn)) : d;
      sw.target_Q = mech::rotvec_exp(turn) * sw.target_Q;
    }
    // The stance law: the gait wrench, blended into the support impedance when sinking.
    const Wrench h_PF = gait_.h_a_PF(foot, u);
    Wrench gait_G;
    gait_G.head<3>() = pk.pose.Q * h_PF.head<3>();
    gait_G.tail<3>() = pk.pose.Q * h_PF.tail<3>();
    gait_G *= cfg_.wrench_scale * ramp;
    const double sink = ground - pk.pose.p.z();
    const double span = std::max(cfg_.sink_full_m - cfg_.sink_start_m, 1e-6);
    const double support = std::clamp(1.0 - (sink - cfg_.sink_start_m) / span, 0.0, 1.0);
    // The leg unloads when the sole is above the ground it rests on (the walker pushes on air).
    const double lift = pk.pose.p.z() - ground;
    const double push_N = std::max(-gait_G(2), 1.0);
    const double contact =
        std::clamp(1.0 - cfg_.leg_K_N_m * std::max(lift - cfg_.leg_contact_tol_m, 0.0) / push_N, 0.0, 1.0);
    Wrench stance_law = (support * contact) * gait_G;
    stance_law(2) += (1.0 - support) * (cfg_.stance_K_N_m * sink - cfg_.stance_D_N_s_m * pk.v_G.z());
    // The swing law: the leg impedance on the swing reference.
    Wrench swing_law = Wrench::Zero();
    Pose p_d = pk.pose;
    Vec3 v_d = Vec3::Zero();
    Vec3 w_d = Vec3::Zero();
    if (fs.swing.valid) {
      swing_reference(fs.swing, t_s, p_d, v_d, w_d);
      swing_law = impedance(cfg_.swing_K_N_m, cfg_.swing_D_N_s_m, cfg_.swing_K_Nm_rad, cfg_.swing_D_Nm_s_rad, p_d, v_d,
                            w_d, pk);
    }
    const Wrench& now_law = ph.stance ? stance_law : swing_law;
    const double b = cfg_.transition_s > 0.0 ? smoothstep((t_s - fs.switch_t_s) / cfg_.transition_s) : 1.0;
    // The new law plus the fading offset between the old phase's last wrench and the new law at
    // the switch: continuous at the switch, and the new law's own rate of change is kept.
    if (fs.switch_law_pending) {
      fs.from -= now_law;
      fs.switch_law_pending = false;
    }
    fo.wrench_G = now_law + (1.0 - b) * fs.from;
    fs.last_out = fo.wrench_G;
    fo.gait_wrench_G = ph.stance ? gait_G : Wrench::Zero();
    fo.support = ph.stance ? support : 1.0;
    fo.leg_contact = ph.stance ? contact : 1.0;
    if (ph.stance) {
      fo.desired.p = Vec3(pk.pose.p.x(), pk.pose.p.y(), ground);
      fo.desired.Q = pk.pose.Q;
      fo.v_desired_G = Vec3(pk.v_G.x(), pk.v_G.y(), 0.0);
      fo.w_desired_G = Vec3::Zero();
      fo.ground_z_G = ground;
    } else {
      fo.desired = p_d;
      fo.v_desired_G = v_d;
      fo.w_desired_G = w_d;
      fo.ground_z_G = fs.swing.target.z();
      fo.foothold_dx_m = fs.swing.foothold_dx_m;
    }
  }
  if (any_bad) {
    out.bad_input = true;
    ++rejected_;
  }
  return out;
}

}  // namespace cdli::sim
