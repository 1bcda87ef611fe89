// SPDX-License-Identifier: Apache-2.0
#pragma once
// The mechanism in software: two 6-DOF platforms, each a rigid body pulled by 8 cables, each
// cable wound on its reel (cdli::plant::ReelPlant: motor, current loop, gearbox, drum, stick-slip
// friction, the elastic tension-only cable). Sensors with noise, offset and quantization: the
// reels' tension ADC and encoder, a 6-axis F/T sensor and an IMU per platform.
//
// Integration: the platforms with semi-implicit (symplectic) Euler at step_s (100 us, 10 kHz by
// default); every reel integrates its own state in 10 us substeps inside that step, with the
// cable's far end moving at the platform's rate, and the platform takes each cable's mean
// tension over the step (the impulse the reel saw). Why 10 kHz is enough: the stiffest mode is a
// platform of 3 kg on 8 cables of k = EA/L (150 kN over >= 0.5 m of cable, i.e. <= 300 kN/m
// each): omega <= sqrt(8 * 300e3 / 3) = 894 rad/s, so omega * h = 0.09 at h = 100 us, well
// inside the scheme's stability limit of 2 and with a phase error (omega h)^2 / 24 < 4e-4. The
// reel side (9.17 kg reduced mass on the same spring) is slower and is substepped anyway.

#include <array>
#include <cstdint>
#include <vector>

#include "cdli/mechanics/geometry.hpp"
#include "cdli/mechanics/types.hpp"
#include "cdli/plant/reel_plant.hpp"

namespace cdli::sim {

using mech::kCables;
using mech::Mat3;
using mech::Pose;
using mech::Vec3;
using mech::Wrench;

struct PlantOptions {
  double step_s{1.0e-4};
  bool gravity{true};
  bool sensor_noise{true};
  bool reel_friction{true};  // false: frictionless reels (the energy check)
  bool cable_damping{true};  // false: undamped cables (the energy check)
  std::uint64_t seed{1U};
  // F/T sensor (REFERENCE-MACHINE): noise 0.5 N / 0.02 N.m RMS; IMU 2 mg, 0.05 deg/s RMS.
  double ft_force_noise_N{0.5};
  double ft_moment_noise_Nm{0.02};
  double imu_accel_noise_mps2{2.0e-3 * mech::kGravity_m_s2};
  double imu_gyro_noise_radps{0.05 * 3.14159265358979323846 / 180.0};
};

struct PlatformState {
  Vec3 p{Vec3::Zero()};      // G_PF origin (the F/T origin frame's origin), G_g
  Mat3 Q{Mat3::Identity()};  // G_PF -> G_g
  Vec3 v_cm{Vec3::Zero()};   // velocity of the centre of mass, G_g
  Vec3 w{Vec3::Zero()};      // angular velocity, G_g
};

struct ImuSample {
  Vec3 specific_force_mps2{Vec3::Zero()};  // in the IMU frame
  Vec3 rate_radps{Vec3::Zero()};           // in the IMU frame
};

class MachinePlant {
 public:
  MachinePlant(const mech::Machine& machine, const PlantOptions& opt);

  // Places platform `k` at rest at `pose`, every cable straight at `tension_N` (the reels hold
  // it with their current) and the reels' encoders homed there.
  void reset(int k, const Pose& pose, double tension_N);

  // Actuators of cable j of platform k: the driver's current command and the brake.
  void set_current_A(int k, int j, double current_A);
  void set_brake(int k, int j, bool engaged);
  // The walker's action on platform k: the wrench the foot applies, in G_g, about the F/T origin.
  void set_foot_wrench(int k, const Wrench& wrench_G);

  void step();
  [[nodiscard]] double time_s() const { return t_s_; }
  [[nodiscard]] double step_s() const { return opt_.step_s; }

  [[nodiscard]] const PlatformState& state(int k) const { return st_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] Pose pose(int k) const;
  [[nodiscard]] plant::ReelPlant& reel(int k, int j) { return reels_[idx(k, j)]; }
  [[nodiscard]] const plant::ReelPlant& reel(int k, int j) const { return reels_[idx(k, j)]; }
  [[nodiscard]] double tension_N(int k, int j) const { return reels_[idx(k, j)].tension_N(); }
  // Geometric cable length (anchor to attachment) at the current pose.
  [[nodiscard]] double cable_length_m(int k, int j) const;

  // Sensors. The F/T sensor measures the foot's action on the platform in its own axes about its
  // origin; the IMU its specific force and rate in its axes.
  [[nodiscard]] Wrench ft_wrench_sensor(int k);
  [[nodiscard]] ImuSample imu(int k);
  // Total mechanical energy of platform k and its 8 reels and cables (kinetic, gravity, elastic).
  [[nodiscard]] double energy_J(int k) const;
  // The net cable wrench on platform k at the centre of mass, G_g (for tests).
  [[nodiscard]] Wrench cable_wrench_cm(int k) const;

 private:
  [[nodiscard]] static std::size_t idx(int k, int j) {
    return static_cast<std::size_t>(k) * static_cast<std::size_t>(kCables) + static_cast<std::size_t>(j);
  }
  [[nodiscard]] Vec3 com_G(int k) const;
  [[nodiscard]] double gauss();

  mech::Machine m_;
  PlantOptions opt_;
  std::vector<plant::ReelPlant> reels_;  // 16, built once in the constructor
  std::vector<double> mean_tension_N_;   // over the last step, per cable
  std::array<PlatformState, 2> st_{};
  std::array<Wrench, 2> foot_G_{};
  std::array<Vec3, 2> last_acc_cm_{};  // for the IMU
  double t_s_{0.0};
  std::uint64_t rng_;
};

}  // namespace cdli::sim
