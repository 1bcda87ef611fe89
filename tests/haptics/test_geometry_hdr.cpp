// SPDX-License-Identifier: Apache-2.0
// Contact geometry (§4.1-4.3), the push-direction rule, and HDR (15)-(19) against cases
// computed by hand.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/QR>
#include <algorithm>
#include <numbers>
#include <vector>

#include "cdli/haptics/foot_cycle.hpp"
#include "cdli/haptics/hdr.hpp"
#include "common.hpp"

using namespace cdli::haptics;
using namespace cdli::haptics::testing;

namespace {
Wrench press(double fz) {
  Wrench h = Wrench::Zero();
  h(2) = -fz;
  return h;
}
}  // namespace

TEST(Geometry, MergeWithin10mm) {
  ContactSet s = sole_set(rigid_floor(), 0.0, 2);
  s.points[1].q_PF = s.points[0].q_PF + Vec3(0.006, 0.0, 0.0);
  s.points[1].penetration_m = 0.004;
  const Contacts c = merge_contacts(s, 0.010);
  ASSERT_EQ(c.count, 1);
  EXPECT_NEAR(c.points[0].q_PF.x(), 0.133, 1e-12);
  EXPECT_NEAR(c.points[0].penetration_m, 0.004, 1e-12);
  s.points[1].q_PF = s.points[0].q_PF + Vec3(0.011, 0.0, 0.0);
  EXPECT_EQ(merge_contacts(s, 0.010).count, 2);
}

TEST(Geometry, SingleContactSelectsTheNormalOnly) {
  ContactSet s = sole_set(rigid_floor(), 0.0, 1);
  s.points[0].n_PF = Vec3(0.0, 0.6, 0.8);
  s.points[0].t_PF = Vec3::UnitX();
  ContactGeometry g;
  const Selection sel =
      g.select(to_contacts(s), rigid_floor(), Wrench((Wrench() << 0, -60, -80, 0, 0, 0).finished()), Mat3::Identity());
  EXPECT_EQ(sel.contact_case, 1);
  Mat6 expect = Mat6::Zero();
  expect.topLeftCorner<3, 3>() = s.points[0].n_PF * s.points[0].n_PF.transpose();
  EXPECT_LT((sel.Pi_PF - expect).norm(), 1e-12);
}

TEST(Geometry, TwoContactsFreeTheRotationAboutTheLine) {
  ContactSet s = sole_set(rigid_floor(), 0.0, 2);
  s.points[0].q_PF = Vec3(0.10, 0.02, 0.0);
  s.points[1].q_PF = Vec3(-0.10, -0.05, 0.0);
  ContactGeometry g;
  const Selection sel = g.select(to_contacts(s), rigid_floor(), press(300), Mat3::Identity());
  EXPECT_EQ(sel.contact_case, 2);
  const Vec3 line = (s.points[1].q_PF - s.points[0].q_PF).normalized();
  // (12)-(14): x_c along the line, z_c = z_PF.
  EXPECT_NEAR(std::abs(sel.Qc.col(0).dot(line)), 1.0, 1e-12);
  EXPECT_NEAR(sel.Qc.col(2).dot(Vec3::UnitZ()), 1.0, 1e-12);
  Vec6 rot_line;
  rot_line << 0, 0, 0, line;
  // The rotation about the line is neither admittance nor FOP-constrained: null force.
  EXPECT_LT((sel.Pi_PF * rot_line).norm(), 1e-12);
  EXPECT_LT((sel.Pio_PF * rot_line).norm(), 1e-12);
  EXPECT_EQ(sel.classes[3], ControlClass::kNullForce);
  // z_c and the rotation about y_c in admittance; x_c, y_c, rz_c in impedance.
  EXPECT_EQ(sel.classes[2], ControlClass::kAdmittance);
  EXPECT_EQ(sel.classes[4], ControlClass::kAdmittance);
  EXPECT_EQ(sel.classes[0], ControlClass::kImpedance);
  EXPECT_EQ(sel.classes[1], ControlClass::kImpedance);
  EXPECT_EQ(sel.classes[5], ControlClass::kImpedance);
}

