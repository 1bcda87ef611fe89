// SPDX-License-Identifier: Apache-2.0
// Scene loading: the shipped scenes (the demo walk's profile against hand-computed heights),
// the generated and listed terrain meshes, and one refused file per bad field, each message
// naming the line and the field.
#include <cmath>
#include <vector>

#include "common.hpp"

using namespace cdli::vem;
using namespace cdli::vem::testing;

namespace {

const std::vector<std::string> kBase = {
    "materials:",                // 1
    "  - name: concrete",        // 2
    "    id: 1",                 // 3
    "    kind: rigid",           // 4
    "    stiffness_N_m: 1.0e5",  // 5
    "    damping_N_s_m: 500",    // 6
    "    mu_s: 0.8",             // 7
    "    mu_c: 0.6",             // 8
    "    restitution: 0.2",      // 9
    "objects:",                  // 10
    "  - name: floor",           // 11
    "    kind: floor",           // 12
    "    material: concrete",    // 13
    "  - name: stairs",          // 14
    "    kind: stairs",          // 15
    "    material: concrete",    // 16
    "    start_m: [1, 0, 0]",    // 17
    "    steps: 3",              // 18
    "    rise_m: 0.15",          // 19
    "    run_m: 0.3",            // 20
    "    width_m: 1.0",          // 21
};

// The base text with line `line` (1-based) replaced; an empty replacement deletes it.
std::string mutate(int line, const std::string& with) {
  std::string s;
  for (int i = 1; i <= static_cast<int>(kBase.size()); ++i) {
    if (i == line) {
      if (!with.empty()) s += with + "\n";
    } else {
      s += kBase[static_cast<std::size_t>(i - 1)] + "\n";
    }
  }
  return s;
}

double ground_z(const World& w, double x, double y) {
  GroundHit g;
  EXPECT_TRUE(w.ground(x, y, g)) << x << " " << y;
  return g.z_m;
}

}  // namespace

TEST(Scene, BaseTextLoads) {
  std::string error;
  const auto s = load_scene_text(mutate(0, ""), "test.yaml", error);
  ASSERT_TRUE(s.has_value()) << error;
  ASSERT_EQ(s->objects.size(), 2U);
  EXPECT_EQ(s->objects[1].kind, ObjectKind::kStairs);
  EXPECT_EQ(s->objects[1].boxes.size(), 3U);
  EXPECT_EQ(s->objects[1].id, 2U);  // ids default to the 1-based position
}

struct BadCase {
  const char* name;
  int line;
  const char* with;
  const char* expect;  // "test.yaml:L: field: ..." prefix and words of the message
};

TEST(Scene, EveryBadFieldIsNamedWithItsLine) {
  const BadCase cases[] = {
      {"kind", 4, "    kind: metal", "test.yaml:4: materials[0].kind: expected 'rigid' or 'soft'"},
      {"stiffness_negative", 5, "    stiffness_N_m: -3", "test.yaml:5: materials[0].stiffness_N_m: value -3 outside"},
      {"stiffness_nan", 5, "    stiffness_N_m: .nan", "test.yaml:5: materials[0].stiffness_N_m: not finite"},
      {"stiffness_text", 5, "    stiffness_N_m: hard",
       "test.yaml:5: materials[0].stiffness_N_m: 'hard' is not a number"},
      {"stiffness_missing", 5, "", "test.yaml:2: materials[0].stiffness_N_m: missing"},
      {"mu_c_above_mu_s", 8, "    mu_c: 0.9", "test.yaml:8: materials[0].mu_c: kinetic friction above static"},
      {"restitution_range", 9, "    restitution: 1.5", "test.yaml:9: materials[0].restitution: value 1.5 outside"},
      {"id_zero", 3, "    id: 0", "test.yaml:3: materials[0].id: value 0 outside"},
      {"unknown_material", 13, "    material: gold", "test.yaml:13: objects[0].material: no material named 'gold'"},
      {"unknown_kind", 15, "    kind: ramp", "test.yaml:15: objects[1].kind: 'ramp' is not one of"},
      {"steps_fraction", 18, "    steps: 2.5", "test.yaml:18: objects[1].steps: expected a whole number"},
      {"steps_zero", 18, "    steps: 0", "test.yaml:18: objects[1].steps: value 0 outside"},
      {"rise_missing", 19, "", "test.yaml:14: objects[1].rise_m: missing"},
      {"start_two_numbers", 17, "    start_m: [1, 0]",
       "test.yaml:17: objects[1].start_m: expected a list of 3 numbers"},
      {"start_bad_element", 17, "    start_m: [1, x, 0]", "test.yaml:17: objects[1].start_m[1]: 'x' is not a number"},
      {"duplicate_name", 14, "  - name: floor", "test.yaml:14: objects[1].name: 'floor' used twice"},
      {"empty_value", 20, "    run_m:", "test.yaml:14: objects[1].run_m: empty"},
      {"broken_yaml", 17, "    start_m: [1, 0, 0", "test.yaml:18: YAML:"},
  };
  for (const BadCase& c : cases) {
    std::string error;
    const auto s = load_scene_text(mutate(c.line, c.with), "test.yaml", error);
    EXPECT_FALSE(s.has_value()) << c.name;
    EXPECT_NE(error.find(c.expect), std::string::npos) << c.name << ": got '" << error << "'";
  }
}

