// SPDX-License-Identifier: Apache-2.0
#pragma once
// Model of one motorized cable reel: motor with its driver's current loop, gearbox, drum,
// friction with stick-slip, the elastic cable to a moving far end, and the sensors the reel
// board reads (tension ADC, motor encoder, driver current/temperature/bus voltage).
//
// Sign convention (one coordinate for the whole reel, "paid out" positive):
//   x = paid-out length [m] = free cable between the drum exit and the attachment point when
//       unstretched; v = dx/dt > 0 while paying out.
//   d = far-end distance [m] from the drum exit to the attachment point (an input: the platform).
//   stretch e = d - x; tension T = max(0, k e + c de/dt) while e > 0, else 0 (a rope cannot push),
//       k = EA / x, c = damping_s * k (Kelvin-Voigt).
//   POSITIVE CURRENT REELS CABLE IN (decreases x, raises the tension). The encoder counts up
//   while paying out when encoder_sign = +1.
// Equation of motion, reduced to the cable with m = (J_drum + G^2 J_rotor) / r^2:
//   m dv/dt = T - (G/r) (eta Kt i) - (G/r) T_friction(omega_motor)
// eta multiplies the motor's electromagnetic torque only (a torque-proportional gear loss; the
// model does not switch it with the direction of power flow). Static balance is therefore
// T = Kt i G eta / r.
//
// Freestanding: no heap, no exceptions, no I/O; all state lives in the object.

#include <cstdint>

namespace cdli::plant {

struct ReelPlantParams {
  // Reel (REFERENCE-MACHINE.md, "Cable and reel").
  double drum_radius_m{0.030};
  double drum_inertia_kgm2{2.0e-3};
  double gear_ratio{5.0};
  double gear_efficiency{0.92};
  double torque_constant_NmPerA{0.9};
  double peak_current_A{16.0};
  double rotor_inertia_kgm2{2.5e-4};
  // Friction at the motor shaft.
  double coulomb_friction_Nm{0.08};
  double static_friction_Nm{0.10};
  double viscous_friction_NmsPerRad{2.0e-4};
  // Motor speed below which the shaft may stick (Karnopp band), rad/s at the motor.
  double stick_speed_radps{1.0e-3};
  // Driver current loop: first order.
  double current_loop_bandwidth_Hz{2000.0};
  // Cable.
  double cable_EA_N{150.0e3};
  double cable_damping_s{2.0e-4};
  // Stiffness is evaluated at no less than this free length (a reel never pays in past it).
  double min_free_length_m{0.05};
  // Tension sensor and its ADC.
  double adc_full_scale_N{3000.0};
  std::uint16_t adc_max_counts{4095U};
  double adc_noise_rms_N{1.5};
  double adc_offset_N{0.0};  // the sensor's zero error, up to +/-10 N on the reference machine
  // Encoder on the motor.
  std::uint32_t encoder_counts_per_rev{16384U};
  std::uint8_t encoder_counter_bits{16U};  // 16 or 32: the hardware counter wraps at 2^bits
  std::int8_t encoder_sign{1};             // +1: counts increase while paying out
  std::uint32_t encoder_initial_count{0U};
  // Driver outputs.
  double bus_voltage_V{320.0};
  double ambient_temperature_C{25.0};
  double thermal_rise_CPerA2{0.25};  // steady-state rise per A^2 of current (so 64 C at 16 A)
  double thermal_time_constant_s{60.0};
  // Integration substep ceiling; see step().
  double max_substep_s{10.0e-6};
  std::uint64_t noise_seed{0x9E3779B97F4A7C15ULL};
};

class ReelPlant {
 public:
  explicit ReelPlant(const ReelPlantParams& params);

  // Places the reel at rest with the far end at far_end_m and the cable at tension_N (0 for a
  // cable exactly straight), with the current already holding that tension; the encoder is homed
  // here (it reads encoder_initial_count).
  void reset(double far_end_m, double tension_N);