TEST(Geometry, ThreeOrMoreContactsLeaveOnlyTheShearToImpedance) {
  ContactGeometry g;
  const Mat3 Q = Eigen::AngleAxisd(0.2, Vec3::UnitZ()).toRotationMatrix();
  const Selection sel = g.select(to_contacts(sole_set(rigid_floor())), rigid_floor(), press(700), Q);
  EXPECT_EQ(sel.contact_case, 3);
  EXPECT_LT((sel.Qc - Mat3::Identity()).norm(), 1e-12);
  Vec6 sc;
  sc << 0, 0, 1, 1, 1, 1;
  EXPECT_LT((sel.Pi_PF - Mat6(sc.asDiagonal())).norm(), 1e-12);
  EXPECT_LT((sel.Pio_PF - Mat6::Identity()).norm(), 1e-12);
  // (6): Pi = Qo Pi_PF Qo^T with the platform's orientation.
  const Mat6 Qo = block_rotation(Q);
  EXPECT_LT((sel.Pi_G - Qo * sel.Pi_PF * Qo.transpose()).norm(), 1e-12);
}

TEST(Geometry, PushRuleWithHysteresisAndSoftObjects) {
  ContactGeometry g;
  const Contacts c = to_contacts(sole_set(rigid_floor()));
  EXPECT_FALSE(g.select(c, rigid_floor(), press(5), Mat3::Identity()).pushing);  // below enter
  EXPECT_TRUE(g.select(c, rigid_floor(), press(20), Mat3::Identity()).pushing);
  EXPECT_TRUE(g.select(c, rigid_floor(), press(6), Mat3::Identity()).pushing);     // above exit
  const Selection off = g.select(c, rigid_floor(), press(-30), Mat3::Identity());  // lifts
  EXPECT_FALSE(off.pushing);
  EXPECT_TRUE(off.Pi_G.isZero());
  EXPECT_EQ(off.classes[2], ControlClass::kNullForce);
  ContactGeometry g2;
  const Selection soft = g2.select(c, soft_mat(), press(300), Mat3::Identity());
  EXPECT_TRUE(soft.Pi_G.isZero());  // impedance along the normal too
  EXPECT_EQ(soft.classes[2], ControlClass::kImpedance);
}

TEST(Hdr, HandComputedImpedanceFrictionAndMoments) {
  Material m = rigid_floor();
  m.stiffness_N_m = 1.0e4;
  m.damping_N_s_m = 100.0;
  m.inertia_kg = 2.0;
  m.mu_c = 0.5;
  m.restitution = 1.0;
  ContactSet s = sole_set(m, 0.0, 2);
  s.points[0].q_PF = Vec3(0.1, 0.0, 0.0);
  s.points[1].q_PF = Vec3(-0.1, 0.0, 0.0);
  const Contacts c = to_contacts(s);
  FopResult f;
  f.count = 2;
  f.gamma_a_PF[0] = Vec3(30.0, 0.0, -100.0);  // |t| 30 < 0.5*100: static friction -30 x
  f.gamma_a_PF[1] = Vec3(0.0, 80.0, -100.0);  // |t| 80 >= 50: kinetic, 50 against +y
  Penetrations pen{};
  // The two penetrating points share the object's K, B, A: each gets half.
  pen[0] = {0.002, 0.01, 0.5};  // (K b + B b' + A b'') / 2 = (20 + 1 + 1) / 2 = 11 N
  pen[1] = {0.001, 0.0, 0.0};   // 10 / 2 = 5 N
  const HdrResult r = render(c, m, f, pen);
  EXPECT_LT((r.gamma_I_PF[0] - Vec3(0, 0, 11.0)).norm(), 1e-12);
  EXPECT_LT((r.gamma_f_PF[0] - Vec3(-30.0, 0, 0)).norm(), 1e-12);
  EXPECT_FALSE(r.kinetic[0]);
  EXPECT_LT((r.gamma_f_PF[1] - Vec3(0, -50.0, 0)).norm(), 1e-12);
  EXPECT_TRUE(r.kinetic[1]);
  // h_r = sum G_r, moments q x G_r: G_r0 = (-30, 0, 11) at (0.1,0,0): M = (0, -1.1, 0);
  // G_r1 = (0, -50, 5) at (-0.1, 0, 0): M = (0, 0.5, 5).
  Wrench expect;
  expect << -30.0, -50.0, 16.0, 0.0, -0.6, 5.0;
  EXPECT_LT((r.h_r_PF - expect).norm(), 1e-12);
}