TEST(Scene, BadObjectsOfEachKindAreNamed) {
  const std::string mats =
      "materials:\n"
      "  - {name: c, id: 1, kind: rigid, stiffness_N_m: 1e5, damping_N_s_m: 1, mu_s: 1, mu_c: 1, restitution: 0}\n"
      "  - {name: foam, id: 2, kind: soft, stiffness_N_m: 5e3, damping_N_s_m: 1, mu_s: 1, mu_c: 1, restitution: 0}\n"
      "objects:\n";
  struct Obj {
    const char* name;
    const char* yaml;
    const char* expect;
  };
  const Obj objs[] = {
      {"mat_rigid", "  - {name: m, kind: mat, material: c, centre_m: [0, 0, 0], size_m: [1, 1, 0.05]}",
       "test.yaml:5: objects[0].material: a mat needs a soft material"},
      {"box_size_zero", "  - {name: b, kind: box, material: c, centre_m: [0, 0, 0], size_m: [1, 0, 1]}",
       "test.yaml:5: objects[0].size_m[1]: value 0 outside"},
      {"slope_steep", "  - {name: s, kind: slope, material: c, start_m: [0, 0, 0], length_m: 1, rise_m: 2, width_m: 1}",
       "test.yaml:5: objects[0].rise_m: steeper than 45 degrees"},
      {"terrain_both",
       "  - {name: t, kind: terrain, material: c, origin_m: [0, 0, 0], spacing_m: 1, heights_m: "
       "[[0, 0], [0, 0]], generate: {nx: 2, ny: 2, amplitude_m: 0, wavelength_m: 1}}",
       "test.yaml:5: objects[0]: expected exactly one of 'heights_m' and 'generate'"},
      {"terrain_ragged",
       "  - {name: t, kind: terrain, material: c, origin_m: [0, 0, 0], spacing_m: 1, heights_m: "
       "[[0, 0], [0, 0, 0]]}",
       "test.yaml:5: objects[0].heights_m[1]: rows of different lengths"},
      {"terrain_nx",
       "  - {name: t, kind: terrain, material: c, origin_m: [0, 0, 0], spacing_m: 1, generate: "
       "{nx: 1, ny: 2, amplitude_m: 0, wavelength_m: 1}}",
       "test.yaml:5: objects[0].generate.nx: value 1 outside"},
      {"id_twice", "  - {name: a, id: 4, kind: floor, material: c}\n  - {name: b, id: 4, kind: floor, material: c}",
       "test.yaml:6: objects[1].id: id 4 used twice"},
  };
  for (const Obj& o : objs) {
    std::string error;
    const auto s = load_scene_text(mats + o.yaml + "\n", "test.yaml", error);
    EXPECT_FALSE(s.has_value()) << o.name;
    EXPECT_NE(error.find(o.expect), std::string::npos) << o.name << ": got '" << error << "'";
  }
  std::string error;
  EXPECT_FALSE(load_scene("/nonexistent/scene.yaml", error).has_value());
  EXPECT_NE(error.find("/nonexistent/scene.yaml: cannot open"), std::string::npos) << error;
  EXPECT_FALSE(load_scene_text("[1, 2]", "test.yaml", error).has_value());
  EXPECT_NE(error.find("test.yaml:1: <top>"), std::string::npos) << error;
}

TEST(Scene, ShippedScenesLoadWithTheirMaterials) {
  for (const char* name : {"demo.yaml", "floor.yaml", "mat.yaml", "terrain.yaml"}) {
    std::string error;
    const auto s = load_scene(scene_path(name), error);
    ASSERT_TRUE(s.has_value()) << error;
    const cdli::haptics::MaterialTable t = s->material_table();
    EXPECT_EQ(t.count, static_cast<int>(s->materials.size())) << name;
    for (const SceneObject& o : s->objects) EXPECT_NE(t.find(o.material_id), nullptr) << name << " " << o.name;
  }
  const Scene mat = shipped("mat.yaml");
  ASSERT_EQ(mat.objects.size(), 2U);
  EXPECT_EQ(mat.material(mat.objects[1].material_id)->material.kind, cdli::haptics::MaterialKind::kSoft);
}

