// SPDX-License-Identifier: Apache-2.0
// The .mot loader and converter, and the replay of the real gait through FOP and HDR with the
// physical-consistency checks of issue 6 §8 (the paper gives no numbers to compare with).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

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

// ---------------------------------------------------------------- loader options (issue 7 §2)

namespace {

std::string gait_text() {
  std::ifstream f(CDLI_GAIT_FILE, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The file's column-name line (line 7) with every name passed through `rename`.
template <class F>
std::string rename_columns(const std::string& text, F rename) {
  const auto a = text.find("endheader\n") + 10;
  const auto b = text.find('\n', a);
  std::istringstream is(text.substr(a, b - a));
  std::string out, n;
  while (is >> n) out += (out.empty() ? "" : "\t") + rename(n);
  return text.substr(0, a) + out + text.substr(b);
}

// Splits data rows into fields, applies `edit(row, fields)`, joins them back.
template <class F>
std::string edit_rows(const std::string& text, F edit) {
  std::istringstream in(text);
  std::string line, out;
  int row = -2;  // -2: header, -1: the names line
  while (std::getline(in, line)) {
    if (row == -2) {
      out += line + "\n";
      if (line == "endheader") row = -1;
      continue;
    }
    if (row == -1) {
      out += line + "\n";
      row = 0;
      continue;
    }
    std::istringstream ls(line);
    std::vector<std::string> f;
    std::string x;
    while (ls >> x) f.push_back(x);
    edit(row, f);
    std::string j;
    for (std::size_t i = 0; i < f.size(); ++i) j += (i ? "\t" : "") + f[i];
    out += j + "\n";
    ++row;
  }
  return out;
}

Gait must_convert(const MotTable& t, const FootColumns& c, const GaitConfig& cfg = {}) {
  std::string err;
  auto g = convert(t, c, cfg, err);
  EXPECT_TRUE(g) << err;
  return g ? *g : Gait{};
}

double max_diff(const Gait& a, const Gait& b) {
  double d = 0.0;
  EXPECT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < std::min(a.samples.size(), b.samples.size()); ++i) {
    d = std::max(d, (a.samples[i].h_a_PF - b.samples[i].h_a_PF).cwiseAbs().maxCoeff());
  }
  return d;
}

}  // namespace

TEST(GaitLoader, AutoDetectsTheCommonColumnSchemes) {
  std::string err;
  const std::string text = gait_text();
  const auto base = parse_mot(text, "file", err);
  ASSERT_TRUE(base) << err;
  const Gait ref_l = must_convert(*base, left_foot_columns());
  const Gait ref_r = must_convert(*base, right_foot_columns());
  // Each scheme written from this file's names: (right, left) spellings of the "ground_" stem.
  struct S {
    std::string r_force, l_force, r_torque, l_torque;
  };
  auto scheme = [](const std::string& n, const std::string& rf, const std::string& lf, const std::string& rt,
                   const std::string& lt) {
    if (n.rfind("1_ground_force_", 0) == 0) return lf + n.substr(15);
    if (n.rfind("1_ground_torque_", 0) == 0) return lt + n.substr(16);
    if (n.rfind("ground_force_", 0) == 0) return rf + n.substr(13);
    if (n.rfind("ground_torque_", 0) == 0) return rt + n.substr(14);
    return n;
  };
  const std::vector<std::array<std::string, 4>> schemes = {
      {"ground_force_", "1_ground_force_", "ground_torque_", "1_ground_torque_"},
      {"r_ground_force_", "l_ground_force_", "r_ground_torque_", "l_ground_torque_"},
      {"R_ground_force_", "L_ground_force_", "R_ground_torque_", "L_ground_torque_"},
      {"ground_force_r_", "ground_force_l_", "ground_torque_r_", "ground_torque_l_"},
      {"calcn_r_force_", "calcn_l_force_", "calcn_r_torque_", "calcn_l_torque_"},
      {"Right_Ground_Force_", "Left_Ground_Force_", "Right_Ground_Torque_", "Left_Ground_Torque_"},
  };
  for (const auto& sc : schemes) {
    const std::string t2 =
        rename_columns(text, [&](const std::string& n) { return scheme(n, sc[0], sc[1], sc[2], sc[3]); });
    const auto tab = parse_mot(t2, "renamed", err);
    ASSERT_TRUE(tab) << err;
    const auto cols = detect_columns(*tab, err);
    ASSERT_TRUE(cols) << sc[0] << ": " << err;
    EXPECT_EQ(cols->at(1).force[0], sc[0] + "vx");
    EXPECT_EQ(cols->at(0).cop[2], sc[1] + "pz");
    EXPECT_EQ(max_diff(must_convert(*tab, cols->at(0)), ref_l), 0.0) << sc[0];
    EXPECT_EQ(max_diff(must_convert(*tab, cols->at(1)), ref_r), 0.0) << sc[0];
  }
}

TEST(GaitLoader, NoKnownSchemeOrAMissingColumnListsTheColumnsFound) {
  std::string err;
  const std::string t2 = rename_columns(
      gait_text(), [](const std::string& n) { return n == "1_ground_torque_z" ? std::string("1_moment_z") : n; });
  const auto tab = parse_mot(t2, "odd.mot", err);
  ASSERT_TRUE(tab) << err;
  EXPECT_FALSE(detect_columns(*tab, err));
  EXPECT_NE(err.find("odd.mot"), std::string::npos) << err;
  EXPECT_NE(err.find("columns found: time, ground_force_vx"), std::string::npos) << err;
  EXPECT_NE(err.find("1_moment_z"), std::string::npos) << err;
  EXPECT_FALSE(convert(*tab, left_foot_columns(), {}, err));
  EXPECT_NE(err.find("no column '1_ground_torque_z'"), std::string::npos) << err;
  EXPECT_NE(err.find("1_moment_z"), std::string::npos) << err;
  // The right foot's columns are all there.
  EXPECT_TRUE(convert(*tab, right_foot_columns(), {}, err)) << err;
}

TEST(GaitLoader, ColumnMapFileSwapsFeetAndNamesBadLines) {
  std::string err;
  const auto tab = parse_mot(gait_text(), "file", err);
  ASSERT_TRUE(tab) << err;
  const std::string map =
      "# the feet swapped\n"
      "time = time\n"
      "left.force  = ground_force_vx ground_force_vy ground_force_vz\n"
      "left.cop    = ground_force_px ground_force_py ground_force_pz   # trailing comment\n"
      "left.torque = ground_torque_x ground_torque_y ground_torque_z\n"
      "\n"
      "right.force  = 1_ground_force_vx 1_ground_force_vy 1_ground_force_vz\n"
      "right.cop    = 1_ground_force_px 1_ground_force_py 1_ground_force_pz\n"
      "right.torque = 1_ground_torque_x 1_ground_torque_y 1_ground_torque_z\n";
  const auto m = parse_column_map(map, "swap.map", err);
  ASSERT_TRUE(m) << err;
  EXPECT_EQ(max_diff(must_convert(*tab, m->at(0)), must_convert(*tab, right_foot_columns())), 0.0);
  EXPECT_EQ(max_diff(must_convert(*tab, m->at(1)), must_convert(*tab, left_foot_columns())), 0.0);
  // Keys not given keep the defaults.
  const auto part = parse_column_map("right.torque = a b c\n", "p.map", err);
  ASSERT_TRUE(part) << err;
  EXPECT_EQ(part->at(1).force[0], "ground_force_vx");
  EXPECT_EQ(part->at(1).torque[1], "b");
  // Errors name the line.
  EXPECT_FALSE(parse_column_map("time = time\nleft.force = a b\n", "bad.map", err));
  EXPECT_NE(err.find("bad.map:2:"), std::string::npos) << err;
  EXPECT_NE(err.find("three column names"), std::string::npos) << err;
  EXPECT_FALSE(parse_column_map("\n\nmiddle.force = a b c\n", "bad.map", err));
  EXPECT_NE(err.find("bad.map:3: unknown key 'middle.force'"), std::string::npos) << err;
  EXPECT_FALSE(parse_column_map("left.speed = a b c\n", "bad.map", err));
  EXPECT_NE(err.find("bad.map:1:"), std::string::npos) << err;
  EXPECT_FALSE(parse_column_map("left.force a b c\n", "bad.map", err));
  EXPECT_NE(err.find("key = value"), std::string::npos) << err;
  EXPECT_FALSE(load_column_map("/nonexistent.map", err));
  EXPECT_NE(err.find("cannot open"), std::string::npos);
}

TEST(GaitLoader, SubjectMassFromTheHeaderOrTheConfig) {
  std::string err;
  std::string text = gait_text();
  text.insert(text.find("endheader"), "subject_mass_kg = 80\n");
  const auto tab = parse_mot(text, "m.mot", err);
  ASSERT_TRUE(tab) << err;
  ASSERT_TRUE(tab->header_mass_kg);
  EXPECT_EQ(*tab->header_mass_kg, 80.0);
  const Gait g = must_convert(*tab, right_foot_columns());
  EXPECT_NEAR(g.scale, 67.0 / 80.0, 1e-15);
  EXPECT_EQ(g.subject_mass_kg, 80.0);
  GaitConfig cfg;
  cfg.use_header_mass = false;
  EXPECT_NEAR(must_convert(*tab, right_foot_columns(), cfg).scale, 67.0 / 72.6, 1e-15);
  // The forces scale with the mass ratio (same file, two masses).
  const Gait g2 = must_convert(*tab, right_foot_columns(), cfg);
  EXPECT_NEAR(g.samples[80].vertical_N / g2.samples[80].vertical_N, 72.6 / 80.0, 1e-12);
  std::string bad = gait_text();
  bad.insert(bad.find("endheader"), "mass=heavy\n");
  EXPECT_FALSE(parse_mot(bad, "b.mot", err));
  EXPECT_NE(err.find("b.mot:6: header key 'mass'"), std::string::npos) << err;
}

TEST(GaitLoader, NonMonotonicTimeAndNaNNameTheLine) {
  std::string err;
  // Data row r (0-based) is on line 8 + r: six header lines and the names.
  const std::string back = edit_rows(gait_text(), [](int row, std::vector<std::string>& f) {
    if (row == 100) f[0] = "0.1";
  });
  const auto tab = parse_mot(back, "t.mot", err);
  ASSERT_TRUE(tab) << err;
  EXPECT_FALSE(convert(*tab, right_foot_columns(), {}, err));
  EXPECT_NE(err.find("t.mot:108: time"), std::string::npos) << err;  // row 100 goes back below row 99
  EXPECT_NE(err.find("not increasing"), std::string::npos) << err;
  const std::string dup = edit_rows(gait_text(), [](int row, std::vector<std::string>& f) {
    if (row == 11) f[0] = "0.0167";  // the time of row 10
  });
  const auto tab2 = parse_mot(dup, "d.mot", err);
  ASSERT_TRUE(tab2) << err;
  EXPECT_FALSE(convert(*tab2, left_foot_columns(), {}, err));
  EXPECT_NE(err.find("d.mot:19:"), std::string::npos) << err;
  const std::string nan = edit_rows(gait_text(), [](int row, std::vector<std::string>& f) {
    if (row == 50) f[9] = "NaN";
  });
  EXPECT_FALSE(parse_mot(nan, "n.mot", err));
  EXPECT_NE(err.find("n.mot:58: column '1_ground_force_vz'"), std::string::npos) << err;
}

TEST(GaitLoader, JunkCopAtLowForceNeverSpikesTheMoment) {
  // Real files hold large junk CoP values where the force is small. Inject them into every row
  // under 80 N (most of them above the 20 N hold threshold) and compare with the clean file.
  std::string err;
  const std::string clean = gait_text();
  int injected = 0, above_threshold = 0;
  const std::string junk = edit_rows(clean, [&](int row, std::vector<std::string>& f) {
    for (int foot = 0; foot < 2; ++foot) {
      const std::size_t o = foot == 0 ? 1 : 7;  // vx of the right foot, then the left
      const double fy = std::stod(f[o + 1]);
      if (fy < 80.0) {
        f[o + 3] = row % 2 ? "57.3" : "-2.9e3";  // px
        f[o + 5] = row % 3 ? "-41.0" : "13.7";   // pz
        ++injected;
        if (fy > 20.0) ++above_threshold;
      }
    }
  });
  ASSERT_GT(above_threshold, 50);
  const auto tc = parse_mot(clean, "clean", err);
  const auto tj = parse_mot(junk, "junk", err);
  ASSERT_TRUE(tc && tj) << err;
  for (const auto& cols : {left_foot_columns(), right_foot_columns()}) {
    const Gait gc = must_convert(*tc, cols);
    const Gait gj = must_convert(*tj, cols);
    // The oracle: the clean file with the CoP held under 80 N, the same samples the guard drops.
    GaitConfig held80;
    held80.cop_min_force_N = 80.0;
    const Gait gh = must_convert(*tc, cols, held80);
    double clean_max = 0.0, junk_max = 0.0, diff = 0.0;
    for (std::size_t i = 0; i < gc.samples.size(); ++i) {
      clean_max = std::max(clean_max, gc.samples[i].h_a_PF.tail<3>().norm());
      junk_max = std::max(junk_max, gj.samples[i].h_a_PF.tail<3>().norm());
      diff = std::max(diff, (gh.samples[i].h_a_PF - gj.samples[i].h_a_PF).norm());
    }
    EXPECT_LT(diff, 1e-9) << "diff " << diff;
    EXPECT_LT(junk_max, clean_max + 2.0);
    EXPECT_GT(gj.cop_rejected, gc.cop_rejected);
    // Without the outlier guard the same junk reaches the moment: the test can tell.
    GaitConfig off;
    off.cop_outlier_m = 1e9;
    const Gait gu = must_convert(*tj, cols, off);
    double unguarded = 0.0;
    for (const auto& s : gu.samples) unguarded = std::max(unguarded, s.h_a_PF.tail<3>().norm());
    EXPECT_GT(unguarded, 10.0 * clean_max);
  }
}

TEST(GaitLoader, SlowFilesAreInterpolatedNotZeroed) {
  // The file decimated to 100 Hz and 50 Hz (every 6th / 12th row), converted at 100 and 200 Hz:
  // every output sample lies on the full-rate conversion (no empty boxes read as zero).
  std::string err;
  const std::string text = gait_text();
  const auto full = parse_mot(text, "full", err);
  ASSERT_TRUE(full) << err;
  for (const int every : {6, 12}) {
    std::string dec;
    int rows = 0;
    {
      std::istringstream in(text);
      std::string line;
      int row = -2;
      while (std::getline(in, line)) {
        if (row < 0) {
          if (line.rfind("nRows=", 0) == 0) line = "nRows=@";
          dec += line + "\n";
          if (line == "endheader")
            row = -1;
          else if (row == -1)
            row = 0;
          continue;
        }
        if (row % every == 0) {
          dec += line + "\n";
          ++rows;
        }
        ++row;
      }
      dec.replace(dec.find("nRows=@"), 7, "nRows=" + std::to_string(rows));
    }
    const auto slow = parse_mot(dec, "slow", err);
    ASSERT_TRUE(slow) << err;
    for (const double rate : {100.0, 200.0}) {
      GaitConfig cfg;
      cfg.rate_hz = rate;
      cfg.belt_speed_m_s = 0.6;  // the same origin for both
      const Gait gf = must_convert(*full, right_foot_columns(), cfg);
      const Gait gs = must_convert(*slow, right_foot_columns(), cfg);
      ASSERT_GT(gs.samples.size(), 100U);
      double worst = 0.0;
      for (std::size_t i = 0; i < gs.samples.size() && i < gf.samples.size(); ++i) {
        ASSERT_NEAR(gs.samples[i].t_s, gf.samples[i].t_s, 1e-9);
        worst = std::max(worst, std::abs(gs.samples[i].vertical_N - gf.samples[i].vertical_N));
      }
      // The body weight is 657 N; a 50 Hz file interpolated at 200 Hz stays within 6 % of it.
      EXPECT_LT(worst, 0.06 * 67.0 * kGravity_m_s2) << every << " " << rate;
    }
  }
}