TEST(Hdr, PushesButNeverPullsAndRestitutionScalesTheRebound) {
  Material m = rigid_floor();
  m.stiffness_N_m = 1.0e4;
  m.damping_N_s_m = 400.0;
  m.restitution = 0.5;
  const Contacts c = to_contacts(sole_set(m, 0.0, 1));
  FopResult f;
  f.count = 1;
  Penetrations pen{};
  pen[0] = {0.001, -0.5, 0.0};  // leaving fast: K b + B b' = 10 - 200 < 0 -> zero, not a pull
  HdrResult r = render(c, m, f, pen);
  EXPECT_NEAR(r.gamma_r_PF[0].z(), 0.0, 1e-12);
  // Rebound well past the blend: the spring returns e^2 of its force.
  m.damping_N_s_m = 0.0;
  pen[0] = {0.002, -0.1, 0.0};
  r = render(c, m, f, pen);
  EXPECT_NEAR(r.gamma_r_PF[0].z(), 0.25 * 20.0, 1e-12);
  pen[0] = {0.002, +0.1, 0.0};  // compression: the full spring
  r = render(c, m, f, pen);
  EXPECT_NEAR(r.gamma_r_PF[0].z(), 20.0, 1e-12);
}

// GIVEN a flat sole pressed 3 mm into a mat (K = 2e4 N/m) WHEN the VEM reports it on 1, 2, 3 or
// 4 points THEN the rendered normal force is the object's K b = 60 N every time (a per-point K
// would render n times the configured stiffness).
TEST(Hdr, TheObjectsStiffnessIsSharedByThePenetratingPointsWhateverTheirCount) {
  Material m = rigid_floor();
  m.stiffness_N_m = 2.0e4;
  m.damping_N_s_m = 0.0;
  m.inertia_kg = 0.0;
  m.restitution = 1.0;
  for (int n = 1; n <= 4; ++n) {
    const Contacts c = to_contacts(sole_set(m, 0.003, n));
    FopResult f;
    f.count = c.count;
    Penetrations pen{};
    for (int i = 0; i < c.count; ++i) pen[static_cast<std::size_t>(i)] = {0.003, 0.0, 0.0};
    const HdrResult r = render(c, m, f, pen);
    EXPECT_NEAR(r.h_r_PF(2), 60.0, 1e-9) << n << " points";
  }
}

TEST(Hdr, RestitutionCoefficientOfADroppedMass) {
  // A 3 kg mass hits an undamped floor at 0.5 m/s: it leaves at about e times that.
  Material m = rigid_floor();
  m.stiffness_N_m = 2.0e4;
  m.damping_N_s_m = 0.0;
  m.restitution = 0.6;
  const Contacts c = to_contacts(sole_set(m, 0.0, 1));
  FopResult f;
  f.count = 1;
  double x = 0.0, v = -0.5;  // x < 0 is penetration
  const double dt = 1e-5, mass = 3.0;
  for (int i = 0; i < 200000 && !(x > 0.0 && v > 0.0); ++i) {
    Penetrations pen{};
    pen[0] = {std::max(0.0, -x), x < 0.0 ? -v : 0.0, 0.0};
    const double F = render(c, m, f, pen).gamma_r_PF[0].z();
    v += F / mass * dt;
    x += v * dt;
  }
  EXPECT_NEAR(v / 0.5, 0.6, 0.03);
}

