// SPDX-License-Identifier: Apache-2.0
// The reel plant model against physics worked out by hand: energy, static balance, slack, the
// encoder's wrap, and the fault hooks.
#include <cmath>
#include <cstdint>

#include "cdli/plant/reel_plant.hpp"
#include "fwtest.hpp"

namespace {

using cdli::plant::ReelPlant;
using cdli::plant::ReelPlantParams;

ReelPlantParams lossless() {
  ReelPlantParams p{};
  p.coulomb_friction_Nm = 0.0;
  p.static_friction_Nm = 0.0;
  p.viscous_friction_NmsPerRad = 0.0;
  p.cable_damping_s = 0.0;
  return p;
}

double force_per_A(const ReelPlantParams& p) {
  return p.torque_constant_NmPerA * p.gear_ratio * p.gear_efficiency / p.drum_radius_m;
}

}  // namespace

// No friction, no damping: released from 600 N against a current holding 400 N, the reel and cable
// oscillate (taut throughout, 200-600 N) and the energy, with the motor's constant force as a
// potential, stays put.
FWTEST(ReelPlant, EnergyConservedWithoutLosses) {
  const ReelPlantParams p = lossless();
  ReelPlant reel(p);
  reel.reset(1.0, 600.0);
  const double hold_A = 400.0 / force_per_A(p);
  reel.set_current_command_A(hold_A);
  for (std::uint32_t k = 0U; k < 25U; ++k) {  // 5 ms: the current loop settles to 1e-11
    (void)reel.step(2.0e-4);
  }
  const double motor_N = force_per_A(p) * reel.measured_current_A();
  const double e0 = reel.mechanical_energy_J() + motor_N * reel.paid_out_m();
  double worst = 0.0;
  double t_min = 1e9;
  double t_max = 0.0;
  for (std::uint32_t k = 0U; k < 10000U; ++k) {  // 2 s, ~35 oscillations
    FW_ASSERT(reel.step(2.0e-4));
    const double e = reel.mechanical_energy_J() + motor_N * reel.paid_out_m();
    const double rel = std::fabs(e - e0) / e0;
    worst = (rel > worst) ? rel : worst;
    t_min = (reel.tension_N() < t_min) ? reel.tension_N() : t_min;
    t_max = (reel.tension_N() > t_max) ? reel.tension_N() : t_max;
  }
  FW_NOTE("plant_energy_drift_rel", worst);
  FW_EXPECT_LE(worst, 1.0e-3);
  FW_EXPECT_NEAR(t_min, 200.0, 5.0);
  FW_EXPECT_NEAR(t_max, 600.0, 5.0);
}

// The oscillation period is that of m on k = EA/L (the model is the physics it claims).
FWTEST(ReelPlant, NaturalFrequencyMatchesMassAndStiffness) {
  const ReelPlantParams p = lossless();
  ReelPlant reel(p);
  reel.reset(1.5, 500.0);
  reel.set_current_command_A(450.0 / force_per_A(p));
  double last = reel.tension_N();
  std::uint32_t crossings = 0U;
  double first_t = 0.0;
  double last_t = 0.0;
  const double dt = 1.0e-5;
  for (std::uint32_t k = 1U; k <= 100000U; ++k) {  // 1 s
    (void)reel.step(dt);
    const double t = reel.tension_N();
    if ((last < 450.0) && (t >= 450.0)) {
      if (crossings == 0U) {
        first_t = static_cast<double>(k) * dt;
      }
      last_t = static_cast<double>(k) * dt;
      ++crossings;
    }
    last = t;
  }
  FW_ASSERT(crossings >= 3U);
  const double period_s = (last_t - first_t) / static_cast<double>(crossings - 1U);
  const double k_Npm = p.cable_EA_N / reel.paid_out_m();
  const double expected_s = 2.0 * 3.14159265358979 * std::sqrt(reel.reduced_mass_kg() / k_Npm);
  FW_NOTE("plant_period_L1.5_ms", period_s * 1e3);
  FW_EXPECT_NEAR(reel.reduced_mass_kg(), (2.0e-3 + 25.0 * 2.5e-4) / (0.03 * 0.03), 1e-9);
  FW_EXPECT_NEAR(period_s, expected_s, 0.01 * expected_s);
}

