// SPDX-License-Identifier: Apache-2.0
// The reel controller closed on the plant model: tracking through the whole stack, a cut cable
// detected within its bound with the current going to the safe state, sensor faults, and a
// property test over random setpoints and gains.
#include "cdli/protocol/protocol.hpp"
#include "fwtest.hpp"
#include "plant_rig.hpp"

using namespace cdli;
using namespace cdli::fwtest;
using protocol::ReelState;

namespace {
constexpr int kActive = static_cast<int>(ReelState::kActive);
constexpr int kFault = static_cast<int>(ReelState::kFault);

std::uint64_t g_rng = 0x9E3779B97F4A7C15ULL;
double uniform(double lo, double hi) {
  g_rng ^= g_rng >> 12U;
  g_rng ^= g_rng << 25U;
  g_rng ^= g_rng >> 27U;
  const double u = static_cast<double>((g_rng * 2685821657736338717ULL) >> 11U) * (1.0 / 9007199254740992.0);
  return lo + (hi - lo) * u;
}

// Time from the cut to the latched fault, and to the motor current reaching zero.
void cut_and_measure(std::uint32_t period_us, double& detect_s, double& safe_s) {
  PlantRig r(period_us);
  r.arm_home_track(800.0F);
  r.run_s(0.5);
  detect_s = -1.0;
  safe_s = -1.0;
  if (static_cast<int>(r.reel.state()) != kActive) return;
  r.plant.cut_cable();
  for (std::uint32_t k = 1U; k <= 20000U / period_us * 10U; ++k) {
    r.tick();
    const double t = static_cast<double>(k * period_us) * 1e-6;
    if (detect_s < 0.0 && (r.reel.faults() & protocol::kFaultCableCut) != 0U) detect_s = t;
    if (detect_s >= 0.0 && safe_s < 0.0 && !r.io.enabled() && r.io.command_A() == 0.0F && r.plant.brake_engaged()) {
      safe_s = t;
      break;
    }
  }
}
}  // namespace

FWTEST(ReelOnPlant, TracksA600NSetpointThroughTheWholeStackAt5kHz) {
  PlantRig r(200U);
  r.arm_home_track(600.0F);
  r.run_s(0.5);
  FW_EXPECT_EQ(static_cast<int>(r.reel.state()), kActive);
  FW_EXPECT_NEAR(r.plant.tension_N(), 600.0, 20.0);
  FW_EXPECT_EQ(r.reel.faults(), 0U);
}

FWTEST(ReelOnPlant, ALong3mCableAt1kHzTracksWithGainsScheduledOnItsLength) {
  // The Linux board's rate on a long cable, the far end swaying: the firmware re-derives its gains
  // from the homed length (fixed 1.5 m gains let this cable slack and snap).
  PlantRig r(1000U, 3.0);
  r.arm_home_track(300.0F);
  r.run_s(0.3);
  r.start_sway(0.05, 2.0);  // the platform starts to sway once the cable is under control
  r.run_s(0.3);
  double worst_N = 0.0;
  for (int k = 0; k < 1000; ++k) {
    r.tick();
    const double e = r.plant.tension_N() - 300.0;
    worst_N = (e > worst_N) ? e : ((-e > worst_N) ? -e : worst_N);
  }
  FW_NOTE("long_cable_1kHz_worst_error_N", worst_N);
  FW_EXPECT_EQ(static_cast<int>(r.reel.state()), kActive);
  FW_EXPECT_EQ(r.reel.faults(), 0U);
  FW_EXPECT_LE(worst_N, 60.0);
}

FWTEST(ReelOnPlant, CutCableIsDetectedWithin5msAndTheCurrentGoesToTheSafeState) {
  double detect_mcu_s = 0.0;
  double safe_mcu_s = 0.0;
  cut_and_measure(200U, detect_mcu_s, safe_mcu_s);
  double detect_linux_s = 0.0;
  double safe_linux_s = 0.0;
  cut_and_measure(1000U, detect_linux_s, safe_linux_s);
  FW_NOTE("cut_detect_5kHz_s", detect_mcu_s);
  FW_NOTE("cut_to_zero_current_and_brake_5kHz_s", safe_mcu_s);
  FW_NOTE("cut_detect_1kHz_s", detect_linux_s);
  FW_NOTE("cut_to_zero_current_and_brake_1kHz_s", safe_linux_s);
  FW_EXPECT(detect_mcu_s > 0.0);
  FW_EXPECT_LE(detect_mcu_s, 0.005);
  FW_EXPECT_LE(safe_mcu_s, 0.005);
  FW_EXPECT(detect_linux_s > 0.0);
  FW_EXPECT_LE(detect_linux_s, 0.005);
  FW_EXPECT_LE(safe_linux_s, 0.005);
}