TEST(Proxy, StaticProxyFollowsThePlatformBetweenSets) {
  const Contacts c = to_contacts(sole_set(rigid_floor(), 0.003));
  PenetrationProxy p(ProxyKind::kStatic);
  p.on_set(c, 7, Vec3(0, 0, 0.1), Mat3::Identity());
  // 2 mm lower than at the set: 5 mm deep, sinking at 0.1 m/s.
  const Penetrations pen =
      p.update(c, Vec3(0, 0, 0.098), Mat3::Identity(), Vec3(0, 0, -0.1), Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(pen[static_cast<std::size_t>(i)].depth_m, 0.005, 1e-12);
    EXPECT_NEAR(pen[static_cast<std::size_t>(i)].rate_m_s, 0.1, 1e-12);
  }
  // A static proxy ignores the VEM's later depths for the same object; a dynamic one takes them.
  const Contacts c2 = to_contacts(sole_set(rigid_floor(), 0.0));
  p.on_set(c2, 7, Vec3(0, 0, 0.098), Mat3::Identity());
  EXPECT_NEAR(
      p.update(c2, Vec3(0, 0, 0.098), Mat3::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero())[0]
          .depth_m,
      0.005, 1e-12);
  PenetrationProxy d(ProxyKind::kDynamic);
  d.on_set(c, 7, Vec3(0, 0, 0.1), Mat3::Identity());
  d.on_set(c2, 7, Vec3(0, 0, 0.098), Mat3::Identity());
  EXPECT_NEAR(
      d.update(c2, Vec3(0, 0, 0.098), Mat3::Identity(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero())[0]
          .depth_m,
      0.0, 1e-12);
}

// The rest correction (the admittance's pose target) against an oracle that does not use its
// dual iteration: every subset of the points held at zero, each an equality-constrained QP on
// the 6 displacements (KKT system), the best that no point penetrates and no contact pulls.
namespace {

struct Sole6 {
  Contacts c;
  Penetrations pen{};
};

// Six sole points, x in {-0.13, 0, 0.13}, y = +-0.05; normals and signed depths per x column.
Sole6 sole6(const std::array<Vec3, 3>& n_by_x, const std::array<double, 3>& signed_by_x) {
  Sole6 s;
  const double xs[3] = {-0.13, 0.0, 0.13};
  for (int ix = 0; ix < 3; ++ix) {
    for (int iy = 0; iy < 2; ++iy) {
      const auto k = static_cast<std::size_t>(s.c.count++);
      s.c.points[k].q_PF = Vec3(xs[ix], iy == 0 ? 0.05 : -0.05, 0.0);
      s.c.points[k].n_PF = n_by_x[static_cast<std::size_t>(ix)].normalized();
      s.c.points[k].t_PF = basis_from_normal(s.c.points[k].n_PF, Vec3::UnitX()).col(0);
      s.pen[k].signed_m = signed_by_x[static_cast<std::size_t>(ix)];
      s.pen[k].depth_m = std::max(0.0, s.pen[k].signed_m);
    }
  }
  return s;
}

Vec6 row_of(const ContactPoint& p) {
  Vec6 r;
  r << p.n_PF, p.q_PF.cross(p.n_PF);
  return r;
}

// The load term of contact_rest_correction_PF, restated: the normal force along the mean normal
// and the moment less its free part.
Vec6 rest_load(const Contacts& c, const Wrench& h_a) {
  Vec3 n = Vec3::Zero();
  for (int i = 0; i < c.count; ++i) n += c.points[static_cast<std::size_t>(i)].n_PF;
  n.normalize();
  Vec6 w;
  w << n * n.dot(h_a.head<3>()), h_a.tail<3>() - n * n.dot(h_a.tail<3>());
  return w;
}

// A sole's admittance directions (G_PF, Q_c = I): z and the three rotations; the controller
// applies a correction in these only.
const Mat6 kSolePi = Vec6((Vec6() << 0, 0, 1, 1, 1, 1).finished()).asDiagonal();

Vec6 rest_oracle(const Sole6& s, const Wrench& h_a, const Vec6& k) {
  const Vec6 w = rest_load(s.c, h_a);
  const Mat6 B = Mat6::Identity();
  const int n = s.c.count;
  double best = 1e300;
  Vec6 best_d = Vec6::Constant(std::nan(""));
  for (int mask = 0; mask < (1 << n); ++mask) {
    std::vector<int> act;
    for (int i = 0; i < n; ++i) {
      if ((mask >> i) & 1) act.push_back(i);
    }
    const int m = static_cast<int>(act.size());
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(6 + m, 6 + m);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(6 + m);
    kkt.topLeftCorner(6, 6) = k.asDiagonal();
    rhs.head(6) = w;
    for (int j = 0; j < m; ++j) {
      const auto p = static_cast<std::size_t>(act[static_cast<std::size_t>(j)]);
      const Vec6 r = B.transpose() * row_of(s.c.points[p]);
      kkt.block(0, 6 + j, 6, 1) = -r;
      kkt.block(6 + j, 0, 1, 6) = r.transpose();
      rhs(6 + j) = s.pen[p].signed_m;
    }
    const Eigen::VectorXd x = kkt.completeOrthogonalDecomposition().solve(rhs);
    if ((kkt * x - rhs).norm() > 1e-9) continue;  // inconsistent equalities
    const Vec6 d = B * x.head(6);
    bool ok = true;
    for (int j = 0; j < m; ++j) ok = ok && x(6 + j) >= -1e-9;  // no contact pulls
    for (int i = 0; i < n; ++i) {
      ok = ok && row_of(s.c.points[static_cast<std::size_t>(i)]).dot(d) >=
                     s.pen[static_cast<std::size_t>(i)].signed_m - 1e-12;
    }
    if (!ok) continue;
    const double f = 0.5 * d.dot(k.asDiagonal() * d) - w.dot(d);
    if (f < best - 1e-15) {
      best = f;
      best_d = d;
    }
  }
  return best_d;
}

double worst_penetration_after(const Sole6& s, const Vec6& d) {
  double worst = -1e300;
  for (int i = 0; i < s.c.count; ++i) {
    const auto k = static_cast<std::size_t>(i);
    worst = std::max(worst, s.pen[k].signed_m - row_of(s.c.points[k]).dot(d));
  }
  return worst;
}

const Vec6 kServo = (Vec6() << 1.2e4, 1.2e4, 1.2e4, 400.0, 400.0, 400.0).finished();

Wrench push_at(double fz_N, double cop_x_m) {
  Wrench h = Wrench::Zero();
  h(2) = -fz_N;
  h.tail<3>() = Vec3(cop_x_m, 0.0, 0.0).cross(Vec3(0.0, 0.0, -fz_N));
  return h;
}

}  // namespace

TEST(RestCorrection, GivenAFlatSolePenetratingThenItIsLiftedOutExactlyAsTheLeastSquaresDoes) {
  const Sole6 s = sole6({Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ()}, {0.001, 0.001, 0.001});
  const Vec6 d = contact_rest_correction_PF(s.c, s.pen, push_at(600.0, 0.0), kServo, 24);
  const Vec6 ls = penetration_correction_PF(s.c, s.pen);
  EXPECT_NEAR(d(2), 0.001, 1e-7);
  EXPECT_LT((d - ls).norm(), 1e-6);
  EXPECT_LT((d - rest_oracle(s, push_at(600.0, 0.0), kServo)).norm(), 1e-6);
}

TEST(RestCorrection, GivenASoleAcrossASlopesFootThenItRestsOnBothFacesWhereTheLeastSquaresStaysIn) {
  // A valley: heel and middle over the floor, the toe over a 4 deg slope rising ahead. The toe
  // is 2 mm in, the middle 1.5 mm above the floor: a flat sole cannot close both.
  const double a = 4.0 * std::numbers::pi / 180.0;
  const Vec3 slope(-std::sin(a), 0.0, std::cos(a));
  const Sole6 s = sole6({Vec3::UnitZ(), Vec3::UnitZ(), slope}, {0.0, -0.0015, 0.002});
  for (const double cop : {-0.1, 0.0, 0.1}) {
    const Wrench h = push_at(600.0, cop);
    const Vec6 d = contact_rest_correction_PF(s.c, s.pen, h, kServo, 24);
    const Vec6 oracle = rest_oracle(s, h, kServo);
    ASSERT_TRUE(oracle.allFinite());
    EXPECT_LT((d - oracle).norm(), 1e-6) << "CoP x " << cop;
    EXPECT_LT(worst_penetration_after(s, d), 1e-6) << "CoP x " << cop;
  }
  // The least squares pulls the middle down as it pushes the toe out, and leaves the toe in.
  // (As the controller applies it: in the admittance directions.)
  EXPECT_GT(worst_penetration_after(s, kSolePi * penetration_correction_PF(s.c, s.pen)), 3e-4);
}

TEST(RestCorrection, GivenASoleOnASlopesTopEdgeThenItTipsOntoTheSideOfItsCentreOfPressure) {
  // A ridge: the slope falls behind, the plateau runs ahead; the sole touches the edge only,
  // 4.5 mm above the slope at the heel and above the plateau at the toe.
  const double a = 4.0 * std::numbers::pi / 180.0;
  const Vec3 slope(-std::sin(a), 0.0, std::cos(a));
  const Sole6 s = sole6({slope, Vec3::UnitZ(), Vec3::UnitZ()}, {-0.0045, 0.0, -0.0045});
  auto closed = [&](const Vec6& d, int ix) {
    const auto k = static_cast<std::size_t>(2 * ix);
    return std::abs(s.pen[k].signed_m - row_of(s.c.points[k]).dot(d)) < 1e-6;
  };
  const Vec6 toe = contact_rest_correction_PF(s.c, s.pen, push_at(600.0, 0.08), kServo, 24);
  EXPECT_TRUE(closed(toe, 2));
  EXPECT_FALSE(closed(toe, 0));
  EXPECT_LT((toe - rest_oracle(s, push_at(600.0, 0.08), kServo)).norm(), 1e-6);
  const Vec6 heel = contact_rest_correction_PF(s.c, s.pen, push_at(600.0, -0.08), kServo, 24);
  EXPECT_TRUE(closed(heel, 0));
  EXPECT_FALSE(closed(heel, 2));
  EXPECT_LT((heel - rest_oracle(s, push_at(600.0, -0.08), kServo)).norm(), 1e-6);
  // Neither tips through a face.
  EXPECT_LT(worst_penetration_after(s, toe), 1e-6);
  EXPECT_LT(worst_penetration_after(s, heel), 1e-6);
}

TEST(RestCorrection, TheFreeMomentAndTheShearDoNotMoveTheRestPose) {
  const Sole6 s = sole6({Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ()}, {0.0, 0.0, 0.0});
  Wrench h = push_at(600.0, 0.0);
  h(0) = 180.0;  // 0.3 of the load as shear
  h(5) = 10.0;   // the free moment
  const Vec6 d = contact_rest_correction_PF(s.c, s.pen, h, kServo, 24);
  EXPECT_LT(d.norm(), 1e-9);
}

TEST(Hdr, GivenASoleTouchingOnTwoOfSixPointsThenAllTheFrictionTheFopAskedForIsRendered) {
  // A sole landing on a slope's top edge: 2 points touch, 4 are margin points 5 mm out. The FOP
  // spreads the foot's tangential action over all six.
  Sole6 s = sole6({Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ()}, {-0.005, 0.0, -0.005});
  FopResult fop;
  fop.count = s.c.count;
  for (int i = 0; i < s.c.count; ++i) fop.gamma_a_PF[static_cast<std::size_t>(i)] = Vec3(0.0, 10.0, -100.0);
  HdrConfig cfg;
  const HdrResult r = render(s.c, rigid_floor(), fop, s.pen, cfg);
  EXPECT_NEAR(r.h_r_PF(1), -60.0, 1e-9);
  // Without carrying the margin points' shares, a third of it: the sole slid sideways.
  cfg.carry_margin_friction = false;
  EXPECT_NEAR(render(s.c, rigid_floor(), fop, s.pen, cfg).h_r_PF(1), -20.0, 1e-9);
  // No point touching: no friction at all.
  for (auto& p : s.pen) p.signed_m = std::min(p.signed_m, -0.005);
  cfg.carry_margin_friction = true;
  EXPECT_NEAR(render(s.c, rigid_floor(), fop, s.pen, cfg).h_r_PF(1), 0.0, 1e-12);
}
