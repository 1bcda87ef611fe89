// SPDX-License-Identifier: Apache-2.0
#pragma once
// The virtual world the VEM stand-in holds: materials and rigid or soft objects, everything in
// the world frame (z up, SI units). Read once from YAML (docs/vem.md lists every field); a bad
// file is refused with a message naming the file, line and field. Not on the real-time path.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "cdli/haptics/contact_set.hpp"

namespace cdli::vem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

struct SceneMaterial {
  std::string name;
  haptics::Material material{};  // id, kind, stiffness per point, damping, friction, restitution
};

// A solid box: centre and orientation (box axes -> world) and full edge lengths.
struct Box {
  Vec3 centre_G{Vec3::Zero()};
  Mat3 R_G{Mat3::Identity()};
  Vec3 size_m{Vec3::Ones()};
};

// A triangle mesh (one-sided: triangles counter-clockwise seen from outside, i.e. from above
// for terrain). The arrays are what ODE reads; they live as long as the scene.
struct TriMesh {
  std::vector<double> vertices_G;      // x, y, z per vertex
  std::vector<std::uint32_t> indices;  // three per triangle
};

enum class ObjectKind : std::uint8_t { kFloor, kBox, kSlope, kStairs, kMat, kTerrain };
const char* to_string(ObjectKind k);

// One object of the scene: what a contact set names (object_id) with one material. Its geometry
// is a plane (floor), one or more boxes (box, slope, stairs, mat) or a mesh (terrain).
struct SceneObject {
  std::string name;
  ObjectKind kind{ObjectKind::kBox};
  std::uint32_t id{0};  // unique, > 0; 0 on the wire means "no object"
  std::uint16_t material_id{0};
  double floor_height_m{0.0};  // kFloor: the plane z = floor_height_m
  std::vector<Box> boxes;
  TriMesh mesh;
};

struct Scene {
  std::string source;  // the file it came from (messages)
  std::vector<SceneMaterial> materials;
  std::vector<SceneObject> objects;
  [[nodiscard]] const SceneMaterial* material(std::uint16_t id) const;
  [[nodiscard]] const SceneObject* object(std::uint32_t id) const;
  // The table sent once (reliable, transient-local) to the host: every scene material.
  [[nodiscard]] haptics::MaterialTable material_table() const;
};

// Reads a scene file; on failure returns nothing and sets `error` to "file:line: field: what".
std::optional<Scene> load_scene(const std::string& path, std::string& error);
// The same from text (tests); `source` names it in messages.
std::optional<Scene> load_scene_text(const std::string& text, const std::string& source, std::string& error);

}  // namespace cdli::vem
