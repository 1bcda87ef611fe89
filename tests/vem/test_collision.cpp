// SPDX-License-Identifier: Apache-2.0
// ODE collision of the foot box and the choice of points: hand-computed contacts (a resting box,
// a rotated and tilted box, a stair edge, a slope), ODE's normal convention, the soft mat, the
// deepest object when two touch, and <= 8 points covering the patch of every ODE point.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "common.hpp"

using namespace cdli::vem;
using namespace cdli::vem::testing;
using cdli::haptics::ContactSet;

namespace {

const FootBox kFoot{};

ContactSet query(const World& w, const Eigen::Isometry3d& X, RawContacts& raw) {
  w.collide(kFoot, X, raw);
  ContactSet s;
  (void)select_points(raw, deepest_object(raw), X, SelectConfig{}, s);
  return s;
}

ContactSet query(const World& w, const Eigen::Isometry3d& X) {
  RawContacts raw;
  return query(w, X, raw);
}

// The oracle of a box on the plane z = 0: its corners below the plane, by hand.
struct Expected {
  Vec3 q_PF;
  Vec3 n_PF;
  double depth;
};

std::vector<Expected> corners_below_floor(const Eigen::Isometry3d& X) {
  std::vector<Expected> e;
  for (int i = 0; i < 8; ++i) {
    const Vec3 c((i & 1) != 0 ? kFoot.hi_PF.x() : kFoot.lo_PF.x(), (i & 2) != 0 ? kFoot.hi_PF.y() : kFoot.lo_PF.y(),
                 (i & 4) != 0 ? kFoot.hi_PF.z() : kFoot.lo_PF.z());
    const double z = (X * c).z();
    if (z < 0.0) e.push_back({c, X.linear().transpose() * Vec3::UnitZ(), -z});
  }
  return e;
}

void expect_same(const ContactSet& s, const std::vector<Expected>& e, double tol) {
  ASSERT_EQ(s.count, static_cast<int>(e.size()));
  for (const Expected& x : e) {
    bool found = false;
    for (int i = 0; i < s.count; ++i) {
      const auto& p = s.points[static_cast<std::size_t>(i)];
      if ((p.q_PF - x.q_PF).norm() < tol) {
        found = true;
        EXPECT_LT((p.n_PF - x.n_PF).norm(), 1e-9);
        EXPECT_NEAR(p.penetration_m, x.depth, tol);
        EXPECT_NEAR(p.t_PF.norm(), 1.0, 1e-12);
        EXPECT_NEAR(p.t_PF.dot(p.n_PF), 0.0, 1e-12);
      }
    }
    EXPECT_TRUE(found) << "no contact at " << x.q_PF.transpose();
  }
}

// Area (and perimeter) of the convex hull of 2D points by gift wrapping (independent of the
// library's hull).
double wrap_area(std::vector<Eigen::Vector2d> p, double* perimeter = nullptr) {
  if (perimeter != nullptr) *perimeter = 0.0;
  if (p.size() < 3) return 0.0;
  std::size_t start = 0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    if (p[i].x() < p[start].x() || (p[i].x() == p[start].x() && p[i].y() < p[start].y())) start = i;
  }
  std::vector<Eigen::Vector2d> hull;
  std::size_t cur = start;
  do {
    hull.push_back(p[cur]);
    std::size_t next = (cur + 1) % p.size();
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Eigen::Vector2d a = p[next] - p[cur];
      const Eigen::Vector2d b = p[i] - p[cur];
      const double cr = a.x() * b.y() - a.y() * b.x();
      if (cr < 0.0 || (cr == 0.0 && b.norm() > a.norm())) next = i;
    }
    cur = next;
  } while (cur != start && hull.size() <= p.size());
  double a = 0.0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const auto& u = hull[i];
    const auto& v = hull[(i + 1) % hull.size()];
    a += u.x() * v.y() - u.y() * v.x();
    if (perimeter != nullptr) *perimeter += (v - u).norm();
  }
  return 0.5 * std::abs(a);
}

}  // namespace

// GIVEN a level foot whose sole is 1 mm into the floor THEN its four sole corners, normal +z,
// penetration 1 mm, on the plane floor and on a floor made of a box (ODE's other collider).
TEST(Collision, RestingBox1mmIntoFloorGivesFourCornersUp) {
  const World plane(shipped("floor.yaml"));
  const World box(from_text(std::string(kFloorText)
                                .replace(std::string(kFloorText).find("kind: floor"), 11,
                                         "kind: box, centre_m: [0, 0, -0.5], size_m: [20, 20, 1]")));
  for (const World* w : {&plane, &box}) {
    const Eigen::Isometry3d X = pose(Vec3(0.3, -0.2, -0.001));
    const ContactSet s = query(*w, X);
    expect_same(s, corners_below_floor(X), 1e-9);
    EXPECT_EQ(s.object_id, 1U);
    for (int i = 0; i < s.count; ++i) EXPECT_NEAR(s.points[static_cast<std::size_t>(i)].q_PF.z(), 0.0, 1e-12);
  }
}

