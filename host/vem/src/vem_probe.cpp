// SPDX-License-Identifier: Apache-2.0
// cdli-vem-probe: loads a scene, puts one foot at a world pose, prints what the VEM would send.
//   cdli-vem-probe SCENE.yaml x y z [roll_deg pitch_deg yaw_deg]
// The pose is that of the foot's F/T origin (G_PF, the sole's centre) in the world frame.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cdli/vem/vem.hpp"

namespace {

bool number(const char* s, double& v) {
  char* end = nullptr;
  v = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(v);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 && argc != 8) {
    std::fprintf(stderr, "usage: %s SCENE.yaml x_m y_m z_m [roll_deg pitch_deg yaw_deg]\n", argv[0]);
    return 2;
  }
  double v[6] = {0, 0, 0, 0, 0, 0};
  for (int i = 2; i < argc; ++i) {
    if (!number(argv[i], v[i - 2])) {
      std::fprintf(stderr, "%s: argument %d '%s' is not a finite number\n", argv[0], i, argv[i]);
      return 2;
    }
  }
  std::string error;
  const auto scene = cdli::vem::load_scene(argv[1], error);
  if (!scene) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  cdli::vem::Vem vem(*scene);
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = cdli::vem::Vec3(v[0], v[1], v[2]);
  pose.linear() = (Eigen::AngleAxisd(v[5] * kDeg, cdli::vem::Vec3::UnitZ()) *
                   Eigen::AngleAxisd(v[4] * kDeg, cdli::vem::Vec3::UnitY()) *
                   Eigen::AngleAxisd(v[3] * kDeg, cdli::vem::Vec3::UnitX()))
                      .toRotationMatrix();
  // The probe's foot is the left one, the lab frame the world (world_from_lab = identity).
  const auto& o = vem.step(0, {pose, pose}, Eigen::Isometry3d::Identity());
  const cdli::haptics::ContactSet& s = o.set[0];
  const cdli::vem::SceneObject* obj = scene->object(s.object_id);
  const cdli::vem::SceneMaterial* mat = scene->material(s.material.id);
  std::printf("scene %s: %zu objects, %zu materials\n", argv[1], scene->objects.size(), scene->materials.size());
  std::printf("foot at (%.4f, %.4f, %.4f) m, rpy (%.2f, %.2f, %.2f) deg\n", v[0], v[1], v[2], v[3], v[4], v[5]);
  std::printf("ODE contacts %d; sent %d points (%u bytes), object %u (%s, %s), material %u (%s, %s, K %.0f N/m)\n",
              o.raw_contacts[0], s.count, o.bytes[0], s.object_id, obj != nullptr ? obj->name.c_str() : "none",
              obj != nullptr ? cdli::vem::to_string(obj->kind) : "-", s.material.id,
              mat != nullptr ? mat->name.c_str() : "?",
              s.material.kind == cdli::haptics::MaterialKind::kSoft ? "soft" : "rigid", s.material.stiffness_N_m);
  std::printf("  %-28s %-26s %-26s %s\n", "q_PF [m]", "n_PF", "t_PF", "penetration [mm]");
  for (int i = 0; i < s.count; ++i) {
    const auto& p = s.points[static_cast<std::size_t>(i)];
    std::printf("  (%7.4f, %7.4f, %7.4f)   (%6.3f, %6.3f, %6.3f)   (%6.3f, %6.3f, %6.3f)   %.3f\n", p.q_PF.x(),
                p.q_PF.y(), p.q_PF.z(), p.n_PF.x(), p.n_PF.y(), p.n_PF.z(), p.t_PF.x(), p.t_PF.y(), p.t_PF.z(),
                1e3 * p.penetration_m);
  }
  cdli::vem::GroundHit g;
  if (vem.ground(v[0], v[1], g)) {
    std::printf("ground under (%.3f, %.3f): z %.4f m, normal (%.3f, %.3f, %.3f), object %u\n", v[0], v[1], g.z_m,
                g.n_G.x(), g.n_G.y(), g.n_G.z(), g.object_id);
  }
  return 0;
}
