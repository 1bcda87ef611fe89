// SPDX-License-Identifier: Apache-2.0
#include "cdli/vem/collision.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

namespace cdli::vem {

namespace {

// dInitODE2 once per process; ODE's per-thread collision data once per thread that collides.
void ode_ready() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
  thread_local bool thread_ready = false;
  if (!thread_ready) {
    dAllocateODEDataForThread(static_cast<unsigned>(dAllocateMaskAll));
    thread_ready = true;
  }
}

void set_rotation(dGeomID g, const Mat3& R) {
  dMatrix3 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[4 * i + j] = R(i, j);
    m[4 * i + 3] = 0.0;
  }
  dGeomSetRotation(g, m);
}

constexpr int kOdeBuffer = 128;
// How far past a contact's face the seam test looks for another solid (inside_other).
constexpr double kSeamProbe_m = 2e-3;

// 2D convex hull (Andrew's monotone chain) of pts[0..n) into hull (indices); returns its size.
int convex_hull(const std::array<Eigen::Vector2d, kMaxRawContacts>& pts, int n, std::array<int, kMaxRawContacts>& order,
                std::array<int, kMaxRawContacts + 1>& hull) {
  for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.begin() + n, [&](int a, int b) {
    const auto& pa = pts[static_cast<std::size_t>(a)];
    const auto& pb = pts[static_cast<std::size_t>(b)];
    return pa.x() < pb.x() || (pa.x() == pb.x() && (pa.y() < pb.y() || (pa.y() == pb.y() && a < b)));
  });
  if (n < 3) {
    for (int i = 0; i < n; ++i) hull[static_cast<std::size_t>(i)] = order[static_cast<std::size_t>(i)];
    return n;
  }
  auto cross = [&](int o, int a, int b) {
    const Eigen::Vector2d oa = pts[static_cast<std::size_t>(a)] - pts[static_cast<std::size_t>(o)];
    const Eigen::Vector2d ob = pts[static_cast<std::size_t>(b)] - pts[static_cast<std::size_t>(o)];
    return oa.x() * ob.y() - oa.y() * ob.x();
  };
  int k = 0;
  for (int i = 0; i < n; ++i) {
    const int p = order[static_cast<std::size_t>(i)];
    while (k >= 2 && cross(hull[static_cast<std::size_t>(k - 2)], hull[static_cast<std::size_t>(k - 1)], p) <= 1e-12)
      --k;
    hull[static_cast<std::size_t>(k++)] = p;
  }
  const int lower = k + 1;
  for (int i = n - 2; i >= 0; --i) {
    const int p = order[static_cast<std::size_t>(i)];
    while (k >= lower &&
           cross(hull[static_cast<std::size_t>(k - 2)], hull[static_cast<std::size_t>(k - 1)], p) <= 1e-12) {
      --k;
    }
    hull[static_cast<std::size_t>(k++)] = p;
  }
  return k - 1;  // the last point repeats the first
}

Eigen::Matrix<double, 2, 3> plane_basis(const Vec3& n) {
  const Mat3 b = haptics::basis_from_normal(n, Vec3::UnitX());
  Eigen::Matrix<double, 2, 3> p;
  p.row(0) = b.col(0).transpose();
  p.row(1) = b.col(1).transpose();
  return p;
}

}  // namespace