// ODE's convention checked, not assumed: with the foot as the first geom the normal points from
// the object toward the foot. A wall on the foot's +y side must push it toward -y.
TEST(Collision, NormalPointsFromObjectTowardFoot) {
  const World w(from_text(std::string(kFloorText) +
                          "  - {name: wall, kind: box, material: concrete, centre_m: [0, 0.5477, 0.5], "
                          "size_m: [2, 1, 1]}\n"));
  // Floor contact: normal +z toward the foot above; wall 2.3 mm into the foot's +y side: -y.
  const ContactSet s = query(w, pose(Vec3(0.0, 0.0, 0.05)));
  ASSERT_GT(s.count, 0);
  EXPECT_EQ(s.object_id, 2U);
  for (int i = 0; i < s.count; ++i) {
    const auto& p = s.points[static_cast<std::size_t>(i)];
    EXPECT_LT((p.n_PF - Vec3(0, -1, 0)).norm(), 1e-9);
    EXPECT_NEAR(p.penetration_m, 0.0023, 1e-9);
    EXPECT_NEAR(p.q_PF.y(), kFoot.hi_PF.y(), 1e-9);  // on the foot's own face
  }
  const ContactSet f = query(w, pose(Vec3(0.0, -1.0, -0.002)));
  ASSERT_EQ(f.count, 4);
  EXPECT_EQ(f.object_id, 1U);
  EXPECT_LT((f.points[0].n_PF - Vec3::UnitZ()).norm(), 1e-9);
}

// GIVEN a yawed, rolled and pitched foot with its lowest corners in the floor THEN the points,
// normals and depths equal the corners transformed by hand into G_PF.
TEST(Collision, RotatedTiltedFootMatchesHandTransform) {
  const World w(shipped("floor.yaml"));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 50; ++k) {
    const Mat3 R = rpy_rad(0.06 * u(rng), 0.06 * u(rng), M_PI * u(rng));
    Eigen::Isometry3d X = pose(Vec3(2.0 * u(rng), 2.0 * u(rng), 0.0), R);
    double lowest = 1e9;
    for (int i = 0; i < 8; ++i) {
      const Vec3 c((i & 1) != 0 ? kFoot.hi_PF.x() : kFoot.lo_PF.x(), (i & 2) != 0 ? kFoot.hi_PF.y() : kFoot.lo_PF.y(),
                   kFoot.lo_PF.z());
      lowest = std::min(lowest, (X * c).z());
    }
    X.translation().z() += -lowest - 0.0015;  // the lowest corner 1.5 mm in
    expect_same(query(w, X), corners_below_floor(X), 1e-9);
  }
}

// GIVEN a level foot 1 mm into the first tread with its heel 6 cm out over the nosing (the floor
// 0.15 m below) THEN the points are the corners of the part over the tread only, from the edge
// at x_PF = 22.0 - centre to the toe, normal +z, 1 mm.
TEST(Collision, FootOverStairEdgeTouchesOnlyTheTread) {
  const World w(shipped("demo.yaml"));
  const double cx2 = 22.0 + 0.07;  // tread 1 (z = 0.15) starts at the riser x = 22.0
  const ContactSet e = query(w, pose(Vec3(cx2, 0.15, 0.149)));
  ASSERT_EQ(e.count, 4);
  EXPECT_EQ(e.object_id, 5U);
  const double edge_PF = 22.0 - cx2;
  std::vector<Expected> want;
  for (double x : {edge_PF, kFoot.hi_PF.x()}) {
    for (double y : {kFoot.lo_PF.y(), kFoot.hi_PF.y()}) want.push_back({Vec3(x, y, 0.0), Vec3::UnitZ(), 0.001});
  }
  expect_same(e, want, 1e-9);
}