FWTEST(ReelOnPlant, AdcAtTheHighRailIsASensorFault) {
  PlantRig r(200U);
  r.arm_home_track(300.0F);
  r.run_s(0.3);
  r.plant.force_adc_rail(plant::ReelPlant::AdcRail::kHigh);
  r.run_s(0.01);
  FW_EXPECT_EQ(static_cast<int>(r.reel.state()), kFault);
  FW_EXPECT((r.reel.faults() & protocol::kFaultTensionSensor) != 0U);
  FW_EXPECT(r.plant.brake_engaged());
}

FWTEST(ReelOnPlant, AStuckAdcIsASensorFault) {
  PlantRig r(200U);
  r.arm_home_track(300.0F);
  r.run_s(0.3);
  r.plant.freeze_adc(true);
  r.run_s(0.1);
  FW_EXPECT((r.reel.faults() & protocol::kFaultTensionSensor) != 0U);
}

FWTEST(ReelOnPlant, AnEncoderJumpIsAnEncoderFault) {
  PlantRig r(200U);
  r.arm_home_track(300.0F);
  r.run_s(0.3);
  r.plant.encoder_jump(200000);
  r.run_s(0.002);
  FW_EXPECT((r.reel.faults() & protocol::kFaultEncoder) != 0U);
  FW_EXPECT_EQ(static_cast<int>(r.reel.state()), kFault);
}

FWTEST(ReelOnPlant, RandomSetpointsAndGainsNeverExceedTheCurrentOrLengthLimits) {
  // Random gains (within the parameter table's ranges) and random setpoints, including
  // out-of-range ones, for many short runs: the commanded current never leaves +-max_current,
  // and the cable length never leaves the configured range without a latched fault.
  double worst_A = 0.0;
  std::uint32_t runs_active = 0U;
  std::uint32_t runs_outside = 0U;
  std::uint32_t current_violations = 0U;
  std::uint32_t length_violations = 0U;
  for (int run = 0; run < 24; ++run) {
    PlantRig r(1000U);
    const float max_A = static_cast<float>(uniform(2.0, 16.0));
    r.heartbeats();
    r.param(1U, static_cast<float>(uniform(0.0, 0.2)));    // kp
    r.param(2U, static_cast<float>(uniform(0.0, 20.0)));   // ki
    r.param(3U, static_cast<float>(uniform(0.0, 0.001)));  // kd
    r.param(7U, max_A);
    r.param(13U, 1.3F);  // length range 1.3 .. 1.7 m around the homed 1.5 m
    r.param(14U, 1.7F);
    r.run_s(0.02);
    if (r.reel.params().control.max_current_A != max_A) ++current_violations;  // the set must have landed
    r.arm_home_track(static_cast<float>(uniform(0.0, 3000.0)));
    // The platform sways the attachment point by up to +-0.35 m: the length may leave the range.
    r.start_sway(uniform(0.0, 0.35), uniform(0.5, 3.0));
    std::uint32_t out_ticks = 0U;
    std::uint32_t outside_seen = 0U;
    for (int seg = 0; seg < 20; ++seg) {
      r.setpoint_N = static_cast<float>(uniform(-100.0, 3000.0));
      for (int k = 0; k < 20; ++k) {
        r.tick();
        const double a = static_cast<double>(r.io.command_A());
        worst_A = (a > worst_A) ? a : ((-a > worst_A) ? -a : worst_A);
        if ((a > static_cast<double>(max_A) + 1e-6) || (-a > static_cast<double>(max_A) + 1e-6)) ++current_violations;
        const double len = r.reel.snapshot().length_m;
        const bool outside = (len < 1.3) || (len > 1.7);
        if (outside) ++outside_seen;
        if (outside && r.reel.homed()) {
          if (out_ticks < 0xFFFFU) ++out_ticks;
        } else {
          out_ticks = 0U;
        }
        // Outside the range for longer than the 1 ms debounce: the length fault must be latched and
        // the reel must have left tracking (at most the safe action's limited holding current).
        const double hold_A = static_cast<double>(r.reel.params().safe_hold_current_A) + 1e-6;
        if ((out_ticks > 2U) && (((r.reel.faults() & protocol::kFaultLengthRange) == 0U) ||
                                 (static_cast<int>(r.reel.state()) == kActive) || (a > hold_A) || (-a > hold_A))) {
          ++length_violations;
        }
      }
    }
    if (static_cast<int>(r.reel.state()) == kActive) ++runs_active;
    if (outside_seen > 0U) ++runs_outside;
  }
  FW_NOTE("random_runs_still_active", runs_active);
  FW_NOTE("worst_current_A", worst_A);
  FW_NOTE("random_runs_leaving_the_length_range", runs_outside);
  FW_NOTE("current_violations", current_violations);
  FW_NOTE("length_violations", length_violations);
  FW_EXPECT_EQ(current_violations, 0U);
  FW_EXPECT_EQ(length_violations, 0U);
  FW_EXPECT_LE(worst_A, 16.0);
  FW_EXPECT(runs_outside > 0U);  // the length property was exercised, not vacuous
}

