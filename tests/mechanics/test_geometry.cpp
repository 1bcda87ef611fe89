// SPDX-License-Identifier: Apache-2.0
// The shipped configuration loads; bad ones are refused with a message naming the field.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "cdli/mechanics/geometry.hpp"

using namespace cdli::mech;

namespace {

std::string shipped_text() {
  std::ifstream in(default_config_path());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

std::string refuse(const std::string& text) {
  Machine m;
  return load_machine_text(text, m, "cdli.yaml");
}

}  // namespace

TEST(Geometry, ShippedConfigLoadsWithReferenceMachineValues) {
  Machine m;
  ASSERT_EQ(load_machine_file(default_config_path(), m), "");
  EXPECT_EQ(m.tension_min_N, 30.0);
  EXPECT_EQ(m.tension_max_N, 2000.0);
  EXPECT_EQ(m.platform[0].mass_kg, 3.0);
  EXPECT_NEAR(m.platform[0].com_PF.z(), -0.04, 1e-15);
  EXPECT_NEAR(m.platform[1].inertia_cm_PF(1, 1), 0.045, 1e-15);
  EXPECT_NEAR((m.platform[0].ws.hi - m.platform[0].ws.lo).x(), 2.0, 1e-12);
  EXPECT_NEAR((m.platform[0].ws.hi - m.platform[0].ws.lo).y(), 0.6, 1e-12);
  EXPECT_NEAR((m.platform[0].ws.hi - m.platform[0].ws.lo).z(), 1.0, 1e-12);
  EXPECT_NEAR(m.platform[0].ws_tilt_rad, 15.0 * M_PI / 180, 1e-12);
  EXPECT_NEAR(m.reel.m_per_count(), 2.3e-6, 0.01e-6);
  EXPECT_EQ(m.platform[0].name, "left");
  EXPECT_EQ(m.platform[1].side, -1.0);
}

TEST(Geometry, ExplicitUnitsAreConverted) {
  Machine m;
  const std::string t = replace_once(shipped_text(), "min_N: 30 ", "min_N: \"0.03 kN\" ");
  ASSERT_EQ(load_machine_text(t, m), "");
  EXPECT_NEAR(m.tension_min_N, 30.0, 1e-12);
}

TEST(Geometry, MissingFieldIsNamed) {
  const std::string e = refuse(replace_once(shipped_text(), "    mass_kg: 3.0", "    mass_x: 3.0"));
  EXPECT_NE(e.find("platforms[0].mass_kg: missing"), std::string::npos) << e;
}

TEST(Geometry, WrongUnitIsNamed) {
  const std::string e = refuse(replace_once(shipped_text(), "max_N: 2000", "max_N: \"2000 mm\""));
  EXPECT_NE(e.find("tension.max_N: unit 'mm' is not a force"), std::string::npos) << e;
}

TEST(Geometry, ValueInTheWrongUnitIsOutOfRange) {
  // 3000 for mass_kg: grams written as kilograms.
  const std::string e = refuse(replace_once(shipped_text(), "    mass_kg: 3.0", "    mass_kg: 3000"));
  EXPECT_NE(e.find("platforms[0].mass_kg: value 3000 outside"), std::string::npos) << e;
}

TEST(Geometry, AnchorOutsideTheFrameIsRefused) {
  std::string t = shipped_text();
  const auto at = t.find("anchor_m: [", t.find("platforms:"));
  const auto end = t.find(']', at);
  t.replace(at, end - at + 1, "anchor_m: [9.0, 0, 1.0]");
  const std::string e = refuse(t);
  EXPECT_NE(e.find("platforms[0].cables[0].anchor_m"), std::string::npos) << e;
}

TEST(Geometry, RankDeficientGeometryIsRefused) {
  // Attachments on one line of the platform and anchors on one line of the frame: every cable
  // meets both lines, so the wrenches span at most 4 dimensions.
  std::string t = shipped_text();
  std::string out;
  std::istringstream in(t);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    if (line.find("anchor_m:") != std::string::npos && n < kCables) {
      line = "      - {anchor_m: [" + std::to_string(-2.0 + 0.5 * n) + ", 1.0, 2.5], attach_PF_m: [0, 0, " +
             std::to_string(-0.006 * n) + "]}";
      ++n;
    }
    out += line + "\n";
  }
  const std::string e = refuse(out);
  EXPECT_NE(e.find("platforms[0].cables"), std::string::npos) << e;
  EXPECT_NE(e.find("rank-deficient"), std::string::npos) << e;
}

TEST(Geometry, WrongCableCountIsRefused) {
  std::string t = shipped_text();
  const auto a = t.find("      - {anchor_m:");
  const auto b = t.find('\n', a);
  t.erase(a, b - a + 1);
  const std::string e = refuse(t);
  EXPECT_NE(e.find("platforms[0].cables: expected exactly 8 cables"), std::string::npos) << e;
}

TEST(Geometry, TensionLimitsMustBeOrdered) {
  const std::string e = refuse(replace_once(shipped_text(), "max_N: 2000", "max_N: 20"));
  EXPECT_NE(e.find("tension.max_N: must exceed tension.min_N"), std::string::npos) << e;
}

TEST(Geometry, UnreadableFileIsReported) {
  Machine m;
  EXPECT_NE(load_machine_file("/nonexistent/cdli.yaml", m).find("cannot open"), std::string::npos);
}