// GIVEN the demo's 0.28-in-4 m slope THEN a level foot and a foot laid on the slope both get
// the slope's analytic normal (-sin a, 0, cos a) in the world, i.e. R^T of it in G_PF.
TEST(Collision, SlopeNormalEqualsAnalyticNormal) {
  const World w(shipped("demo.yaml"));
  const double a = std::atan2(0.28, 4.0);
  const Vec3 n_G(-std::sin(a), 0.0, std::cos(a));
  const double x = 8.0;
  const double z_surface = (x - 6.0) * 0.28 / 4.0;
  // Laid on the slope (pitched nose-up by a), 1 mm into it along the normal.
  const Mat3 R = rpy_rad(0.0, -a, 0.0);
  const Eigen::Isometry3d on = pose(Vec3(x, 0.15, z_surface) - 0.001 * n_G, R);
  const ContactSet s = query(w, on);
  ASSERT_EQ(s.count, 4);
  EXPECT_EQ(s.object_id, 2U);
  for (int i = 0; i < s.count; ++i) {
    const auto& p = s.points[static_cast<std::size_t>(i)];
    EXPECT_LT((p.n_PF - R.transpose() * n_G).norm(), 1e-9);
    EXPECT_LT((p.n_PF - Vec3::UnitZ()).norm(), 1e-9);
    EXPECT_NEAR(p.penetration_m, 0.001, 1e-9);
  }
  // Level foot: only the toe edge touches the rising slope.
  const ContactSet l = query(w, pose(Vec3(x, 0.15, z_surface + 0.13 * 0.07 - 0.001)));
  ASSERT_GE(l.count, 2);
  for (int i = 0; i < l.count; ++i) {
    EXPECT_LT((l.points[static_cast<std::size_t>(i)].n_PF - n_G).norm(), 1e-9);
    EXPECT_NEAR(l.points[static_cast<std::size_t>(i)].q_PF.x(), 0.13, 1e-6);
  }
}

TEST(Collision, SoftMatReportsItsMaterial) {
  const Scene scene = shipped("mat.yaml");
  const World w(scene);
  const ContactSet s = query(w, pose(Vec3(0.5, 0.15, 0.05 - 0.012)));
  ASSERT_EQ(s.count, 4);
  const SceneObject* o = scene.object(s.object_id);
  ASSERT_NE(o, nullptr);
  EXPECT_EQ(o->kind, ObjectKind::kMat);
  EXPECT_EQ(scene.material(o->material_id)->material.kind, cdli::haptics::MaterialKind::kSoft);
  EXPECT_NEAR(s.points[0].penetration_m, 0.012, 1e-9);
}

// GIVEN a foot over the floor and the edge of a 3 mm plate THEN the set names the object with
// the deepest contact, whichever comes first in the scene.
TEST(Collision, TwoObjectsTouchedTheDeepestWins) {
  for (bool plate_first : {false, true}) {
    std::string text = kFloorText;
    const std::string plate =
        "  - {name: plate, kind: box, material: concrete, centre_m: [0.5, 0, 0.0015], size_m: [1, 1, 0.003]}\n";
    if (plate_first) {
      text.insert(text.find("  - {name: floor"), plate);
    } else {
      text += plate;
    }
    const Scene scene = from_text(text);
    const World w(scene);
    const std::uint32_t plate_id = plate_first ? 1U : 2U;
    const std::uint32_t floor_id = plate_first ? 2U : 1U;
    // Half on the plate (2 mm into it), half over the floor 2 mm above it: the plate wins.
    ContactSet s = query(w, pose(Vec3(0.0, 0.0, 0.001)));
    EXPECT_EQ(s.object_id, plate_id);
    // Lower: 4 mm into the floor, 7 mm into the plate: still the plate (deeper).
    s = query(w, pose(Vec3(0.0, 0.0, -0.004)));
    EXPECT_EQ(s.object_id, plate_id);
    // Heel 5 mm into the floor, toe tilted up off the plate: the floor.
    s = query(w, pose(Vec3(-0.2, 0.0, -0.005)));
    EXPECT_EQ(s.object_id, floor_id);
    for (int i = 0; i < s.count; ++i) EXPECT_NEAR(s.points[static_cast<std::size_t>(i)].penetration_m, 0.005, 1e-9);
  }
}

// A flat triangle mesh behaves as the floor: the same four corners (ODE's trimesh collider also
// reports where the triangles' diagonal crosses the sole; selection keeps the patch).
TEST(Collision, FlatTerrainMeshMatchesThePlane) {
  const World w(from_text(
      std::string(kFloorText)
          .replace(
              std::string(kFloorText).find("kind: floor"), 11,
              "kind: terrain, origin_m: [-1, -1, 0], spacing_m: 0.5, heights_m: [[0, 0, 0, 0, 0], [0, 0, 0, 0, 0], "
              "[0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]")));
  const Eigen::Isometry3d X = pose(Vec3(0.1, 0.05, -0.001), rpy_rad(0, 0, 0.3));
  const ContactSet s = query(w, X);
  ASSERT_GE(s.count, 4);
  ASSERT_LE(s.count, 8);
  for (int i = 0; i < s.count; ++i) {
    const auto& p = s.points[static_cast<std::size_t>(i)];
    EXPECT_LT((p.n_PF - Vec3::UnitZ()).norm(), 1e-9);
    EXPECT_NEAR(p.penetration_m, 0.001, 1e-9);
    EXPECT_NEAR(p.q_PF.z(), 0.0, 1e-9);
  }
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < s.count; ++i) uv.push_back(s.points[static_cast<std::size_t>(i)].q_PF.head<2>());
  EXPECT_NEAR(wrap_area(uv), 0.26 * 0.10, 1e-9);  // the four corners are among them
}

