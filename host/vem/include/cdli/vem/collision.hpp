// SPDX-License-Identifier: Apache-2.0
#pragma once
// The scene as ODE geometry, the foot box against it, and the choice of the points one contact
// set carries. ODE (libode-dev, double precision) answers dCollide on each object's geoms; the
// points come back in G_PF on the foot's own surface with the object's outward normal.
// Allocation-free after construction (fixed arrays); ODE's per-thread collision data is set
// up for the constructing thread, and once on the first call from any other thread. A World (and
// a Vem) is used by one thread at a time: collide() moves its own foot and ray geoms.
#include <array>
#include <cstdint>
#include <vector>

#include "cdli/haptics/contact_set.hpp"
#include "cdli/vem/scene.hpp"

struct dxGeom;
struct dxTriMeshData;

namespace cdli::vem {

// The foot's bounding box in its platform frame (host/config/cdli.yaml foot_PF_m).
struct FootBox {
  Vec3 lo_PF{-0.13, -0.05, 0.0};
  Vec3 hi_PF{0.13, 0.05, 0.08};
};

struct RawContact {
  Vec3 p_G{Vec3::Zero()};   // on the foot's surface (the deepest point of the foot in the object)
  Vec3 n_G{Vec3::UnitZ()};  // the object's outward unit normal, toward the foot
  double depth_m{0.0};
  std::uint32_t object_id{0};
};

inline constexpr int kMaxRawContacts = 256;  // per foot and query, all objects together

struct RawContacts {
  int count{0};
  int dropped{0};  // contacts beyond kMaxRawContacts (counted, not kept)
  std::array<RawContact, kMaxRawContacts> c{};
};

struct GroundHit {
  double z_m{0.0};
  Vec3 n_G{Vec3::UnitZ()};
  std::uint32_t object_id{0};
};

class World {
 public:
  // ode_contacts: what one dCollide call may return per geom pair (1..128).
  explicit World(const Scene& scene, int ode_contacts = 64);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // Every contact of the foot box at `world_from_PF` with every object.
  void collide(const FootBox& foot, const Eigen::Isometry3d& world_from_PF, RawContacts& out) const;
  // The highest surface under (x, y) (a vertical ray): false where there is none.
  bool ground(double x_G, double y_G, GroundHit& out) const;
  [[nodiscard]] const Scene& scene() const { return scene_; }

 private:
  struct Geom {
    dxGeom* g{nullptr};
    std::uint32_t object_id{0};
    bool bounded{true};
    std::array<double, 6> aabb{};  // minx, maxx, miny, maxy, minz, maxz
  };
  void probe_sole_on_box(const Geom& g, const Mat3& R, const Vec3& c, const Vec3& half, RawContacts& out) const;
  // True where p lies inside a solid other than `self` (a box or below the floor).
  [[nodiscard]] bool inside_other(const Geom& self, const Vec3& p) const;
  // True where the face of g through surface_G with outward normal n_G is covered by another
  // solid just outside it: a seam between objects, not a surface.
  [[nodiscard]] bool covered(const Geom& g, const Vec3& surface_G, const Vec3& n_G) const;
  Scene scene_;  // owns the mesh arrays ODE reads
  std::vector<Geom> geoms_;
  std::vector<dxTriMeshData*> meshes_;
  dxGeom* foot_{nullptr};
  dxGeom* ray_{nullptr};
  double top_m_{1.0};  // the ground ray starts here and ends at bottom_m_
  double bottom_m_{-1.0};
  int ode_contacts_;
};

struct SelectConfig {
  int max_points{haptics::kMaxContacts};
  double duplicate_m{0.010};  // points closer than this are one (the deeper kept)
};

// The object the foot's set names: the one with the deepest contact (0 when none).
std::uint32_t deepest_object(const RawContacts& raw);

// The points of `object_id` in G_PF, at most cfg.max_points: near-duplicates dropped, then the
// deepest point and the corners of the patch's convex hull (in the plane normal to the mean
// normal), farthest-point order; inner points fill what is left. Writes out.count, out.points
// and out.object_id; returns the number of distinct points before the cap.
int select_points(const RawContacts& raw, std::uint32_t object_id, const Eigen::Isometry3d& world_from_PF,
                  const SelectConfig& cfg, haptics::ContactSet& out);

// Area of the convex hull of the points' projections on the plane normal to n (tests, docs).
double hull_area(const Vec3* points, int count, const Vec3& n);

}  // namespace cdli::vem
