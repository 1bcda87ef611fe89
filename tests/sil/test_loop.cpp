// SPDX-License-Identifier: Apache-2.0
// The closed loop: the real host (MachineController, Sequencer, ReelLinks) boots the 16 firmware
// cores to ACTIVE over the in-memory buses, the VEM and the walker in the loop, deterministic;
// and the closed-loop figures of issue 7 section 7.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "cdli/sil/sil.hpp"
#include "core/reel_controller.hpp"

using namespace cdli;

namespace {

#if defined(CDLI_SANITIZE)
constexpr double kScale = 0.25;  // ASan/UBSan run ~5-10x slower: shorter runs, same checks
#else
constexpr double kScale = 1.0;
#endif

std::unique_ptr<sil::Sil> make(const sil::SilConfig& cfg) {
  std::string err;
  auto s = sil::Sil::create(cfg, err);
  EXPECT_TRUE(s) << err;
  return s;
}

sil::SilConfig walk_config(double duration_s) {
  sil::SilConfig cfg;
  cfg.scene_file = std::string(CDLI_SCENE_DIR) + "/demo.yaml";
  cfg.gait = sil::GaitKind::kFile;
  cfg.gait_file = CDLI_GAIT_FILE;
  cfg.duration_s = duration_s;
  return cfg;
}

}  // namespace

TEST(SilLoop, GivenTheRealHostWhenBootingThenTheSequencerBringsAllSixteenReelsToActive) {
  sil::SilConfig cfg;
  cfg.duration_s = 0.2;
  auto s = make(cfg);
  ASSERT_TRUE(s);
  double t_active = -1.0;
  bool all_active_then = false;
  for (int i = 0; i < 200 && t_active < 0.0; ++i) {
    s->step_ms();
    if (s->host_state() == "ACTIVE") {
      t_active = s->time_s();
      int n = 0;
      for (int r = 0; r < 16; ++r) n += s->reel(r).state() == protocol::ReelState::kActive ? 1 : 0;
      all_active_then = n == 16;
    }
  }
  EXPECT_GT(t_active, 0.0);
  EXPECT_LT(t_active, 0.2);
  EXPECT_TRUE(all_active_then);
  // The homing fixture held the plate through the sequence: the host's DKP pose starts at home.
  const auto& home = s->machine().platform[0].home.p;
  EXPECT_LT((s->plant().state(0).p - home).norm(), 1e-3);
}

TEST(SilLoop, GivenVemAndWalkerInTheLoopWhenRunTwiceWithOneSeedThenBitIdentical) {
  const double d = 0.7 + 0.3 * kScale;  // the walker starts 0.5 s after ACTIVE (~0.04 s)
  auto a = make(walk_config(d));
  auto b = make(walk_config(d));
  ASSERT_TRUE(a && b);
  a->run();
  b->run();
  EXPECT_EQ(a->summary().tension_hash, b->summary().tension_hash);
  EXPECT_EQ(a->summary().loop.vem_samples, b->summary().loop.vem_samples);
  EXPECT_GT(a->summary().loop.vem_samples, 0U);
  EXPECT_GT(a->summary().loop.walk_time_s, 0.1);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(a->plant().state(k).p, b->plant().state(k).p);
  }
}

sil::SilSummary run_free(double inertia_scale, double duration_s, bool seed_era_reels = false) {
  sil::SilConfig cfg;
  cfg.duration_s = duration_s;
  cfg.controller.platform.inertia_compensation_scale = inertia_scale;
  if (seed_era_reels) {
    cfg.reel_ff_friction_gain = 1.0;
    cfg.reel_ff_inertia_gain = 1.0;
  }
  auto s = make(cfg);
  EXPECT_TRUE(s);
  if (!s) return {};
  s->run();
  return s->summary();
}

