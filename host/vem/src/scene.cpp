// SPDX-License-Identifier: Apache-2.0
#include "cdli/vem/scene.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace cdli::vem {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Internal only: every check below throws it; load_scene_text turns it into the message.
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& field, const std::string& what) const {
    std::string where = source_;
    if (at.IsDefined() && at.Mark().line >= 0) where += ":" + std::to_string(at.Mark().line + 1);
    throw SceneError(where + ": " + field + ": " + what);
  }

  YAML::Node child(const YAML::Node& n, const std::string& path, const char* key) const {
    const YAML::Node c = optional(n, path, key);
    if (!c.IsDefined()) fail(n, join(path, key), "missing");
    return c;
  }

  YAML::Node optional(const YAML::Node& n, const std::string& path, const char* key) const {
    if (!n.IsMap()) fail(n, path.empty() ? "<top>" : path, "expected a mapping");
    YAML::Node c = n[key];
    if (c.IsDefined() && c.IsNull()) fail(n, join(path, key), "empty");
    return c;
  }

  double scalar(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(n, field, "expected a number");
    const std::string& s = n.Scalar();
    std::istringstream in(s);
    double v = 0.0;
    std::string rest;
    std::string lower;
    for (char ch : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos) fail(n, field, "not finite");
    if (!(in >> v) || (in >> rest)) fail(n, field, "'" + s + "' is not a number");
    if (!std::isfinite(v)) fail(n, field, "not finite");
    return v;
  }

  double num(const YAML::Node& parent, const std::string& path, const char* key, double lo, double hi) const {
    const YAML::Node n = child(parent, path, key);
    return check(n, join(path, key), scalar(n, join(path, key)), lo, hi);
  }

  double num_or(const YAML::Node& parent, const std::string& path, const char* key, double lo, double hi,
                double dflt) const {
    const YAML::Node n = optional(parent, path, key);
    if (!n.IsDefined()) return dflt;
    return check(n, join(path, key), scalar(n, join(path, key)), lo, hi);
  }

  int integer(const YAML::Node& parent, const std::string& path, const char* key, int lo, int hi) const {
    const YAML::Node n = child(parent, path, key);
    return to_int(n, join(path, key), lo, hi);
  }

  int to_int(const YAML::Node& n, const std::string& field, int lo, int hi) const {
    const double v = scalar(n, field);
    if (v != std::floor(v)) fail(n, field, "expected a whole number");
    return static_cast<int>(check(n, field, v, lo, hi));
  }

  Vec3 vec3(const YAML::Node& parent, const std::string& path, const char* key, double lo, double hi) const {
    const YAML::Node n = child(parent, path, key);
    return vec3_of(n, join(path, key), lo, hi);
  }

  Vec3 vec3_or(const YAML::Node& parent, const std::string& path, const char* key, double lo, double hi,
               const Vec3& dflt) const {
    const YAML::Node n = optional(parent, path, key);
    if (!n.IsDefined()) return dflt;
    return vec3_of(n, join(path, key), lo, hi);
  }

  std::string text(const YAML::Node& parent, const std::string& path, const char* key) const {
    const YAML::Node n = child(parent, path, key);
    if (!n.IsScalar() || n.Scalar().empty()) fail(n, join(path, key), "expected a name");
    return n.Scalar();
  }

  static std::string join(const std::string& path, const char* key) { return path.empty() ? key : path + "." + key; }

 private:
  double check(const YAML::Node& n, const std::string& field, double v, double lo, double hi) const {
    if (v < lo || v > hi) {
      std::ostringstream m;
      m << "value " << v << " outside [" << lo << ", " << hi << "]";
      fail(n, field, m.str());
    }
    return v;
  }

  Vec3 vec3_of(const YAML::Node& n, const std::string& field, double lo, double hi) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, field, "expected a list of 3 numbers");
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string f = field + "[" + std::to_string(i) + "]";
      v[static_cast<Eigen::Index>(i)] = check(n[i], f, scalar(n[i], f), lo, hi);
    }
    return v;
  }

  std::string source_;
};