namespace {
// Energy the attachment point puts into the reel over whole cycles of a sway of amp_m at hz,
// about a tracked 300 N, as an equivalent damping c = W / (pi w A^2) per cycle [N s/m]: > 0 the
// reel absorbs energy (passive), < 0 it feeds the platform. The oracle is the plant's truth: the
// cable tension times the far end's speed, integrated tick by tick.
double equivalent_damping_Nspm(double hz, double amp_m, bool seed_era_gains, std::uint32_t period_us = 200U) {
  PlantRig r(period_us);
  if (seed_era_gains) {
    // The feed-forward of the whole reel model (friction and inertia from the encoder's speed
    // and acceleration estimates) and the integral zero at wc / 8: what shipped before.
    r.heartbeats();
    r.param(36U, 0.0F);  // the stored gains as they are (design length 1.5 m: the schedule's own)
    r.param(2U, 20.0F * r.reel.params().control.ki_A_per_Ns);
    r.param(5U, 1.0F);
    r.param(6U, 1.0F);
    r.run_s(0.01);
  }
  r.arm_home_track(300.0F);
  r.run_s(0.2);
  r.start_sway(amp_m, hz);
  const double dt_s = static_cast<double>(period_us) * 1e-6;
  const double w = 6.283185307179586 * hz;
  const auto settle = static_cast<std::uint32_t>((0.1 + 2.0 / hz) / dt_s);
  const auto cycles = static_cast<std::uint32_t>(hz < 5.0 ? 2.0 : 6.0);
  const auto measure = static_cast<std::uint32_t>(static_cast<double>(cycles) / hz / dt_s + 0.5);
  for (std::uint32_t k = 0U; k < settle; ++k) r.tick();
  double work_J = 0.0;
  for (std::uint32_t k = 0U; k < measure; ++k) {
    r.tick();
    work_J += r.plant.tension_N() * r.plant.far_end_rate_mps() * dt_s;
  }
  if (static_cast<int>(r.reel.state()) != kActive) return -1e9;  // a trip is no passivity
  return work_J / (static_cast<double>(cycles) * 3.141592653589793 * w * amp_m * amp_m);
}
}  // namespace

// GIVEN the reel tracking a constant tension WHEN the platform sways the cable's far end at
// 2-40 Hz, 0.2 and 2 mm, and at 60-150 Hz, 0.2 mm (past the unloaded platform's cable modes,
// 80-90 Hz: 3 kg on eight ~100 kN/m cables; 2 mm there is beyond the over-acceleration limit) THEN the reel absorbs
// energy at every frequency: it is a passive port, so eight of them cannot drive a platform's oscillation. The seed-era
// feed-forward fails this (its friction and inertia compensation act on speed and acceleration estimates that lag by a
// 30 Hz triple pole): the check can fail, and did (the pitch oscillation of the loaded platform).
FWTEST(ReelOnPlant, AgainstASwayingFarEndTheTrackingReelIsPassiveAtEveryFrequency) {
  const double hzs[] = {2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0};
  const double high_hzs[] = {60.0, 90.0, 120.0, 150.0};
  const double amps_m[] = {0.0002, 0.002};
  double worst_Nspm = 1e9;
  for (const double a : amps_m) {
    for (const double f : hzs) {
      const double c = equivalent_damping_Nspm(f, a, false);
      worst_Nspm = (c < worst_Nspm) ? c : worst_Nspm;
    }
  }
  double seed_worst_Nspm = 1e9;
  const double seed_hzs[] = {5.0, 10.0, 20.0};
  for (const double f : seed_hzs) {
    const double c = equivalent_damping_Nspm(f, 0.0005, true);
    seed_worst_Nspm = (c < seed_worst_Nspm) ? c : seed_worst_Nspm;
  }
  // The Linux board's 1 kHz loop, with its own (faster-capped) gains, is passive too.
  double linux_worst_Nspm = 1e9;
  for (const double a : amps_m) {
    for (const double f : hzs) {
      const double c = equivalent_damping_Nspm(f, a, false, 1000U);
      linux_worst_Nspm = (c < linux_worst_Nspm) ? c : linux_worst_Nspm;
    }
  }
  const std::uint32_t periods_us[] = {200U, 1000U};
  for (const std::uint32_t per : periods_us) {
    for (const double f : high_hzs) {
      const double c = equivalent_damping_Nspm(f, 0.0002, false, per);
      double& worst = per == 200U ? worst_Nspm : linux_worst_Nspm;
      worst = (c < worst) ? c : worst;
    }
  }
  FW_NOTE("worst_equivalent_damping_Nspm", worst_Nspm);
  FW_NOTE("worst_equivalent_damping_1kHz_Nspm", linux_worst_Nspm);
  FW_NOTE("seed_era_worst_equivalent_damping_Nspm", seed_worst_Nspm);
  FW_EXPECT(worst_Nspm > 1.0);
  FW_EXPECT(linux_worst_Nspm > 1.0);
  FW_EXPECT(seed_worst_Nspm < 0.0);
}