World::World(const Scene& scene, int ode_contacts)
    : scene_(scene), ode_contacts_(std::clamp(ode_contacts, 1, kOdeBuffer)) {
  ode_ready();
  for (SceneObject& o : scene_.objects) {
    auto add = [&](dGeomID g, bool bounded) {
      Geom geom{g, o.id, bounded, {}};
      if (bounded) dGeomGetAABB(g, geom.aabb.data());
      geoms_.push_back(geom);
    };
    if (o.kind == ObjectKind::kFloor) {
      add(dCreatePlane(nullptr, 0.0, 0.0, 1.0, o.floor_height_m), false);
    }
    for (const Box& b : o.boxes) {
      dGeomID g = dCreateBox(nullptr, b.size_m.x(), b.size_m.y(), b.size_m.z());
      dGeomSetPosition(g, b.centre_G.x(), b.centre_G.y(), b.centre_G.z());
      set_rotation(g, b.R_G);
      add(g, true);
    }
    if (!o.mesh.indices.empty()) {
      dTriMeshDataID d = dGeomTriMeshDataCreate();
      dGeomTriMeshDataBuildDouble(d, o.mesh.vertices_G.data(), 3 * sizeof(double),
                                  static_cast<int>(o.mesh.vertices_G.size() / 3), o.mesh.indices.data(),
                                  static_cast<int>(o.mesh.indices.size()), 3 * sizeof(std::uint32_t));
      meshes_.push_back(d);
      add(dCreateTriMesh(nullptr, d, nullptr, nullptr, nullptr), true);
    }
  }
  top_m_ = -1e9;
  bottom_m_ = 1e9;
  for (const Geom& g : geoms_) {
    const double lo = g.bounded ? g.aabb[4] : scene_.object(g.object_id)->floor_height_m;
    const double hi = g.bounded ? g.aabb[5] : lo;
    top_m_ = std::max(top_m_, hi + 1.0);
    bottom_m_ = std::min(bottom_m_, lo - 1.0);
  }
  if (geoms_.empty()) {
    top_m_ = 1.0;
    bottom_m_ = -1.0;
  }
  foot_ = dCreateBox(nullptr, 0.26, 0.10, 0.08);
  ray_ = dCreateRay(nullptr, 2.0e4);
  // OPCODE keeps a per-thread list of the triangles a box overlaps and grows it on demand: one
  // box over each whole mesh sizes it for every later query of this thread (no allocation then).
  std::array<dContactGeom, kOdeBuffer> buf{};
  for (const Geom& g : geoms_) {
    if (dGeomGetClass(g.g) != dTriMeshClass) continue;
    const Vec3 lo(g.aabb[0], g.aabb[2], g.aabb[4]);
    const Vec3 hi(g.aabb[1], g.aabb[3], g.aabb[5]);
    const Vec3 size = (hi - lo).array() + 1.0;
    dGeomID cover = dCreateBox(nullptr, size.x(), size.y(), size.z());
    const Vec3 c = 0.5 * (lo + hi);
    dGeomSetPosition(cover, c.x(), c.y(), c.z());
    (void)dCollide(cover, g.g, kOdeBuffer, buf.data(), sizeof(dContactGeom));
    dGeomDestroy(cover);
    // The same for the ray's list of hit triangles (ground()): rays along the mesh's diagonals
    // at several heights cross far more triangles than any vertical ray can.
    const Vec3 d = hi - lo;
    for (int k = 0; k <= 4; ++k) {
      const double z = lo.z() + d.z() * k / 4.0;
      for (int diag = 0; diag < 2; ++diag) {
        const Vec3 from(lo.x(), diag == 0 ? lo.y() : hi.y(), z);
        const Vec3 dir(d.x(), diag == 0 ? d.y() : -d.y(), 0.0);
        dGeomRaySetLength(ray_, dir.norm() + 1e-3);
        const Vec3 u = dir.normalized();
        dGeomRaySet(ray_, from.x(), from.y(), from.z(), u.x(), u.y(), u.z());
        (void)dCollide(ray_, g.g, kOdeBuffer, buf.data(), sizeof(dContactGeom));
      }
    }
  }
}

World::~World() {
  for (const Geom& g : geoms_) dGeomDestroy(g.g);
  for (dxTriMeshData* d : meshes_) dGeomTriMeshDataDestroy(d);
  dGeomDestroy(foot_);
  dGeomDestroy(ray_);
}