// GIVEN random poses on the bumpy terrain, 0.5-6 mm into it THEN at most 8 points, none two
// within 10 mm, the deepest ODE point kept; where more than 8 distinct points exist, the hull of
// the 8 (projected on the sole) covers the hull of all distinct ones; and against every ODE point
// the area lost is at most the 10 mm duplicate band along the patch's perimeter.
TEST(Collision, AtMostEightPointsCoverTheContactPatch) {
  const World w(shipped("terrain.yaml"));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = cases();
  double worst = 1.0;
  double mean = 0.0;
  int capped = 0;
  for (int k = 0; k < n; ++k) {
    const Mat3 R = rpy_rad(0.08 * (u(rng) - 0.5), 0.08 * (u(rng) - 0.5), 2 * M_PI * u(rng));
    Eigen::Isometry3d X = pose(Vec3(-0.5 + 3.5 * u(rng), -1.1 + 2.2 * u(rng), 0.0), R);
    // Rest the sole's highest-ground point: sample the terrain under the sole.
    double top = -1e9;
    for (int i = 0; i <= 12; ++i) {
      for (int j = 0; j <= 5; ++j) {
        const Vec3 g = X * Vec3(-0.13 + 0.26 * i / 12.0, -0.05 + 0.10 * j / 5.0, 0.0);
        GroundHit hit;
        ASSERT_TRUE(w.ground(g.x(), g.y(), hit));
        top = std::max(top, hit.z_m - g.z());
      }
    }
    X.translation().z() += top - 0.0005 - 0.0055 * u(rng);
    RawContacts raw;
    const ContactSet s = query(w, X, raw);
    ASSERT_GT(s.count, 0) << k;
    ASSERT_LE(s.count, 8);
    SelectConfig uncapped;
    uncapped.max_points = 1000;  // clamped to kMaxContacts: the distinct count is the return value
    ContactSet tmp;
    const int distinct = select_points(raw, s.object_id, X, uncapped, tmp);
    double deepest = 0.0;
    std::vector<Eigen::Vector2d> all;
    for (int i = 0; i < raw.count; ++i) {
      const RawContact& c = raw.c[static_cast<std::size_t>(i)];
      if (c.object_id != s.object_id) continue;
      deepest = std::max(deepest, c.depth_m);
      all.push_back((X.inverse() * c.p_G).head<2>());
    }
    double sent_deepest = 0.0;
    std::vector<Eigen::Vector2d> sel;
    for (int i = 0; i < s.count; ++i) {
      const auto& p = s.points[static_cast<std::size_t>(i)];
      sent_deepest = std::max(sent_deepest, p.penetration_m);
      sel.push_back(p.q_PF.head<2>());
      for (int j = 0; j < i; ++j) EXPECT_GE((p.q_PF - s.points[static_cast<std::size_t>(j)].q_PF).norm(), 0.010);
    }
    EXPECT_DOUBLE_EQ(sent_deepest, deepest);
    double perimeter = 0.0;
    const double a_all = wrap_area(all, &perimeter);
    const double a_sel = wrap_area(sel);
    EXPECT_LE(a_all - a_sel, perimeter * 0.010 + 1e-12) << k;
    if (distinct > 8) {
      std::vector<Eigen::Vector2d> dist;
      // Rebuild the distinct set by hand: greedy, deepest first, 10 mm apart (the documented rule).
      std::vector<std::pair<double, Vec3>> cand;
      for (int i = 0; i < raw.count; ++i) {
        const RawContact& c = raw.c[static_cast<std::size_t>(i)];
        if (c.object_id == s.object_id) cand.emplace_back(c.depth_m, X.inverse() * c.p_G);
      }
      std::stable_sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      std::vector<Vec3> kept;
      for (const auto& c : cand) {
        bool near = false;
        for (const Vec3& q : kept) near = near || (q - c.second).norm() < 0.010;
        if (!near) kept.push_back(c.second);
      }
      for (const Vec3& q : kept) dist.push_back(q.head<2>());
      const double a_dist = wrap_area(dist);
      if (a_dist > 1e-5) {
        const double ratio = a_sel / a_dist;
        worst = std::min(worst, ratio);
        mean += ratio;
        ++capped;
      }
    }
  }
  ASSERT_GT(capped, n / 10);  // the case this test is about: more distinct points than the cap
  mean /= capped;
  std::printf("coverage over %d capped cases: mean %.4f, worst %.4f\n", capped, mean, worst);
  EXPECT_GE(worst, 0.85);
  EXPECT_GE(mean, 0.98);
}