// GIVEN the demo scene WHEN the ground is sampled along both feet's lines THEN the heights are
// the hand-computed profile: floor, 4 m slope up 0.28 m, 3 m plateau, 4 m down, floor, 3 stairs
// of 0.15 m every 0.60 m from x = 22 m, then the landing at 0.45 m to beyond 72 m.
TEST(Scene, DemoWalkProfileMatchesHandComputedHeights) {
  const World w(shipped("demo.yaml"));
  for (double y : {-0.15, 0.15}) {
    EXPECT_NEAR(ground_z(w, 3.0, y), 0.0, 1e-9);
    EXPECT_NEAR(ground_z(w, 7.0, y), 0.28 * 1.0 / 4.0, 1e-6);
    EXPECT_NEAR(ground_z(w, 9.5, y), 0.28 * 3.5 / 4.0, 1e-6);
    EXPECT_NEAR(ground_z(w, 11.5, y), 0.28, 1e-6);
    EXPECT_NEAR(ground_z(w, 15.0, y), 0.28 * 2.0 / 4.0, 1e-6);
    EXPECT_NEAR(ground_z(w, 20.0, y), 0.0, 1e-9);
    EXPECT_NEAR(ground_z(w, 22.3, y), 0.15, 1e-9);
    EXPECT_NEAR(ground_z(w, 22.9, y), 0.30, 1e-9);
    EXPECT_NEAR(ground_z(w, 23.5, y), 0.45, 1e-9);
    EXPECT_NEAR(ground_z(w, 75.0, y), 0.45, 1e-9);
  }
  // The climbable-stairs rule of the walk: count the jumps of the profile every 5 mm.
  int jumps = 0;
  double last_jump_x = -1.0;
  double min_tread = 1e9;
  double prev = ground_z(w, 0.0, 0.15);
  for (int i = 1; i <= 16000; ++i) {
    const double x = 0.005 * i;
    const double z = ground_z(w, x, 0.15);
    if (z - prev > 0.02) {
      EXPECT_LE(z - prev, 0.17 + 1e-9) << x;
      if (last_jump_x >= 0.0) min_tread = std::min(min_tread, x - last_jump_x);
      last_jump_x = x;
      ++jumps;
      EXPECT_LT(x, 40.0);
    }
    EXPECT_LT(std::abs(z - prev), 0.2);
    prev = z;
  }
  EXPECT_EQ(jumps, 3);
  EXPECT_GE(min_tread, 0.28);
  GroundHit g;
  ASSERT_TRUE(w.ground(8.0, 0.0, g));
  EXPECT_NEAR(std::atan2(-g.n_G.x(), g.n_G.z()), std::atan2(0.28, 4.0), 1e-9);  // the slope's normal
}

TEST(Scene, TerrainMeshFromGeneratedAndListedHeights) {
  const Scene s = shipped("terrain.yaml");
  const SceneObject& bumps = s.objects[1];
  EXPECT_EQ(bumps.mesh.vertices_G.size(), 3U * 101U * 61U);
  EXPECT_EQ(bumps.mesh.indices.size(), 3U * 2U * 100U * 60U);
  // Every triangle faces up (counter-clockwise from above).
  for (const SceneObject* o : {&s.objects[1], &s.objects[2]}) {
    const auto& v = o->mesh.vertices_G;
    const auto& ix = o->mesh.indices;
    for (std::size_t t = 0; t < ix.size(); t += 3) {
      const Vec3 a(v[3 * ix[t]], v[3 * ix[t] + 1], v[3 * ix[t] + 2]);
      const Vec3 b(v[3 * ix[t + 1]], v[3 * ix[t + 1] + 1], v[3 * ix[t + 1] + 2]);
      const Vec3 c(v[3 * ix[t + 2]], v[3 * ix[t + 2] + 1], v[3 * ix[t + 2] + 2]);
      ASSERT_GT((b - a).cross(c - a).z(), 0.0) << o->name << " triangle " << t / 3;
    }
  }
  // The listed hump: its centre vertex at (5.5, 0.0) is 0.03 m high, the ray finds it; halfway
  // to an edge the triangle interpolates linearly.
  // ODE's ray-mesh test runs in single precision: 1e-6 m.
  const World w(s);
  EXPECT_NEAR(ground_z(w, 5.5, 0.0), 0.03, 1e-6);
  EXPECT_NEAR(ground_z(w, 5.75, 0.0), 0.015, 1e-6);
  // The generated grid: vertex (i, j) = (2, 3) at origin + spacing (i, j), height by the formula.
  const double x = 2 * 0.05;
  const double y = 3 * 0.05;
  const double h = 0.5 * 0.04 * (std::sin(2 * M_PI * x / 0.8) + std::sin(2 * M_PI * y / (0.618 * 0.8) + 1.0));
  EXPECT_NEAR(ground_z(w, -1.0 + x, -1.5 + y), h, 1e-6);
}