void World::collide(const FootBox& foot, const Eigen::Isometry3d& world_from_PF, RawContacts& out) const {
  ode_ready();
  out.count = 0;
  out.dropped = 0;
  const Vec3 half = 0.5 * (foot.hi_PF - foot.lo_PF);
  const Mat3 R = world_from_PF.linear();
  const Vec3 c = world_from_PF * (0.5 * (foot.lo_PF + foot.hi_PF));
  dGeomBoxSetLengths(foot_, 2.0 * half.x(), 2.0 * half.y(), 2.0 * half.z());
  dGeomSetPosition(foot_, c.x(), c.y(), c.z());
  set_rotation(foot_, R);
  const Vec3 ext = R.cwiseAbs() * half;  // the foot's world AABB half extents
  std::array<dContactGeom, kOdeBuffer> buf{};
  for (const Geom& g : geoms_) {
    if (g.bounded) {
      constexpr double kMargin = 1e-3;
      bool apart = false;
      for (int a = 0; a < 3; ++a) {
        const auto lo = 2 * static_cast<std::size_t>(a);
        apart = apart || c[a] + ext[a] < g.aabb[lo] - kMargin || c[a] - ext[a] > g.aabb[lo + 1] + kMargin;
      }
      if (apart) continue;
    }
    // Foot first: ODE's normal then points from the object toward the foot (tested).
    const int n = dCollide(foot_, g.g, ode_contacts_, buf.data(), sizeof(dContactGeom));
    for (int i = 0; i < n; ++i) {
      const dContactGeom& cg = buf[static_cast<std::size_t>(i)];
      Vec3 nG(cg.normal[0], cg.normal[1], cg.normal[2]);
      const Vec3 p(cg.pos[0], cg.pos[1], cg.pos[2]);
      const double nn = nG.norm();
      if (!(nn > 0.5) || !p.allFinite() || !std::isfinite(cg.depth)) continue;
      nG /= nn;
      // ODE puts the point on either body's surface (box-box: on the incident face); move it
      // along the normal onto the foot face that faces the object, so q_PF is the foot's point.
      Vec3 pl = R.transpose() * (p - c);
      const Vec3 nl = R.transpose() * nG;
      Eigen::Index k = 0;
      (void)nl.cwiseAbs().maxCoeff(&k);
      const double face = nl[k] > 0.0 ? -half[k] : half[k];
      const double s = (face - pl[k]) / nl[k];
      if (std::abs(s) <= std::max(cg.depth, 0.0) + 1e-3) pl += s * nl;
      pl = pl.cwiseMax(-half).cwiseMin(half);
      // A face that another solid covers is a seam inside the scene, not a surface: ODE reports
      // the plateau's end face to a heel that dips under the plateau's level where the slope
      // begins, because it tests each object alone. The way out through that face leads into the
      // slope, so it is no contact (it pushed the stance foot along the slope with 200-400 N).
      const Vec3 q_G = c + R * pl;
      if (covered(g, q_G + nG * std::max(cg.depth, 0.0), nG)) continue;
      if (out.count >= kMaxRawContacts) {
        ++out.dropped;
        continue;
      }
      RawContact& rc = out.c[static_cast<std::size_t>(out.count++)];
      rc.p_G = q_G;
      rc.n_G = nG;
      rc.depth_m = cg.depth > 0.0 ? cg.depth : 0.0;
      rc.object_id = g.object_id;
    }
    if (n < 3 && dGeomGetClass(g.g) == dBoxClass) probe_sole_on_box(g, R, c, half, out);
  }
}

bool World::inside_other(const Geom& self, const Vec3& p) const {
  for (const Geom& o : geoms_) {
    if (o.g == self.g) continue;
    const int cls = dGeomGetClass(o.g);
    if (cls == dBoxClass && dGeomBoxPointDepth(o.g, p.x(), p.y(), p.z()) > 0.0) return true;
    if (cls == dPlaneClass && dGeomPlanePointDepth(o.g, p.x(), p.y(), p.z()) > 0.0) return true;
  }
  return false;
}

bool World::covered(const Geom& g, const Vec3& surface_G, const Vec3& n_G) const {
  const Vec3 out = surface_G + kSeamProbe_m * n_G;
  if (inside_other(g, out)) return true;
  // ODE puts a contact on the face's edge where the foot crosses it (a heel under the plateau's
  // level sits on the line where its end face meets its top, exactly the slope's surface there):
  // look again a little inward along the face, toward the object's centre.
  if (!g.bounded) return false;
  const dReal* pos = dGeomGetPosition(g.g);
  Vec3 d = Vec3(pos[0], pos[1], pos[2]) - out;
  d -= n_G * n_G.dot(d);
  const double len = d.norm();
  return len > 1e-9 && inside_other(g, out + d * (std::min(kSeamProbe_m, len) / len));
}