// Static balance: a current i held against a fixed far end settles at T = Kt i G eta / r.
FWTEST(ReelPlant, StaticEquilibriumTensionFromCurrent) {
  ReelPlantParams p{};
  p.coulomb_friction_Nm = 0.0;  // with stiction the reel may stop anywhere inside +/-17 N
  p.static_friction_Nm = 0.0;
  ReelPlant reel(p);
  reel.reset(2.0, 100.0);
  const double i_A = 5.0;
  reel.set_current_command_A(i_A);
  for (std::uint32_t k = 0U; k < 20000U; ++k) {  // 20 s: the viscous + cable damping settle it
    (void)reel.step(1.0e-3);
  }
  const double expected_N = 0.9 * i_A * 5.0 * 0.92 / 0.030;  // 690 N
  FW_NOTE("plant_static_tension_at_5A_N", reel.tension_N());
  FW_EXPECT_NEAR(reel.tension_N(), expected_N, 0.5);
  FW_EXPECT_NEAR(reel.cable_speed_mps(), 0.0, 1e-4);
}

// With stick-slip friction the reel holds anywhere the static band allows: |T - K_F i| <= G Ts / r.
FWTEST(ReelPlant, StictionHoldsWithinTheStaticBand) {
  const ReelPlantParams p{};
  ReelPlant reel(p);
  reel.reset(2.0, 300.0);
  const double hold_A = 300.0 / force_per_A(p);
  const double band_N = p.gear_ratio * p.static_friction_Nm / p.drum_radius_m;  // 16.7 N
  // A current change inside the band does not move the reel.
  reel.set_current_command_A(hold_A + 0.9 * band_N / force_per_A(p));
  for (std::uint32_t k = 0U; k < 100U; ++k) {
    (void)reel.step(1.0e-3);
  }
  FW_EXPECT(reel.stuck());
  FW_EXPECT_NEAR(reel.tension_N(), 300.0, 1e-6);
  // Beyond it, the reel breaks away and settles inside the band around the new balance.
  reel.set_current_command_A(hold_A + 3.0 * band_N / force_per_A(p));
  for (std::uint32_t k = 0U; k < 5000U; ++k) {
    (void)reel.step(1.0e-3);
  }
  const double balance_N = 300.0 + 3.0 * band_N;
  FW_EXPECT(reel.stuck());
  FW_EXPECT_LE(std::fabs(reel.tension_N() - balance_N), band_N);
  FW_EXPECT(std::fabs(reel.tension_N() - 300.0) > 1.0);
}

// A rope cannot push: paid out beyond the far end, the tension is zero, also with the damping.
FWTEST(ReelPlant, SlackCableHasZeroTension) {
  const ReelPlantParams p{};
  ReelPlant reel(p);
  reel.reset(1.0, 50.0);
  reel.set_current_command_A(-2.0);  // pay out
  std::uint32_t slack_ticks = 0U;
  for (std::uint32_t k = 0U; k < 200U; ++k) {
    (void)reel.step(1.0e-3);
    FW_EXPECT(reel.tension_N() >= 0.0);
    if (reel.paid_out_m() > reel.far_end_m()) {
      ++slack_ticks;
      FW_EXPECT_EQ(reel.tension_N(), 0.0);
    }
  }
  FW_EXPECT(slack_ticks > 100U);
  // The far end moving towards the drum makes a straight cable slack at once.
  reel.reset(1.0, 0.0);
  reel.set_far_end(1.0, -1.0);
  (void)reel.step(1.0e-3);
  FW_EXPECT_EQ(reel.tension_N(), 0.0);
}

