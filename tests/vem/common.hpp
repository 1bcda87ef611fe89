// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared helpers of the VEM tests: the shipped scenes, poses, the case count.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "cdli/vem/vem.hpp"

namespace cdli::vem::testing {

inline std::string scene_path(const std::string& name) {
  return std::string(CDLI_SCENE_DIR) + "/" + name;
}

inline Scene shipped(const std::string& name) {
  std::string error;
  auto s = load_scene(scene_path(name), error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? *s : Scene{};
}

inline Scene from_text(const std::string& text) {
  std::string error;
  auto s = load_scene_text(text, "test.yaml", error);
  EXPECT_TRUE(s.has_value()) << error;
  return s ? *s : Scene{};
}

inline Mat3 rpy_rad(double r, double p, double y) {
  return (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) *
          Eigen::AngleAxisd(r, Vec3::UnitX()))
      .toRotationMatrix();
}

inline Eigen::Isometry3d pose(const Vec3& p, const Mat3& R = Mat3::Identity()) {
  Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
  x.translation() = p;
  x.linear() = R;
  return x;
}

inline int cases() {
  const char* e = std::getenv("CDLI_VEM_CASES");
  return e != nullptr ? std::atoi(e) : 400;
}

inline const char* kFloorText = R"(
materials:
  - {name: concrete, id: 1, kind: rigid, stiffness_N_m: 1.0e5, damping_N_s_m: 500, mu_s: 0.8, mu_c: 0.6, restitution: 0.2}
objects:
  - {name: floor, kind: floor, material: concrete}
)";

}  // namespace cdli::vem::testing
