// SPDX-License-Identifier: Apache-2.0
#include "cdli/sim/machine_plant.hpp"

#include <algorithm>
#include <cmath>

namespace cdli::sim {

namespace {
plant::ReelPlantParams reel_params(const mech::Machine& m, const PlantOptions& opt, std::size_t i) {
  plant::ReelPlantParams p{};
  p.drum_radius_m = m.reel.drum_radius_m;
  p.gear_ratio = m.reel.gear_ratio;
  p.gear_efficiency = m.reel.gear_efficiency;
  p.drum_inertia_kgm2 = m.reel.drum_inertia_kgm2;
  p.cable_EA_N = m.reel.cable_EA_N;
  p.cable_damping_s = opt.cable_damping ? m.reel.damping_s : 0.0;
  if (!opt.reel_friction) {
    p.coulomb_friction_Nm = 0.0;
    p.static_friction_Nm = 0.0;
    p.viscous_friction_NmsPerRad = 0.0;
  }
  if (!opt.sensor_noise) {
    p.adc_noise_rms_N = 0.0;
  }
  p.encoder_counter_bits = 32U;
  // 20 us reel substeps (5 per platform step) instead of the reel model's 10 us default: the reel
  // on its stiffest cable of this machine (0.5 m, 300 kN/m on 9.2 kg) is 181 rad/s, so omega h =
  // 0.004 and the symplectic step's phase error (omega h)^2 / 24 is 6e-7 per radian (2e-5 even at
  // the 0.05 m length floor); the stick/slip switching is resolved to 20 us, ten per firmware
  // period; the current loop is integrated exactly. Half the substeps is half the plant's cost
  // (the SIL's 10x real-time target, docs/sil.md).
  p.max_substep_s = 2.0e-5;
  // Each reel its own noise stream, reproducible from the run's seed.
  p.noise_seed = (opt.seed * 0x9E3779B97F4A7C15ULL) ^ (0xD1B54A32D192ED03ULL * (i + 1U));
  return p;
}
}  // namespace

MachinePlant::MachinePlant(const mech::Machine& machine, const PlantOptions& opt)
    : m_{machine}, opt_{opt}, rng_{opt.seed * 0xA0761D6478BD642FULL + 1U} {
  constexpr std::size_t kReels = 2U * static_cast<std::size_t>(kCables);
  reels_.reserve(kReels);
  mean_tension_N_.assign(kReels, 0.0);
  for (std::size_t i = 0U; i < kReels; ++i) {
    reels_.emplace_back(reel_params(machine, opt, i));
  }
  for (int k = 0; k < 2; ++k) {
    foot_G_[static_cast<std::size_t>(k)].setZero();
    last_acc_cm_[static_cast<std::size_t>(k)].setZero();
    reset(k, machine.platform[static_cast<std::size_t>(k)].home, 100.0);
  }
}

Vec3 MachinePlant::com_G(int k) const {
  const auto& s = st_[static_cast<std::size_t>(k)];
  return s.p + s.Q * m_.platform[static_cast<std::size_t>(k)].com_PF;
}

Pose MachinePlant::pose(int k) const {
  const auto& s = st_[static_cast<std::size_t>(k)];
  return Pose{s.p, s.Q};
}

double MachinePlant::cable_length_m(int k, int j) const {
  const auto& pm = m_.platform[static_cast<std::size_t>(k)];
  const auto& s = st_[static_cast<std::size_t>(k)];
  const auto jj = static_cast<std::size_t>(j);
  return (pm.anchor[jj] - (s.p + s.Q * pm.attach_PF[jj])).norm();
}

void MachinePlant::reset(int k, const Pose& pose, double tension_N) {
  auto& s = st_[static_cast<std::size_t>(k)];
  s.p = pose.p;
  s.Q = pose.Q;
  s.v_cm.setZero();
  s.w.setZero();
  for (int j = 0; j < kCables; ++j) {
    reels_[idx(k, j)].reset(cable_length_m(k, j), tension_N);
  }
}

void MachinePlant::set_current_A(int k, int j, double current_A) {
  reels_[idx(k, j)].set_current_command_A(current_A);
}
void MachinePlant::set_brake(int k, int j, bool engaged) {
  reels_[idx(k, j)].set_brake(engaged);
}
void MachinePlant::set_foot_wrench(int k, const Wrench& wrench_G) {
  foot_G_[static_cast<std::size_t>(k)] = wrench_G;
}

Wrench MachinePlant::cable_wrench_cm(int k) const {
  const auto& pm = m_.platform[static_cast<std::size_t>(k)];
  const auto& s = st_[static_cast<std::size_t>(k)];
  const Vec3 c = com_G(k);
  Wrench w = Wrench::Zero();
  for (int j = 0; j < kCables; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    const Vec3 b = s.p + s.Q * pm.attach_PF[jj];
    const Vec3 u = (pm.anchor[jj] - b).normalized();
    const Vec3 f = reels_[idx(k, j)].tension_N() * u;
    w.head<3>() += f;
    w.tail<3>() += (b - c).cross(f);
  }
  return w;
}

void MachinePlant::step() {
  const double h = opt_.step_s;
  for (int k = 0; k < 2; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const auto& pm = m_.platform[kk];
    auto& s = st_[kk];
    const Vec3 c = com_G(k);
    // The reels first: each cable's far end is the attachment point, moving with the platform.
    // The platform then takes each cable's mean tension over the step, so that the impulse it
    // receives is the one the cable gave the reel (momentum-consistent coupling: without it the
    // slack-taut transitions of a free platform leak ~0.7 %/s of energy at 10 kHz).
    // Each cable's attachment point and unit vector toward its anchor, once per step: the reel
    // needs the distance and its rate, the platform the direction of the pull.
    std::array<Vec3, kCables> b_G{};
    std::array<Vec3, kCables> u_G{};
    for (int j = 0; j < kCables; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const Vec3 b = s.p + s.Q * pm.attach_PF[jj];
      const Vec3 ab = b - pm.anchor[jj];
      const double d = ab.norm();
      b_G[jj] = b;
      u_G[jj] = -ab / d;
      const Vec3 vb = s.v_cm + s.w.cross(b - c);
      plant::ReelPlant& reel = reels_[idx(k, j)];
      reel.set_far_end(d, ab.dot(vb) / d);
      // One call: the reel substeps itself (max_substep_s, 10 us) and returns the mean tension.
      double mean_N = reel.tension_N();
      if (!reel.step(h, &mean_N)) mean_N = reel.tension_N();
      mean_tension_N_[idx(k, j)] = mean_N;
    }
    // Then the platform, under the cables' pull at the end of the reel step, gravity and the foot.
    Wrench w = Wrench::Zero();
    for (int j = 0; j < kCables; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const Vec3 f = mean_tension_N_[idx(k, j)] * u_G[jj];
      w.head<3>() += f;
      w.tail<3>() += (b_G[jj] - c).cross(f);
    }
    if (opt_.gravity) {
      w(2) -= pm.mass_kg * mech::kGravity_m_s2;
    }
    const Vec3 ft_G = s.p + s.Q * pm.ft_origin_PF;
    const Wrench& foot = foot_G_[kk];
    w.head<3>() += foot.head<3>();
    w.tail<3>() += foot.tail<3>() + (ft_G - c).cross(Vec3(foot.head<3>()));
    const Mat3 I_G = s.Q * pm.inertia_cm_PF * s.Q.transpose();
    const Vec3 acc = w.head<3>() / pm.mass_kg;
    const Vec3 alpha = I_G.ldlt().solve(Vec3(w.tail<3>()) - s.w.cross(I_G * s.w));
    last_acc_cm_[kk] = acc;
    // Semi-implicit Euler: velocities first, then positions with the new velocities.
    s.v_cm += h * acc;
    s.w += h * alpha;
    const Vec3 c_next = c + h * s.v_cm;
    s.Q = mech::rotvec_exp(h * s.w) * s.Q;
    // Keep Q a rotation despite rounding: one Newton-Schulz step toward the nearest rotation
    // (Q <- Q (3 I - Q^T Q) / 2; the drift per step is ~1e-16, so one step restores it to rounding,
    // at a tenth of an SVD's cost).
    s.Q = 0.5 * s.Q * (3.0 * Mat3::Identity() - s.Q.transpose() * s.Q);
    s.p = c_next - s.Q * pm.com_PF;
  }
  t_s_ += h;
}

double MachinePlant::gauss() {
  // xorshift64* and Box-Muller: deterministic for a seed.
  auto next = [this]() {
    rng_ ^= rng_ >> 12U;
    rng_ ^= rng_ << 25U;
    rng_ ^= rng_ >> 27U;
    return static_cast<double>((rng_ * 2685821657736338717ULL) >> 11U) * (1.0 / 9007199254740992.0);
  };
  const double u1 = std::max(next(), 1e-300);
  const double u2 = next();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

Wrench MachinePlant::ft_wrench_sensor(int k) {
  const auto kk = static_cast<std::size_t>(k);
  const auto& pm = m_.platform[kk];
  const auto& s = st_[kk];
  // The sensor's axes in G_g: G_PF's axes turned by the sensor mounting.
  const Mat3 R_sg = (s.Q * pm.ft_rot_PF).transpose();
  Wrench out;
  out.head<3>() = R_sg * foot_G_[kk].head<3>();
  out.tail<3>() = R_sg * foot_G_[kk].tail<3>();
  if (opt_.sensor_noise) {
    for (int i = 0; i < 3; ++i) out(i) += opt_.ft_force_noise_N * gauss();
    for (int i = 3; i < 6; ++i) out(i) += opt_.ft_moment_noise_Nm * gauss();
  }
  return out;
}

ImuSample MachinePlant::imu(int k) {
  const auto kk = static_cast<std::size_t>(k);
  const auto& pm = m_.platform[kk];
  const auto& s = st_[kk];
  const Mat3 R_ig = (s.Q * pm.imu_rot_PF).transpose();
  // The IMU sits at imu_PF, not at the centre of mass: add the rigid-body terms.
  const Vec3 r = s.Q * (pm.imu_PF - pm.com_PF);
  const Vec3 a_imu = last_acc_cm_[kk] + s.w.cross(s.w.cross(r));
  ImuSample out;
  out.specific_force_mps2 = R_ig * (a_imu + Vec3(0.0, 0.0, opt_.gravity ? mech::kGravity_m_s2 : 0.0));
  out.rate_radps = R_ig * s.w;
  if (opt_.sensor_noise) {
    for (int i = 0; i < 3; ++i) out.specific_force_mps2(i) += opt_.imu_accel_noise_mps2 * gauss();
    for (int i = 0; i < 3; ++i) out.rate_radps(i) += opt_.imu_gyro_noise_radps * gauss();
  }
  return out;
}

double MachinePlant::energy_J(int k) const {
  const auto kk = static_cast<std::size_t>(k);
  const auto& pm = m_.platform[kk];
  const auto& s = st_[kk];
  const Mat3 I_G = s.Q * pm.inertia_cm_PF * s.Q.transpose();
  double e = 0.5 * pm.mass_kg * s.v_cm.squaredNorm() + 0.5 * s.w.dot(I_G * s.w);
  if (opt_.gravity) {
    e += pm.mass_kg * mech::kGravity_m_s2 * com_G(k).z();
  }
  for (int j = 0; j < kCables; ++j) {
    e += reels_[idx(k, j)].mechanical_energy_J();
  }
  return e;
}

}  // namespace cdli::sim