// The encoder counts 16384 per motor revolution, up while paying out, and wraps at its width.
FWTEST(ReelPlant, EncoderCountsAndWraps) {
  ReelPlantParams p = lossless();
  p.encoder_counter_bits = 16U;
  p.encoder_initial_count = 65000U;
  ReelPlant reel(p);
  reel.reset(3.0, 0.0);
  FW_EXPECT_EQ(reel.encoder_count(), 65000U);
  reel.set_current_command_A(-1.0);  // slack cable: the reel accelerates paying out
  for (std::uint32_t k = 0U; k < 100U; ++k) {
    (void)reel.step(1.0e-3);
  }
  const double moved_m = reel.paid_out_m() - 3.0;  // homed where reset() placed it
  const double counts = moved_m * 5.0 * 16384.0 / (2.0 * 3.14159265358979 * 0.03);
  FW_ASSERT(counts > 1000.0);
  const auto expected =
      static_cast<std::uint32_t>(static_cast<std::int64_t>(65000.0 + std::floor(counts + 0.5)) & 0xFFFF);
  FW_EXPECT_EQ(reel.encoder_count(), expected);
  FW_EXPECT(reel.encoder_count() < 65000U);  // it wrapped
  // 32-bit counter, counting down through zero with the opposite sign.
  ReelPlantParams q = lossless();
  q.encoder_counter_bits = 32U;
  q.encoder_sign = -1;
  q.encoder_initial_count = 10U;
  ReelPlant r2(q);
  r2.reset(3.0, 0.0);
  r2.set_current_command_A(-1.0);
  for (std::uint32_t k = 0U; k < 20U; ++k) {
    (void)r2.step(1.0e-3);
  }
  FW_EXPECT(r2.encoder_count() > 0xFFFF0000U);
}

FWTEST(ReelPlant, AdcScalesClampsAndIsDeterministic) {
  ReelPlantParams p{};
  p.adc_offset_N = 8.0;
  ReelPlant a(p);
  ReelPlant b(p);
  a.reset(2.0, 1000.0);
  b.reset(2.0, 1000.0);
  double sum = 0.0;
  double sum2 = 0.0;
  const double gain = 3000.0 / 4095.0;
  for (std::uint32_t k = 0U; k < 4000U; ++k) {
    const std::uint16_t ca = a.adc_counts();
    FW_EXPECT_EQ(ca, b.adc_counts());
    const double n = static_cast<double>(ca) * gain;
    sum += n;
    sum2 += n * n;
  }
  const double mean = sum / 4000.0;
  const double rms = std::sqrt(sum2 / 4000.0 - mean * mean);
  FW_NOTE("plant_adc_noise_rms_N", rms);
  FW_EXPECT_NEAR(mean, 1008.0, 0.2);
  FW_EXPECT_NEAR(rms, std::sqrt(1.5 * 1.5 + gain * gain / 12.0), 0.1);
  a.reset(20.0, 5000.0);  // beyond full scale
  FW_EXPECT_EQ(a.adc_counts(), 4095U);
}

FWTEST(ReelPlant, FaultHooks) {
  const ReelPlantParams p{};
  ReelPlant reel(p);
  reel.reset(2.0, 500.0);
  const std::uint16_t before = reel.adc_counts();
  FW_EXPECT(before > 600U);
  reel.freeze_adc(true);
  const std::uint16_t frozen = reel.adc_counts();
  for (std::uint32_t k = 0U; k < 10U; ++k) {
    FW_EXPECT_EQ(reel.adc_counts(), frozen);
  }
  reel.freeze_adc(false);
  reel.force_adc_rail(ReelPlant::AdcRail::kHigh);
  FW_EXPECT_EQ(reel.adc_counts(), 4095U);
  reel.force_adc_rail(ReelPlant::AdcRail::kLow);
  FW_EXPECT_EQ(reel.adc_counts(), 0U);
  reel.force_adc_rail(ReelPlant::AdcRail::kNone);
  const std::uint32_t c0 = reel.encoder_count();
  reel.encoder_jump(1000);
  FW_EXPECT_EQ(reel.encoder_count(), (c0 + 1000U) & 0xFFFFU);
  reel.cut_cable();
  (void)reel.step(1.0e-3);
  FW_EXPECT_EQ(reel.tension_N(), 0.0);
  // Cut with the holding current still on: the reel runs away reeling in.
  for (std::uint32_t k = 0U; k < 10U; ++k) {
    (void)reel.step(1.0e-3);
  }
  FW_EXPECT(reel.cable_speed_mps() < -0.5);
  FW_EXPECT(!reel.step(-1.0));
  FW_EXPECT(reel.temperature_C() >= p.ambient_temperature_C);
  FW_EXPECT_NEAR(reel.bus_voltage_V(), 320.0, 1e-9);
}