// ODE's box-box test gives one point for an edge-edge contact: a sole tilted between the two
// faces of a slope's top edge, rolled by a few mrad, touches the edge on a line across the sole
// but is reported at one corner (both boxes name the same corner). The host then sees a point
// contact, leaves every rotation free, and the plate spins on it. So where ODE gives fewer than 3
// points, a 5 x 3 grid on the foot's bottom face is probed against the face of the box that faces
// the sole: every grid point over that face and below it is a contact, with the face's normal.
void World::probe_sole_on_box(const Geom& g, const Mat3& R, const Vec3& c, const Vec3& half, RawContacts& out) const {
  dVector3 len;
  dGeomBoxGetLengths(g.g, len);
  const dReal* pos = dGeomGetPosition(g.g);
  const dReal* rot = dGeomGetRotation(g.g);
  Mat3 Rb;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) Rb(i, j) = rot[4 * i + j];
  }
  const Vec3 cb(pos[0], pos[1], pos[2]);
  const Vec3 hb(0.5 * len[0], 0.5 * len[1], 0.5 * len[2]);
  // The box face whose outward normal is most against the sole's (the foot's -z).
  const Vec3 sole_out_G = -R.col(2);
  Eigen::Index k = 0;
  const Vec3 align = Rb.transpose() * sole_out_G;
  (void)align.cwiseAbs().maxCoeff(&k);
  const double sgn = align[k] < 0.0 ? 1.0 : -1.0;  // the face's outward normal is sgn * Rb.col(k)
  const Vec3 n_face_G = sgn * Rb.col(k);
  if (n_face_G.dot(sole_out_G) > -0.5) return;  // the box does not face the sole (a wall)
  constexpr int kNx = 5;
  constexpr int kNy = 3;
  for (int ix = 0; ix < kNx; ++ix) {
    for (int iy = 0; iy < kNy; ++iy) {
      const Vec3 pl(half.x() * (-1.0 + 2.0 * ix / (kNx - 1)), half.y() * (-1.0 + 2.0 * iy / (kNy - 1)), -half.z());
      const Vec3 p_G = c + R * pl;
      const Vec3 pb = Rb.transpose() * (p_G - cb);
      bool over = true;
      for (Eigen::Index a = 0; a < 3; ++a) {
        if (a != k) over = over && std::abs(pb[a]) <= hb[a];
      }
      const double depth = hb[k] - sgn * pb[k];  // below the face, along its normal
      if (!over || depth <= 0.0 || depth > 2.0 * half.z()) continue;
      // The face must be the point's nearest way out of the box: a toe 1 mm into a stair's riser
      // with the sole 2 cm below the tread is against the riser (box-box reports it), not 2 cm
      // deep under the tread (that point pushed a foot lifting past a nosing up at 2.6 m/s with
      // a kilonewton, and dropped it the next cycle).
      bool nearest = true;
      for (Eigen::Index a = 0; a < 3; ++a) {
        if (a != k) nearest = nearest && depth <= hb[a] - std::abs(pb[a]);
      }
      if (!nearest) continue;
      if (covered(g, p_G + n_face_G * depth, n_face_G)) continue;
      if (out.count >= kMaxRawContacts) {
        ++out.dropped;
        continue;
      }
      RawContact& rc = out.c[static_cast<std::size_t>(out.count++)];
      rc.p_G = p_G;
      rc.n_G = n_face_G;
      rc.depth_m = depth;
      rc.object_id = g.object_id;
    }
  }
}

bool World::ground(double x_G, double y_G, GroundHit& out) const {
  ode_ready();
  // From just above the scene: ODE's ray-mesh test is single precision along the ray, so a long
  // ray would quantize the height (1 mm at 10 km).
  dGeomRaySetLength(ray_, top_m_ - bottom_m_);
  dGeomRaySet(ray_, x_G, y_G, top_m_, 0.0, 0.0, -1.0);
  bool hit = false;
  dContactGeom cg{};
  for (const Geom& g : geoms_) {
    if (g.bounded && (x_G < g.aabb[0] || x_G > g.aabb[1] || y_G < g.aabb[2] || y_G > g.aabb[3])) continue;
    if (dCollide(ray_, g.g, 1, &cg, sizeof(dContactGeom)) < 1) continue;
    const double z = cg.pos[2];
    if (!hit || z > out.z_m) {
      hit = true;
      out.z_m = z;
      out.n_G = Vec3(cg.normal[0], cg.normal[1], cg.normal[2]).normalized();
      if (out.n_G.z() < 0.0) out.n_G = -out.n_G;
      out.object_id = g.object_id;
    }
  }
  return hit;
}

