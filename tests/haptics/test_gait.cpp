// SPDX-License-Identifier: Apache-2.0
// The .mot loader and converter, and the replay of the real gait through FOP and HDR with the
// physical-consistency checks of issue 6 §8 (the paper gives no numbers to compare with).
#include <gtest/gtest.h>

#include <cmath>

#include "cdli/haptics/gait.hpp"
#include "cdli/haptics/gait_replay.hpp"

using namespace cdli::haptics;
using namespace cdli::haptics::gait;

namespace {
const char* kHeader = "test\nversion=1\nnRows=%d\nnColumns=%d\ninDegrees=yes\nendheader\n";

std::string tiny(int rows, bool bad_row = false, bool nan = false) {
  char h[256];
  std::snprintf(h, sizeof h, kHeader, rows, 10);
  std::string s = h;
  s += "time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\t"
       "ground_torque_x\tground_torque_y\tground_torque_z\n";
  for (int i = 0; i < rows; ++i) {
    const double t = i * 0.01;
    char line[256];
    std::snprintf(line, sizeof line, "%g\t10\t%s\t-5\t0.5\t0\t0.1\t0\t2\t0\n", t, nan ? "nan" : "726");
    s += line;
    if (bad_row && i == 1) s += "0.015\t1\t2\n";
  }
  return s;
}
}  // namespace

TEST(GaitLoader, BrokenFilesAreClearErrors) {
  std::string err;
  EXPECT_FALSE(parse_mot("no header here\n1 2 3\n", "x.mot", err));
  EXPECT_NE(err.find("endheader"), std::string::npos);
  EXPECT_FALSE(parse_mot(tiny(4, true), "x.mot", err));
  EXPECT_NE(err.find("fields, expected 10"), std::string::npos) << err;
  EXPECT_FALSE(parse_mot(tiny(4, false, true), "x.mot", err));
  EXPECT_NE(err.find("not a finite number"), std::string::npos) << err;
  std::string t = tiny(4);
  t.replace(t.find("nRows=4"), 7, "nRows=9");
  EXPECT_FALSE(parse_mot(t, "x.mot", err));
  EXPECT_NE(err.find("nRows"), std::string::npos);
  EXPECT_FALSE(load_mot("/nonexistent.mot", err));
}

TEST(GaitLoader, WrongColumnsAreAClearError) {
  std::string err;
  const auto t = parse_mot(tiny(5), "x.mot", err);
  ASSERT_TRUE(t) << err;
  EXPECT_FALSE(convert(*t, left_foot_columns(), GaitConfig{}, err));
  EXPECT_NE(err.find("1_ground_force_vx"), std::string::npos) << err;
}

TEST(GaitLoader, SignsAxesScalingAndMoments) {
  std::string err;
  const auto t = parse_mot(tiny(11), "x.mot", err);
  ASSERT_TRUE(t) << err;
  GaitConfig cfg;
  cfg.belt_speed_m_s = 0.0;
  const auto g = convert(*t, right_foot_columns(), cfg, err);
  ASSERT_TRUE(g) << err;
  const double s = 67.0 / 72.6;
  const GaitSample& m = g->samples[5];
  // Ground on foot: +10 x (fwd), +726 y (up), -5 z (lateral right). Foot on platform in z-up,
  // y left: (-10, -5, -726) scaled (z_file = -5 is 5 to the left... -(-(-5)) = -5).
  EXPECT_NEAR(m.h_a_PF(0), -10.0 * s, 1e-9);
  EXPECT_NEAR(m.h_a_PF(1), -5.0 * s, 1e-9);
  EXPECT_NEAR(m.h_a_PF(2), -726.0 * s, 1e-9);
  // The CoP is constant, so the origin is at it and the moment is the free torque only:
  // +2 about y_file (up) is +2 about z_PF on the foot, -2 on the platform.
  EXPECT_NEAR(m.h_a_PF(5), -2.0 * s, 1e-9);
  EXPECT_NEAR(m.h_a_PF.segment<2>(3).norm(), 0.0, 1e-9);
  EXPECT_NEAR(m.vertical_N, 726.0 * s, 1e-9);
  EXPECT_EQ(g->samples.size(), 11U);
}

class GaitReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string err;
    const auto t = load_mot(CDLI_GAIT_FILE, err);
    ASSERT_TRUE(t) << err;
    const auto g = convert(*t, right_foot_columns(), GaitConfig{}, err);
    ASSERT_TRUE(g) << err;
    gait_ = *g;
    cfg_.floor.mu_s = 0.6;
    cfg_.floor.mu_c = 0.5;
    rs_ = replay(gait_, cfg_);
  }
  Gait gait_;
  ReplayConfig cfg_;
  std::vector<ReplaySample> rs_;
};

TEST_F(GaitReplay, ResampledTo100HzAndScaledTo67kg) {
  EXPECT_NEAR(gait_.scale, 67.0 / 72.6, 1e-12);
  ASSERT_GT(gait_.samples.size(), 200U);
  EXPECT_NEAR(gait_.samples[1].t_s - gait_.samples[0].t_s, 0.01, 1e-12);
  // The body weight appears: peak vertical force between 1 and 1.3 body weights.
  double peak = 0.0;
  for (const auto& s : gait_.samples) peak = std::max(peak, s.vertical_N);
  EXPECT_GT(peak, 1.0 * 67.0 * kGravity_m_s2);
  EXPECT_LT(peak, 1.3 * 67.0 * kGravity_m_s2);
}

TEST_F(GaitReplay, EquilibriumSlipFlagsAndNormalForces) {
  const double cos_alpha = 1.0 / std::sqrt(1.0 + 0.36);
  int stance = 0;
  for (const auto& r : rs_) {
    if (!r.stance) continue;
    ++stance;
    ASSERT_NE(r.status, FopStatus::kUnbalanced) << "t=" << r.t_s;
    // Pi_o R G_a = Pi_o h_a within 1e-6 (S_o = I for four sole contacts).
    EXPECT_LT(r.residual, 1e-6) << "t=" << r.t_s;
    for (std::size_t k = 0; k < 4; ++k) {
      const bool outside = r.gamma_a[k].norm() > 1e-9 && r.cone_cos[k] < cos_alpha - 1e-9;
      EXPECT_EQ(r.slip[k], outside) << "t=" << r.t_s << " contact " << k;
    }
    if (r.vertical_N > 0.05 * 67.0 * kGravity_m_s2) {
      EXPECT_NEAR(r.normal_sum_N, r.vertical_N, 0.01 * r.vertical_N) << "t=" << r.t_s;
    }
    // What the walker feels balances what the walker does where (18) keeps static friction
    // (every contact's tangential ratio under mu_c; between mu_c and mu_s it is kinetic).
    bool static_all = true;
    for (std::size_t k = 0; k < 4; ++k) {
      const double push = -r.gamma_a[k].z();
      static_all = static_all && r.gamma_a[k].head<2>().norm() < 0.5 * push - 1e-9;
    }
    if (static_all) {
      EXPECT_LT((r.h_r_PF + r.h_a_PF).norm(), 1e-5) << "t=" << r.t_s;
    }
  }
  EXPECT_GT(stance, 100);
}