Mat3 rpy(const Vec3& rpy_rad) {
  return (Eigen::AngleAxisd(rpy_rad.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(rpy_rad.y(), Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

constexpr double kBig = 1.0e4;  // a world coordinate bound, m

void read_material(const Reader& r, const YAML::Node& n, const std::string& path, SceneMaterial& out) {
  out.name = r.text(n, path, "name");
  haptics::Material& m = out.material;
  m.id = static_cast<std::uint16_t>(r.integer(n, path, "id", 1, 65535));
  const YAML::Node kind = r.child(n, path, "kind");
  const std::string k = kind.IsScalar() ? kind.Scalar() : "";
  if (k == "rigid") {
    m.kind = haptics::MaterialKind::kRigid;
  } else if (k == "soft") {
    m.kind = haptics::MaterialKind::kSoft;
  } else {
    r.fail(kind, path + ".kind", "expected 'rigid' or 'soft'");
  }
  m.stiffness_N_m = r.num(n, path, "stiffness_N_m", 1.0, 1.0e8);
  m.damping_N_s_m = r.num(n, path, "damping_N_s_m", 0.0, 1.0e6);
  m.inertia_kg = r.num_or(n, path, "inertia_kg", 0.0, 100.0, 0.0);
  m.mu_s = r.num(n, path, "mu_s", 0.0, 5.0);
  m.mu_c = r.num(n, path, "mu_c", 0.0, 5.0);
  if (m.mu_c > m.mu_s) r.fail(r.child(n, path, "mu_c"), path + ".mu_c", "kinetic friction above static friction");
  m.restitution = r.num(n, path, "restitution", 0.0, 1.0);
}

Box read_box(const Reader& r, const YAML::Node& n, const std::string& path) {
  Box b;
  b.centre_G = r.vec3(n, path, "centre_m", -kBig, kBig);
  b.size_m = r.vec3(n, path, "size_m", 1e-3, 2.0 * kBig);
  b.R_G = rpy(r.vec3_or(n, path, "rpy_deg", -360.0, 360.0, Vec3::Zero()) * (kPi / 180.0));
  return b;
}

// Unit heading in the xy plane from heading_deg (0: +x).
Vec3 heading(const Reader& r, const YAML::Node& n, const std::string& path) {
  const double h = r.num_or(n, path, "heading_deg", -360.0, 360.0, 0.0) * (kPi / 180.0);
  return {std::cos(h), std::sin(h), 0.0};
}

// A tilted box whose top face runs from `start` (mid-width) over `length_m` horizontally along d
// while rising `rise_m`.
void read_slope(const Reader& r, const YAML::Node& n, const std::string& path, SceneObject& o) {
  const Vec3 start = r.vec3(n, path, "start_m", -kBig, kBig);
  const Vec3 d = heading(r, n, path);
  const double length = r.num(n, path, "length_m", 0.01, kBig);
  const double rise = r.num(n, path, "rise_m", -kBig, kBig);
  if (std::abs(rise) > length) r.fail(r.child(n, path, "rise_m"), path + ".rise_m", "steeper than 45 degrees");
  const double width = r.num(n, path, "width_m", 0.01, kBig);
  const double thickness = r.num_or(n, path, "thickness_m", 0.01, kBig, 0.2);
  const Vec3 run = length * d + rise * Vec3::UnitZ();
  Box b;
  b.R_G.col(0) = run.normalized();
  b.R_G.col(1) = Vec3::UnitZ().cross(d);
  b.R_G.col(2) = b.R_G.col(0).cross(b.R_G.col(1));
  b.size_m = Vec3(run.norm(), width, thickness);
  b.centre_G = start + 0.5 * run - 0.5 * thickness * b.R_G.col(2);
  o.boxes.push_back(b);
}

// Solid steps: box k spans from riser k to the end of the top landing, from the base up to the
// tread of step k, so no inner face is ever exposed.
void read_stairs(const Reader& r, const YAML::Node& n, const std::string& path, SceneObject& o) {
  const Vec3 start = r.vec3(n, path, "start_m", -kBig, kBig);
  const Vec3 d = heading(r, n, path);
  const int steps = r.integer(n, path, "steps", 1, 100);
  const double rise = r.num(n, path, "rise_m", 0.005, 1.0);
  const double run = r.num(n, path, "run_m", 0.05, 10.0);
  const double width = r.num(n, path, "width_m", 0.05, kBig);
  const double landing = r.num_or(n, path, "landing_m", 0.05, kBig, run);
  const Vec3 lateral = Vec3::UnitZ().cross(d);
  const double end = (steps - 1) * run + landing;
  for (int k = 0; k < steps; ++k) {
    Box b;
    b.R_G.col(0) = d;
    b.R_G.col(1) = lateral;
    b.R_G.col(2) = Vec3::UnitZ();
    const double from = k * run;
    const double top = (k + 1) * rise;
    b.size_m = Vec3(end - from, width, top);
    b.centre_G = start + 0.5 * (from + end) * d + 0.5 * top * Vec3::UnitZ();
    o.boxes.push_back(b);
  }
}

// A height grid written as a triangle mesh: rows along y, each row a list of heights along x.
void read_terrain(const Reader& r, const YAML::Node& n, const std::string& path, SceneObject& o) {
  const Vec3 origin = r.vec3(n, path, "origin_m", -kBig, kBig);
  const double spacing = r.num(n, path, "spacing_m", 0.005, 100.0);
  std::vector<std::vector<double>> h;
  const YAML::Node rows = r.optional(n, path, "heights_m");
  const YAML::Node gen = r.optional(n, path, "generate");
  if (rows.IsDefined() == gen.IsDefined()) r.fail(n, path, "expected exactly one of 'heights_m' and 'generate'");
  constexpr int kMaxSide = 400;
  if (rows.IsDefined()) {
    const std::string f = path + ".heights_m";
    if (!rows.IsSequence() || rows.size() < 2 || rows.size() > kMaxSide) {
      r.fail(rows, f, "expected 2 to 400 rows of heights");
    }
    for (std::size_t j = 0; j < rows.size(); ++j) {
      const std::string fj = f + "[" + std::to_string(j) + "]";
      const YAML::Node row = rows[j];
      if (!row.IsSequence() || row.size() < 2 || row.size() > kMaxSide) r.fail(row, fj, "expected 2 to 400 heights");
      if (j > 0 && row.size() != h[0].size()) r.fail(row, fj, "rows of different lengths");
      std::vector<double> v;
      for (std::size_t i = 0; i < row.size(); ++i) {
        const double z = r.scalar(row[i], fj + "[" + std::to_string(i) + "]");
        if (std::abs(z) > 100.0) r.fail(row[i], fj + "[" + std::to_string(i) + "]", "height beyond 100 m");
        v.push_back(z);
      }
      h.push_back(std::move(v));
    }
  } else {
    const std::string g = path + ".generate";
    const int nx = r.integer(gen, g, "nx", 2, kMaxSide);
    const int ny = r.integer(gen, g, "ny", 2, kMaxSide);
    const double amp = r.num(gen, g, "amplitude_m", 0.0, 10.0);
    const double wl = r.num(gen, g, "wavelength_m", 0.01, 1000.0);
    // Two crossed waves of incommensurate wavelengths: bumps and saddles, deterministic.
    for (int j = 0; j < ny; ++j) {
      std::vector<double> v;
      for (int i = 0; i < nx; ++i) {
        const double x = i * spacing;
        const double y = j * spacing;
        v.push_back(0.5 * amp * (std::sin(2.0 * kPi * x / wl) + std::sin(2.0 * kPi * y / (0.618 * wl) + 1.0)));
      }
      h.push_back(std::move(v));
    }
  }
  const std::size_t ny = h.size();
  const std::size_t nx = h[0].size();
  for (std::size_t j = 0; j < ny; ++j) {
    for (std::size_t i = 0; i < nx; ++i) {
      o.mesh.vertices_G.push_back(origin.x() + static_cast<double>(i) * spacing);
      o.mesh.vertices_G.push_back(origin.y() + static_cast<double>(j) * spacing);
      o.mesh.vertices_G.push_back(origin.z() + h[j][i]);
    }
  }
  for (std::size_t j = 0; j + 1 < ny; ++j) {
    for (std::size_t i = 0; i + 1 < nx; ++i) {
      const auto v00 = static_cast<std::uint32_t>(j * nx + i);
      const auto v10 = v00 + 1;
      const auto v01 = static_cast<std::uint32_t>(v00 + nx);
      const auto v11 = v01 + 1;
      // Counter-clockwise from above: the outward side is up.
      for (std::uint32_t k : {v00, v10, v11, v00, v11, v01}) o.mesh.indices.push_back(k);
    }
  }
}

Scene read_scene(const Reader& r, const YAML::Node& root, const std::string& source) {
  Scene s;
  s.source = source;
  if (!root.IsMap()) r.fail(root, "<top>", "expected a mapping with 'materials' and 'objects'");
  const YAML::Node mats = r.child(root, "", "materials");
  if (!mats.IsSequence() || mats.size() == 0) r.fail(mats, "materials", "expected a non-empty list");
  if (mats.size() > static_cast<std::size_t>(haptics::kMaxMaterials)) {
    r.fail(mats, "materials", "more than " + std::to_string(haptics::kMaxMaterials) + " materials");
  }
  for (std::size_t i = 0; i < mats.size(); ++i) {
    const std::string path = "materials[" + std::to_string(i) + "]";
    SceneMaterial m;
    read_material(r, mats[i], path, m);
    for (const SceneMaterial& o : s.materials) {
      if (o.name == m.name) r.fail(mats[i], path + ".name", "'" + m.name + "' used twice");
      if (o.material.id == m.material.id) r.fail(mats[i], path + ".id", "id used twice");
    }
    s.materials.push_back(m);
  }
  const YAML::Node objs = r.child(root, "", "objects");
  if (!objs.IsSequence() || objs.size() == 0) r.fail(objs, "objects", "expected a non-empty list");
  std::set<std::uint32_t> ids;
  for (std::size_t i = 0; i < objs.size(); ++i) {
    const std::string path = "objects[" + std::to_string(i) + "]";
    const YAML::Node n = objs[i];
    SceneObject o;
    o.name = r.text(n, path, "name");
    for (const SceneObject& other : s.objects) {
      if (other.name == o.name) r.fail(n, path + ".name", "'" + o.name + "' used twice");
    }
    const YAML::Node idn = r.optional(n, path, "id");
    o.id = idn.IsDefined() ? static_cast<std::uint32_t>(r.to_int(idn, path + ".id", 1, 1000000))
                           : static_cast<std::uint32_t>(i + 1);
    if (!ids.insert(o.id).second) r.fail(n, path + ".id", "id " + std::to_string(o.id) + " used twice");
    const YAML::Node mat = r.child(n, path, "material");
    const SceneMaterial* sm = nullptr;
    for (const SceneMaterial& m : s.materials) {
      if (mat.IsScalar() && m.name == mat.Scalar()) sm = &m;
    }
    if (sm == nullptr)
      r.fail(mat, path + ".material", "no material named '" + (mat.IsScalar() ? mat.Scalar() : "") + "'");
    o.material_id = sm->material.id;
    const YAML::Node kind = r.child(n, path, "kind");
    const std::string k = kind.IsScalar() ? kind.Scalar() : "";
    if (k == "floor") {
      o.kind = ObjectKind::kFloor;
      o.floor_height_m = r.num_or(n, path, "height_m", -kBig, kBig, 0.0);
    } else if (k == "box") {
      o.kind = ObjectKind::kBox;
      o.boxes.push_back(read_box(r, n, path));
    } else if (k == "mat") {
      o.kind = ObjectKind::kMat;
      if (sm->material.kind != haptics::MaterialKind::kSoft) {
        r.fail(mat, path + ".material", "a mat needs a soft material, '" + sm->name + "' is rigid");
      }
      o.boxes.push_back(read_box(r, n, path));
    } else if (k == "slope") {
      o.kind = ObjectKind::kSlope;
      read_slope(r, n, path, o);
    } else if (k == "stairs") {
      o.kind = ObjectKind::kStairs;
      read_stairs(r, n, path, o);
    } else if (k == "terrain") {
      o.kind = ObjectKind::kTerrain;
      read_terrain(r, n, path, o);
    } else {
      r.fail(kind, path + ".kind", "'" + k + "' is not one of floor, box, slope, stairs, mat, terrain");
    }
    s.objects.push_back(std::move(o));
  }
  return s;
}

}  // namespace

const char* to_string(ObjectKind k) {
  switch (k) {
    case ObjectKind::kFloor:
      return "floor";
    case ObjectKind::kBox:
      return "box";
    case ObjectKind::kSlope:
      return "slope";
    case ObjectKind::kStairs:
      return "stairs";
    case ObjectKind::kMat:
      return "mat";
    case ObjectKind::kTerrain:
      return "terrain";
  }
  return "?";
}

const SceneMaterial* Scene::material(std::uint16_t id) const {
  for (const SceneMaterial& m : materials) {
    if (m.material.id == id) return &m;
  }
  return nullptr;
}

const SceneObject* Scene::object(std::uint32_t id) const {
  for (const SceneObject& o : objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

haptics::MaterialTable Scene::material_table() const {
  haptics::MaterialTable t;
  t.version = 1;
  for (const SceneMaterial& m : materials) (void)t.put(m.material);
  return t;
}

std::optional<Scene> load_scene_text(const std::string& text, const std::string& source, std::string& error) {
  const Reader r(source);
  try {
    const YAML::Node root = YAML::Load(text);
    Scene s = read_scene(r, root, source);
    // MaterialTable::put applies the haptics side's own physical checks: the table must take all.
    if (s.material_table().count != static_cast<int>(s.materials.size())) {
      error = source + ": materials: a material the host would refuse (see haptics MaterialTable::put)";
      return std::nullopt;
    }
    return s;
  } catch (const SceneError& e) {
    error = e.what();
  } catch (const YAML::Exception& e) {
    error = source + ":" + std::to_string(e.mark.line + 1) + ": YAML: " + e.msg;
  }
  return std::nullopt;
}

std::optional<Scene> load_scene(const std::string& path, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open the scene file";
    return std::nullopt;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return load_scene_text(ss.str(), path, error);
}

}  // namespace cdli::vem