  void set_current_command_A(double current_A);
  // The platform motion at the attachment point; the rate is held until the next call.
  void set_far_end(double distance_m, double rate_mps);

  // Advances dt_s (<= 1 s; larger or non-finite values are ignored and return false). With
  // mean_tension_N, also the mean of the cable tension over the internal substeps (what a body at
  // the far end received over dt_s: the momentum-consistent coupling of a platform step).
  bool step(double dt_s, double* mean_tension_N = nullptr);

  // Outputs the board reads.
  [[nodiscard]] std::uint16_t adc_counts();  // draws a new noise sample each call
  [[nodiscard]] std::uint32_t encoder_count() const;
  [[nodiscard]] double measured_current_A() const { return current_A_; }
  [[nodiscard]] double temperature_C() const { return temperature_C_; }
  [[nodiscard]] double bus_voltage_V() const { return bus_voltage_V_; }

  // Truth, for the tests and the simulator.
  [[nodiscard]] double tension_N() const { return tension_N_; }
  [[nodiscard]] double paid_out_m() const { return x_m_; }
  [[nodiscard]] double cable_speed_mps() const { return v_mps_; }  // paid out positive
  [[nodiscard]] double drum_speed_radps() const { return v_mps_ / p_.drum_radius_m; }
  [[nodiscard]] double far_end_m() const { return far_end_m_; }
  [[nodiscard]] double far_end_rate_mps() const { return far_end_rate_mps_; }
  [[nodiscard]] bool stuck() const { return stuck_; }
  [[nodiscard]] double reduced_mass_kg() const { return mass_kg_; }
  // Kinetic energy of the reel plus the elastic energy of the cable (exact for k = EA/x).
  [[nodiscard]] double mechanical_energy_J() const;
  [[nodiscard]] const ReelPlantParams& params() const { return p_; }

  // Fault injection.
  // The spring brake on the motor shaft (engaged = the drum cannot turn).
  void set_brake(bool engaged) { brake_engaged_ = engaged; }
  [[nodiscard]] bool brake_engaged() const { return brake_engaged_; }
  void cut_cable() { cut_ = true; }
  void freeze_adc(bool on);  // the ADC keeps returning the last conversion
  enum class AdcRail : std::uint8_t { kNone = 0U, kLow, kHigh };
  void force_adc_rail(AdcRail rail) { rail_ = rail; }
  void encoder_jump(std::int32_t counts) { encoder_jump_counts_ += counts; }
  void set_bus_voltage_V(double v) { bus_voltage_V_ = v; }

 private:
  [[nodiscard]] double cable_tension(double x_m, double v_mps, double d_m, double d_rate_mps) const;
  void substep(double h_s, double current_alpha, bool tension_current);
  [[nodiscard]] double gaussian();
  [[nodiscard]] std::uint64_t next_random();

  ReelPlantParams p_;
  double mass_kg_;
  double force_per_A_;   // reel-in force at the cable per ampere (G eta Kt / r)
  double force_per_Nm_;  // force at the cable per N*m at the motor (G / r)
  double motor_radps_per_mps_;
  double x_m_{0.0};
  double v_mps_{0.0};
  double home_m_{0.0};
  double far_end_m_{0.0};
  double far_end_rate_mps_{0.0};
  double current_cmd_A_{0.0};
  double current_A_{0.0};
  double tension_N_{0.0};
  double temperature_C_;
  double bus_voltage_V_;
  bool stuck_{true};
  bool brake_engaged_{false};
  bool cut_{false};
  bool adc_frozen_{false};
  AdcRail rail_{AdcRail::kNone};
  std::uint16_t last_adc_{0U};
  std::int64_t encoder_jump_counts_{0};
  std::uint64_t rng_;
  // The exponentials of the last step length (a platform calls with the same dt every time).
  double cached_h_s_{-1.0};
  double cached_alpha_{0.0};
  double cached_dt_s_{-1.0};
  double cached_thermal_{0.0};
};

}  // namespace cdli::plant
