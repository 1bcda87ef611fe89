// SPDX-License-Identifier: Apache-2.0
// The lockstep SIL standing still: 16 firmware cores boot, home and track the host's setpoints
// on the in-memory buses, the platforms hold their home pose, and two runs give the same bits.
#include <gtest/gtest.h>

#include <cmath>

#include "cdli/sil/sil.hpp"
#include "core/reel_controller.hpp"

using namespace cdli;

namespace {
#if defined(CDLI_SANITIZE)
constexpr double kScale = 0.5;  // ASan/UBSan: shorter runs, the same checks
#else
constexpr double kScale = 1.0;
#endif
std::unique_ptr<sil::Sil> make(const sil::SilConfig& cfg) {
  std::string err;
  auto s = sil::Sil::create(cfg, err);
  EXPECT_TRUE(s) << err;
  return s;
}
}  // namespace

TEST(Sil, GivenStaticSetpointsWhenStandingThenAllSixteenReelsActiveAndPlatformsHoldHome) {
  sil::SilConfig cfg;
  cfg.host = sil::HostKind::kStatic;
  cfg.duration_s = 1.0 * kScale;
  // The switch from PRETENSION (the firmware holds exactly tau_min, +-1.5 N of sensor noise) to
  // tracking dips ~1 N below tau_min for a millisecond; the standing figures start after it.
  cfg.stats_from_s = 0.05;
  auto s = make(cfg);
  ASSERT_TRUE(s);
  s->run();
  const auto& sum = s->summary();
  EXPECT_EQ(sum.reels_active, 16);
  EXPECT_TRUE(sum.all_within_limits) << "min " << sum.min_tension_N << " max " << sum.max_tension_N;
  // Constant tensions are open loop in pose: the OTD balances the weight at home exactly, so only
  // the reels' tracking errors (a few N on a 3 kg platform) move it, by centimetres at most.
  EXPECT_LT(sum.max_pose_error_m[0], 0.05);
  EXPECT_LT(sum.max_pose_error_m[1], 0.05);
  EXPECT_GT(sum.worst_rms_error_N, 0.0);
  EXPECT_LT(sum.worst_rms_error_N, 20.0);
}

TEST(Sil, GivenTheSameSeedWhenRunTwiceThenBitIdenticalTensionTraceAndSummary) {
  sil::SilConfig cfg;
  cfg.host = sil::HostKind::kStatic;
  cfg.duration_s = 0.5 * kScale;
  cfg.seed = 42U;
  auto a = make(cfg);
  auto b = make(cfg);
  ASSERT_TRUE(a && b);
  a->run();
  b->run();
  const auto& sa = a->summary();
  const auto& sb = b->summary();
  EXPECT_EQ(sa.tension_hash, sb.tension_hash);
  EXPECT_EQ(sa.min_tension_N, sb.min_tension_N);
  EXPECT_EQ(sa.max_tension_N, sb.max_tension_N);
  EXPECT_EQ(sa.rms_error_all_N, sb.rms_error_all_N);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(sa.final_p_m[static_cast<std::size_t>(k)], sb.final_p_m[static_cast<std::size_t>(k)]);
  }
  // A different seed draws different sensor noise: the hash must tell them apart.
  cfg.seed = 43U;
  auto c = make(cfg);
  c->run();
  EXPECT_NE(c->summary().tension_hash, sa.tension_hash);
}