std::uint32_t deepest_object(const RawContacts& raw) {
  std::uint32_t best = 0;
  double depth = -1.0;
  for (int i = 0; i < raw.count; ++i) {
    const RawContact& c = raw.c[static_cast<std::size_t>(i)];
    // Ties go to the lower id, so the choice does not depend on the geoms' order.
    if (c.depth_m > depth + 1e-12 || (std::abs(c.depth_m - depth) <= 1e-12 && c.object_id < best)) {
      depth = c.depth_m;
      best = c.object_id;
    }
  }
  return best;
}

int select_points(const RawContacts& raw, std::uint32_t object_id, const Eigen::Isometry3d& world_from_PF,
                  const SelectConfig& cfg, haptics::ContactSet& out) {
  struct Pt {
    Vec3 q;
    Vec3 n;
    double b;
  };
  std::array<Pt, kMaxRawContacts> all{};
  int na = 0;
  const Eigen::Isometry3d PF_from_world = world_from_PF.inverse();
  const Mat3 RT = world_from_PF.linear().transpose();
  for (int i = 0; i < raw.count; ++i) {
    const RawContact& c = raw.c[static_cast<std::size_t>(i)];
    if (c.object_id != object_id) continue;
    all[static_cast<std::size_t>(na++)] = Pt{PF_from_world * c.p_G, (RT * c.n_G).normalized(), c.depth_m};
  }
  // Near-duplicates (ODE reports a corner once per touching face or triangle): deepest first,
  // ties to the point farther from the F/T origin (it spreads the patch), and a point is kept
  // only when it is duplicate_m away from every kept one.
  std::array<int, kMaxRawContacts> by_depth{};
  for (int i = 0; i < na; ++i) by_depth[static_cast<std::size_t>(i)] = i;
  std::sort(by_depth.begin(), by_depth.begin() + na, [&](int a, int b) {
    const Pt& pa = all[static_cast<std::size_t>(a)];
    const Pt& pb = all[static_cast<std::size_t>(b)];
    if (std::abs(pa.b - pb.b) > 1e-9) return pa.b > pb.b;
    const double ra = pa.q.squaredNorm();
    const double rb = pb.q.squaredNorm();
    if (ra != rb) return ra > rb;
    return a < b;
  });
  std::array<Pt, kMaxRawContacts> pts{};
  int n = 0;
  for (int i = 0; i < na; ++i) {
    const Pt& p = all[static_cast<std::size_t>(by_depth[static_cast<std::size_t>(i)])];
    bool near = false;
    for (int j = 0; j < n && !near; ++j) near = (pts[static_cast<std::size_t>(j)].q - p.q).norm() < cfg.duplicate_m;
    if (!near) pts[static_cast<std::size_t>(n++)] = p;
  }
  const int cap = std::clamp(cfg.max_points, 0, haptics::kMaxContacts);
  out.object_id = n > 0 ? object_id : 0;
  std::array<int, haptics::kMaxContacts> chosen{};
  int m = 0;
  if (n <= cap) {
    for (int i = 0; i < n; ++i) chosen[static_cast<std::size_t>(m++)] = i;
  } else if (cap > 0) {
    Vec3 mean_n = Vec3::Zero();
    const int deepest = 0;  // sorted deepest first
    for (int i = 0; i < n; ++i) mean_n += pts[static_cast<std::size_t>(i)].n;
    mean_n = mean_n.norm() > 1e-9 ? Vec3(mean_n.normalized()) : Vec3::UnitZ();
    const Eigen::Matrix<double, 2, 3> P = plane_basis(mean_n);
    std::array<Eigen::Vector2d, kMaxRawContacts> uv{};
    for (int i = 0; i < n; ++i) uv[static_cast<std::size_t>(i)] = P * pts[static_cast<std::size_t>(i)].q;
    std::array<int, kMaxRawContacts> order{};
    std::array<int, kMaxRawContacts + 1> hull{};
    const int h = convex_hull(uv, n, order, hull);
    // The deepest point, then the hull corners thinned to the slots left by repeatedly dropping
    // the corner whose removal loses the least area (Visvalingam-Whyatt), then, if slots remain,
    // inner points in farthest-point order.
    std::array<bool, kMaxRawContacts> taken{};
    int hn = h;
    std::array<int, kMaxRawContacts + 1> ring = hull;
    bool deepest_on_hull = false;
    for (int i = 0; i < h; ++i) deepest_on_hull = deepest_on_hull || hull[static_cast<std::size_t>(i)] == deepest;
    if (!deepest_on_hull) {
      taken[static_cast<std::size_t>(deepest)] = true;
      chosen[static_cast<std::size_t>(m++)] = deepest;
    }
    auto tri = [&](int a, int b, int c) {
      const Eigen::Vector2d ab = uv[static_cast<std::size_t>(b)] - uv[static_cast<std::size_t>(a)];
      const Eigen::Vector2d ac = uv[static_cast<std::size_t>(c)] - uv[static_cast<std::size_t>(a)];
      return 0.5 * std::abs(ab.x() * ac.y() - ab.y() * ac.x());
    };
    while (hn > cap - m) {
      int drop = -1;
      double loss = std::numeric_limits<double>::infinity();
      for (int i = 0; i < hn; ++i) {
        const int v = ring[static_cast<std::size_t>(i)];
        if (v == deepest) continue;  // the deepest point is never dropped
        const double l =
            tri(ring[static_cast<std::size_t>((i + hn - 1) % hn)], v, ring[static_cast<std::size_t>((i + 1) % hn)]);
        if (l < loss) {
          loss = l;
          drop = i;
        }
      }
      if (drop < 0) break;
      for (int i = drop; i + 1 < hn; ++i) ring[static_cast<std::size_t>(i)] = ring[static_cast<std::size_t>(i) + 1];
      --hn;
    }
    for (int i = 0; i < hn; ++i) {
      taken[static_cast<std::size_t>(ring[static_cast<std::size_t>(i)])] = true;
      chosen[static_cast<std::size_t>(m++)] = ring[static_cast<std::size_t>(i)];
    }
    std::array<double, kMaxRawContacts> dist{};
    dist.fill(std::numeric_limits<double>::infinity());
    for (int c = 0; c < m; ++c) {
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        dist[k] =
            std::min(dist[k], (pts[k].q - pts[static_cast<std::size_t>(chosen[static_cast<std::size_t>(c)])].q).norm());
      }
    }
    while (m < cap) {
      int best = -1;
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (!taken[k] && (best < 0 || dist[k] > dist[static_cast<std::size_t>(best)])) best = i;
      }
      if (best < 0) break;
      taken[static_cast<std::size_t>(best)] = true;
      chosen[static_cast<std::size_t>(m++)] = best;
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        dist[k] = std::min(dist[k], (pts[k].q - pts[static_cast<std::size_t>(best)].q).norm());
      }
    }
  }
  out.count = m;
  for (int i = 0; i < m; ++i) {
    const Pt& p = pts[static_cast<std::size_t>(chosen[static_cast<std::size_t>(i)])];
    haptics::ContactPoint& cp = out.points[static_cast<std::size_t>(i)];
    cp.q_PF = p.q;
    cp.n_PF = p.n;
    cp.t_PF = haptics::basis_from_normal(p.n, Vec3::UnitX()).col(0);
    cp.penetration_m = p.b;
  }
  return n;
}

double hull_area(const Vec3* points, int count, const Vec3& n) {
  if (count < 3) return 0.0;
  const int c = std::min(count, kMaxRawContacts);
  const Eigen::Matrix<double, 2, 3> P = plane_basis(n.normalized());
  std::array<Eigen::Vector2d, kMaxRawContacts> uv{};
  for (int i = 0; i < c; ++i) uv[static_cast<std::size_t>(i)] = P * points[i];
  std::array<int, kMaxRawContacts> order{};
  std::array<int, kMaxRawContacts + 1> hull{};
  const int h = convex_hull(uv, c, order, hull);
  double a = 0.0;
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d& p = uv[static_cast<std::size_t>(hull[static_cast<std::size_t>(i)])];
    const Eigen::Vector2d& q = uv[static_cast<std::size_t>(hull[static_cast<std::size_t>((i + 1) % h)])];
    a += p.x() * q.y() - p.y() * q.x();
  }
  return 0.5 * std::abs(a);
}

}  // namespace cdli::vem