// GIVEN the real host, no foot and no contact (every DOF null force) WHEN the machine is ACTIVE
// THEN both platforms stay ACTIVE, under control, with every cable in [tau_min, tau_max].
TEST(SilLoop, GivenNoFootWhenActiveWithTheShippedCompensationThenBothPlatformsStayActiveWithinLimits) {
  const sil::SilSummary sum =
      run_free(control::PlatformControllerConfig{}.inertia_compensation_scale, 0.5 + 1.5 * kScale);
  EXPECT_EQ(sum.loop.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
  EXPECT_TRUE(sum.all_within_limits);
}

// A controlled stop (an operator's, here, of a still machine): the pose hold, the disarm and the
// brakes, with no reel latching a fault. With the hold's first rotational gains
// (1.2 kN m/rad, 15 N m s/rad: a 750 rad/s crossover about x, above the reels' bandwidth) the
// hold diverged within 0.1 s and the cut detectors latched: every SAFE_STOP, a false alarm's
// too, ended with latched reels. Checked at the MCU's 5 kHz and the Linux board's 1 kHz.
TEST(SilLoop, AControlledStopOfAStillPlatformHoldsAndDisarmsWithoutAReelFault) {
  auto run = [](std::uint32_t fw_period_us, double kp_Nm_rad, double kd_Nm_s_rad, bool park = true) {
    sil::SilConfig cfg;
    cfg.duration_s = 1.2;
    cfg.fw_period_us = fw_period_us;
    cfg.controller.platform.park_until_loaded = park;
    cfg.controller.platform.hold_kp_Nm_rad = kp_Nm_rad;
    cfg.controller.platform.hold_kd_Nm_s_rad = kd_Nm_s_rad;
    auto s = make(cfg);
    EXPECT_TRUE(s);
    int faulted = -1;
    bool stopped = false;
    if (!s) return std::make_pair(faulted, stopped);
    while (s->time_s() < 0.4) s->step_ms();
    EXPECT_EQ(s->host_state(), "ACTIVE");
    s->operator_stop();
    while (s->time_s() < cfg.duration_s) s->step_ms();
    faulted = 0;
    for (int r = 0; r < 16; ++r) faulted += (s->reel(r).safety().first_fault() != 0U) ? 1 : 0;
    stopped = s->controller()->output().platform[0].stop == control::StopPhase::kStopped &&
              s->controller()->output().platform[1].stop == control::StopPhase::kStopped;
    return std::make_pair(faulted, stopped);
  };
  const control::PlatformControllerConfig shipped{};
  const auto mcu = run(200U, shipped.hold_kp_Nm_rad, shipped.hold_kd_Nm_s_rad);
  const auto linux_board = run(1000U, shipped.hold_kp_Nm_rad, shipped.hold_kd_Nm_s_rad);
  // The failing case: twice the first gains' damping (1500 rad/s about x). The first gains
  // themselves (15 N m s/rad) latched the reels until the free-space force loop's gain went to
  // 2.5 (session 11); whether a stop diverges within the 0.8 s depends on how still it starts.
  // Unparked: a parked platform holds its pose with the same PD, so it would diverge before the
  // stop that is under test here.
  const auto first_gains = run(200U, 1.2e3, 30.0, false);
  std::printf("[ figure   ] controlled stop: reels faulted 5 kHz %d, 1 kHz %d, first hold gains %d\n", mcu.first,
              linux_board.first, first_gains.first);
  EXPECT_EQ(mcu.first, 0);
  EXPECT_TRUE(mcu.second);
  EXPECT_EQ(linux_board.first, 0);
  EXPECT_TRUE(linux_board.second);
  EXPECT_GT(first_gains.first, 0) << "the check can fail: the first gains latched the reels";
}

// A controlled stop while the person walks: the hold, then the brakes at the held pose (the
// default). Ramping the setpoints to tau_min under a standing foot lowered the plate under it,
// and 50 ms into the ramp the reels latched (over-speed, tension-low): the check can fail.
TEST(SilLoop, AControlledStopDuringTheWalkBrakesAtTheHeldPoseWithoutAReelFault) {
  auto run = [](bool ramp) {
    sil::SilConfig cfg = walk_config(4.5);
    cfg.controller.safety.ramp_to_pretension = ramp;
    auto s = make(cfg);
    EXPECT_TRUE(s);
    if (!s) return -1;
    while (s->time_s() < 3.0) s->step_ms();
    EXPECT_EQ(s->host_state(), "ACTIVE");
    s->operator_stop();
    while (s->time_s() < cfg.duration_s) s->step_ms();
    int faulted = 0;
    for (int r = 0; r < 16; ++r) faulted += (s->reel(r).safety().first_fault() != 0U) ? 1 : 0;
    return faulted;
  };
  const int brake = run(false);
  const int ramp = run(true);
  std::printf("[ figure   ] stop during the walk: reels faulted %d braking at the held pose, %d ramping\n", brake,
              ramp);
  EXPECT_EQ(brake, 0);
  EXPECT_GT(ramp, 0);
}

// The seed's full inertia compensation (1) cancels the plate's own mass: the null-force loop is
// then stable only if the reels are passive ports (docs/reel-control.md). With the passive reels
// the free platform stays ACTIVE; with the seed-era reel feed-forward (friction and inertia from
// lagging speed and acceleration estimates, active at 5-25 Hz) the same platform is lost.
TEST(SilLoop, GivenFullInertiaCompensationWhenActiveWithNoFootThenPassiveReelsHoldThePlatform) {
  const sil::SilSummary sum = run_free(1.0, 0.5 + 1.0 * kScale);
  EXPECT_EQ(sum.loop.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
}

TEST(SilLoop, GivenFullInertiaCompensationAndTheSeedEraReelFeedForwardThenTheHostLosesThePlatform) {
  const sil::SilSummary sum = run_free(1.0, 1.5, true);
  EXPECT_NE(sum.loop.host_state, "ACTIVE");
}

// The closed-loop figure of issue 7 section 7 for a rigid floor: 1.1 BW of the 67 kg walker
// (723 N) on the left platform, applied over 0.2 s (3.6 kN/s, a person shifting onto one foot),
// held for 1 s; the penetration is the plant's (the sole below the floor). The passive reels are
// what makes this hold (docs/reel-control.md): the oracle below runs the seed-era reel
// feed-forward on the same load and loses the platform.
sil::SilConfig rigid_floor_config(double ramp_s) {
  sil::SilConfig cfg;
  cfg.scene_file = std::string(CDLI_SCENE_DIR) + "/floor.yaml";
  cfg.duration_s = 0.5 + 1.0 * kScale;  // ASan: held 0.25 s instead of 1 s
  cfg.foot_wrench_G[0](2) = -1.1 * 67.0 * 9.80665;
  cfg.foot_wrench_from_s = 0.3;
  cfg.foot_wrench_ramp_s = ramp_s;
  return cfg;
}

TEST(SilLoop, RigidFloorUnderOnePointOneBodyWeightPenetratesAtMostTwoMillimetres) {
  auto s = make(rigid_floor_config(0.2));
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  std::printf("[ figure   ] rigid floor, 1.1 BW over 0.2 s: max penetration %.2f mm, mean %.2f mm, force %.0f N\n",
              sum.loop.max_penetration_m[0] * 1e3, sum.loop.mean_penetration_m[0] * 1e3,
              sum.loop.max_contact_force_N[0]);
  EXPECT_EQ(sum.loop.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
  EXPECT_GT(sum.loop.max_contact_force_N[0], 700.0);
  EXPECT_LE(sum.loop.max_penetration_m[0], 0.002);
}

// The soft-mat figure of the simulator issue: the stiffness the foot feels, measured at the plant
// (the platform's true height against the foot's force), within 5 % of the mat's configured
// 5000 N/m. Two loads, 100 and 200 N (the mat is 5 cm thick: 2 and 4 cm of it), each ramped in over
// 0.3 s and held until the platform is still; the stiffness is the difference of the loads over the
// difference of the heights, so the weight, the contact's onset and the servo's offsets cancel.
TEST(SilLoop, SoftMatStiffnessAtThePlantIsWithinFivePercentOfItsConfiguredValue) {
  auto settle_z = [](double load_N, double& v_m_s) {
    sil::SilConfig cfg;
    cfg.scene_file = std::string(CDLI_SCENE_DIR) + "/mat.yaml";
    cfg.duration_s = 0.4 + 0.3 + 1.5;  // the same hold under the sanitizers: the plate must settle
    cfg.foot_wrench_G[0](2) = -load_N;
    cfg.foot_wrench_from_s = 0.3;
    cfg.foot_wrench_ramp_s = 0.3;
    auto s = make(cfg);
    EXPECT_TRUE(s);
    if (!s) return 0.0;
    s->run();
    EXPECT_EQ(s->summary().loop.host_state, "ACTIVE") << load_N << " N";
    // Vertically: the washout carries the loaded platform toward the workspace centre (the
    // belt), which is horizontal.
    v_m_s = std::fabs(s->plant().state(0).v_cm.z());
    return s->plant().state(0).p.z();
  };
  double v1 = 0.0, v2 = 0.0;
  const double z1 = settle_z(100.0, v1);
  const double z2 = settle_z(200.0, v2);
  const double k_N_m = 100.0 / (z1 - z2);
  std::printf(
      "[ figure   ] soft mat (5000 N/m): %.0f N/m at the plant (%.2f %%), sank %.1f and %.1f mm, still at %.1e/%.1e "
      "m/s\n",
      k_N_m, 100.0 * (k_N_m / 5000.0 - 1.0), 1e3 * (0.6 - z1), 1e3 * (0.6 - z2), v1, v2);
  // Still: 2 mm/s moves the plate 0.2 mm in the last 0.1 s, 1 % of the 20 mm the loads differ by.
  EXPECT_LT(v1, 2e-3);
  EXPECT_LT(v2, 2e-3);
  EXPECT_NEAR(k_N_m, 5000.0, 0.05 * 5000.0);
}

TEST(SilLoop, RigidFloorWithTheSeedEraReelFeedForwardLosesTheLoadedPlatform) {
  sil::SilConfig cfg = rigid_floor_config(0.2);
  cfg.duration_s = 1.5;  // the seed-era reels lose it at ~1.1 s
  cfg.reel_ff_friction_gain = 1.0;
  cfg.reel_ff_inertia_gain = 1.0;
  auto s = make(cfg);
  ASSERT_TRUE(s);
  s->run();
  EXPECT_NE(s->summary().loop.host_state, "ACTIVE");
}

// The walk's first 10 s are on the demo scene's flat floor (the slope starts at 6 m): there the
// machine stays ACTIVE with every reel, no cable is slack for more than a few ms, and the sole
// meets the rigid floor within 5 mm. What this guards: the stance foot carried back by the belt
// (the passivity observer and the stick damper judge it against the belt), the landings (a push
// needs a touch, the walker's descent and leg). Before them the walk ended at 3-4 s.
TEST(SilLoop, TheWalkOverTheDemoScenesFlatFloorStaysActiveForTenSeconds) {
  const double dur = 3.0 + 7.0 * kScale;
  auto s = make(walk_config(dur));
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  const auto& L = sum.loop;
  double slack_s = 0.0;
  for (const auto& c : sum.cables) slack_s = std::max(slack_s, c.slack_s);
  std::printf(
      "[ figure   ] walk %.0f s on the floor: %s, advance %.2f m, max penetration %.1f/%.1f mm, "
      "longest slack %.0f ms, swing h_a RMS %.1f/%.1f N\n",
      dur, L.host_state.c_str(), L.avatar_advance_m, L.max_penetration_m[0] * 1e3, L.max_penetration_m[1] * 1e3,
      slack_s * 1e3, L.swing_h_a_rms_N[0], L.swing_h_a_rms_N[1]);
  EXPECT_EQ(L.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
  EXPECT_LE(slack_s, 0.010);
  EXPECT_LE(L.max_penetration_m[0], 0.005);
  EXPECT_LE(L.max_penetration_m[1], 0.005);
  EXPECT_GT(L.avatar_advance_m, 0.3 * L.gait_speed_m_s * (dur - 1.0));
}

// GIVEN a walk whose machine stops (a 3000 N stamp trips the wrench hazard) WHEN the run goes on
// THEN the walk's rendered part ends where the host left ACTIVE: the avatar's speed and the swing
// force are of that part (a braked plate holding a swinging foot is not transparency), while the
// walk's whole time is still reported.
TEST(SilLoop, GivenAWalkStoppedByAHazardThenItsSpeedAndSwingForceAreOfTheActivePartOnly) {
  sil::SilConfig cfg = walk_config(1.6);
  sil::FaultSpec f;
  ASSERT_EQ(sil::parse_fault("wrench-spike@1.1,platform=0", f), "");
  cfg.faults.push_back(f);
  auto s = make(cfg);
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  const auto& L = sum.loop;
  ASSERT_EQ(sum.faults.size(), 1U);
  ASSERT_GE(sum.faults[0].host_detect_s, 0.0);
  EXPECT_NE(L.host_state, "ACTIVE");
  const double walk_t0_s = L.t_active_s + cfg.walk_from_s;
  const double stop_s = f.t_s + sum.faults[0].host_detect_s;
  EXPECT_NEAR(L.walk_active_s, stop_s - walk_t0_s, 0.003);
  EXPECT_GT(L.walk_time_s, L.walk_active_s + 0.3);
  EXPECT_NEAR(L.avatar_speed_m_s, L.avatar_advance_active_m / L.walk_active_s, 1e-12);
  EXPECT_TRUE(std::isfinite(L.swing_h_a_rms_N[0]));
  std::printf("[ figure   ] walk ACTIVE %.3f of %.3f s, stopped at %.3f s, advance %.3f m\n", L.walk_active_s,
              L.walk_time_s, stop_s, L.avatar_advance_active_m);
}

// The reel's loop rate: the MCU runs it at 5 kHz, the Linux reel board (cdli-reel) at 1 kHz so
// that 16 processes fit on this machine. There the tension loop's bandwidth is capped by its
// delay; with a budget of 1.5 periods (35 Hz, Kp 3.5) a cable the platform reels in at ~1 m/s
// dipped from tau_min to slack and the walk ended at 1.27 s, in its first steps (the live
// system's failure, docs/live.md). With the hold and the sample's age (1 period: 52 Hz,
// tension_control.cpp) the same walk holds, as at 2 and 5 kHz.
TEST(SilLoop, TheWalkHoldsWithTheLinuxBoardsOneKilohertzReels) {
  sil::SilConfig cfg = walk_config(3.0);
  cfg.fw_period_us = 1000U;
  auto s = make(cfg);
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  std::printf("[ figure   ] walk 3 s on 1 kHz reels: %s, %d reels active, swing h_a RMS %.1f/%.1f N\n",
              sum.loop.host_state.c_str(), sum.reels_active, sum.loop.swing_h_a_rms_N[0], sum.loop.swing_h_a_rms_N[1]);
  EXPECT_EQ(sum.loop.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
}

// The walk figure of the simulator issue, over the demo scene with the real gait (seed 1): the
// machine stays ACTIVE for the 60 s, the avatar advances at the gait's speed (within 10 %) and
// climbs the 3 stairs, the walker's mean stays within 0.3 m of the workspace centre and every cable
// within [tau_min, tau_max]. Measured: 0.535 against 0.547 m/s, 3 stairs, mean (0.011, 0.004) m,
// tensions 59.1-714 N. Under the sanitizers (a Debug build, ~15x slower) the first 6 s: ACTIVE
// and within the limits; the stairs come at 42 s.
// The walk's figures of issue 7: ACTIVE for the 60 s, the gait's speed within 10 %, the 3
// stairs, the walker's mean within 0.3 m of the centre, every cable within [tau_min, tau_max],
// no class switch with a commanded-tension step above 50 N on its cycle, the swing's h_a within
// 20 N RMS. The walk is chaotic at the stairs (docs/sil.md: over 24 seeds all walk the 60 s,
// 23 within the tension limits); this is seed 1.
TEST(SilLoop, WalkSixtySecondsOverTheDemoSceneAtTheGaitsSpeedUpTheStairsWithinTheTensionLimits) {
  const double dur = kScale < 1.0 ? 6.0 : 60.0;  // ASan: 15 s of walk took 210 s of the 25 min budget
  auto s = make(walk_config(dur));
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  const auto& L = sum.loop;
  std::printf(
      "[ figure   ] walk %.0f s: %s, %.3f m/s against the gait's %.3f, %d stairs, walker mean (%.3f, %.3f) m, "
      "tensions %.1f-%.1f N, class-switch step %.0f N (%.0f N within its 20 ms), swing h_a %.1f/%.1f N RMS\n",
      dur, L.host_state.c_str(), L.avatar_speed_m_s, L.gait_speed_m_s, L.stairs_climbed, L.walker_mean_xy_m[0],
      L.walker_mean_xy_m[1], sum.min_tension_N, sum.max_tension_N, L.max_switch_setpoint_step_N,
      L.max_switch_window_step_N, L.swing_h_a_rms_N[0], L.swing_h_a_rms_N[1]);
  EXPECT_EQ(L.host_state, "ACTIVE");
  EXPECT_EQ(sum.reels_active, 16);
  EXPECT_TRUE(sum.all_within_limits);
  EXPECT_LE(std::fabs(L.walker_mean_xy_m[0]), 0.3);
  EXPECT_LE(std::fabs(L.walker_mean_xy_m[1]), 0.3);
  EXPECT_LE(L.max_switch_setpoint_step_N, 50.0);
  if (kScale < 1.0) return;
  EXPECT_NEAR(L.avatar_speed_m_s, L.gait_speed_m_s, 0.1 * L.gait_speed_m_s);
  EXPECT_EQ(L.stairs_climbed, 3);
  EXPECT_LE(L.swing_h_a_rms_N[0], 20.0);
  EXPECT_LE(L.swing_h_a_rms_N[1], 20.0);
}

// The report's per-contact trace (the seed's Fig. 13-15 for the simulated walk) against the
// foot's force: in stance the FOP distributes the measured action over the contacts, so the sum of
// their |Gamma_a,i| is the foot's force at the plant (the truth; the F/T reads it with 0.5 N of
// noise), up to the small tangential parts; the cone condition is a cosine.
TEST(SilLoop, GivenTheWalkTracedThenThePerContactForcesAddUpToTheFootsForce) {
  sil::SilConfig cfg = walk_config(0.9 + 0.6 * kScale);
  cfg.trace_every_ms = 1;
  auto s = make(cfg);
  ASSERT_TRUE(s);
  s->run();
  int loaded = 0, matched = 0;
  double worst_rel = 0.0;
  for (const sil::TraceRow& r : s->trace()) {
    for (std::size_t k = 0; k < 2; ++k) {
      double sum_N = 0.0;
      for (std::size_t i = 0; i < 8; ++i) {
        sum_N += r.gamma_a_N[k][i];
        EXPECT_LE(std::abs(r.cone_cos[k][i]), 1.0F + 1e-6F);
      }
      const double f_N = std::hypot(r.force_N[3 * k], r.force_N[3 * k + 1], r.force_N[3 * k + 2]);
      if (r.stance[k] < 0.5F || f_N < 200.0 || sum_N < 1.0) continue;
      ++loaded;
      const double rel = std::abs(sum_N - f_N) / f_N;
      worst_rel = std::max(worst_rel, rel);
      matched += rel < 0.05 ? 1 : 0;
    }
  }
  std::printf("[ figure   ] per-contact trace: %d loaded samples, %d within 5 %% of the foot's force, worst %.3f\n",
              loaded, matched, worst_rel);
  EXPECT_GT(loaded, 100);
  EXPECT_GE(matched, loaded * 9 / 10);
}
