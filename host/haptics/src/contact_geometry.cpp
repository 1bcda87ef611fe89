// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/contact_geometry.hpp"

#include <cmath>
#include <numbers>

namespace cdli::haptics {

Contacts merge_contacts(const ContactSet& set, double merge_distance_m) {
  Contacts out;
  std::array<int, kMaxContacts> members{};
  std::array<Vec3, kMaxContacts> n_sum{};
  const int n = set.count < kMaxContacts ? set.count : kMaxContacts;
  for (int i = 0; i < n; ++i) {
    const ContactPoint& p = set.points[static_cast<std::size_t>(i)];
    int hit = -1;
    for (int k = 0; k < out.count; ++k) {
      if ((out.points[static_cast<std::size_t>(k)].q_PF - p.q_PF).norm() < merge_distance_m) {
        hit = k;
        break;
      }
    }
    if (hit < 0) {
      const auto k = static_cast<std::size_t>(out.count++);
      out.points[k] = p;
      members[k] = 1;
      n_sum[k] = p.n_PF;
      continue;
    }
    const auto k = static_cast<std::size_t>(hit);
    ContactPoint& c = out.points[k];
    const double w = 1.0 / static_cast<double>(members[k] + 1);
    c.q_PF = c.q_PF * (1.0 - w) + p.q_PF * w;
    n_sum[k] += p.n_PF;
    members[k] += 1;
    if (p.penetration_m > c.penetration_m) c.penetration_m = p.penetration_m;
  }
  for (int k = 0; k < out.count; ++k) {
    ContactPoint& c = out.points[static_cast<std::size_t>(k)];
    const Vec3 ns = n_sum[static_cast<std::size_t>(k)];
    // Opposite normals inside 10 mm (a thin edge) cannot be averaged; keep the first one.
    if (ns.norm() > 1e-6) c.n_PF = ns.normalized();
    c.t_PF = c.t_PF - c.n_PF * c.n_PF.dot(c.t_PF);
    c.t_PF = c.t_PF.norm() > 1e-6 ? c.t_PF.normalized() : basis_from_normal(c.n_PF, Vec3::UnitX()).col(0);
  }
  return out;
}

namespace {

Vec3 mean_normal(const Contacts& c) {
  Vec3 s = Vec3::Zero();
  for (int i = 0; i < c.count; ++i) s += c.points[static_cast<std::size_t>(i)].n_PF;
  return s.norm() > 1e-9 ? Vec3(s.normalized()) : Vec3::UnitZ();
}

void finish(Selection& s, const Mat3& Q) {
  const Mat6 Qg = block_rotation(s.Qc);
  s.Pi_PF = Qg * s.Sc_diag.asDiagonal() * Qg.transpose();
  s.Pio_PF = Qg * s.So_diag.asDiagonal() * Qg.transpose();
  const Mat6 Qo = block_rotation(Q);
  s.Pi_G = Qo * s.Pi_PF * Qo.transpose();
  s.Pio_G = Qo * s.Pio_PF * Qo.transpose();
  for (int j = 0; j < 6; ++j) {
    if (s.Sc_diag(j) > 0.5) {
      s.classes[static_cast<std::size_t>(j)] = ControlClass::kAdmittance;
    } else if (s.So_diag(j) > 0.5) {
      s.classes[static_cast<std::size_t>(j)] = ControlClass::kImpedance;
    } else {
      s.classes[static_cast<std::size_t>(j)] = ControlClass::kNullForce;
    }
  }
}

}  // namespace

void case_matrices(const Contacts& c, const GeometryConfig& cfg, Selection& s) {
  s.contact_case = c.count >= 3 ? 3 : c.count;
  s.n_mean_PF = mean_normal(c);
  const bool sole = (s.n_mean_PF - Vec3::UnitZ()).norm() <= cfg.sole_normal_tol;
  s.Sc_diag.setZero();
  s.So_diag.setZero();
  s.Qc.setIdentity();
  switch (s.contact_case) {
    case 0:
      break;
    case 1: {
      // §4.1: only the normal is constrained; Q_c is any frame with z_c along n (its tangents
      // do not enter Pi because S_c selects z_c alone).
      const ContactPoint& p = c.points[0];
      s.Qc = basis_from_normal(p.n_PF, p.t_PF);
      s.Sc_diag << 0, 0, 1, 0, 0, 0;
      // A point carries a force and no moment: the FOP constrains the three forces ((10)-(11)).
      s.So_diag << 1, 1, 1, 0, 0, 0;
      break;
    }
    case 2: {
      const Vec3 d = c.points[1].q_PF - c.points[0].q_PF;
      if (sole) {
        // (13), (14). Q_c is the G_c -> G_PF rotation whose x_c runs along the line P1P2: the
        // transpose of (12) as printed, which maps G_PF to G_c.
        const double phi = d.x() != 0.0 ? std::atan(d.y() / d.x()) : std::numbers::pi / 2.0;
        s.Qc << std::cos(phi), -std::sin(phi), 0.0, std::sin(phi), std::cos(phi), 0.0, 0.0, 0.0, 1.0;
      } else {
        // Contacts on a side of the foot box: z_c along the mean normal, x_c along the line.
        s.Qc = basis_from_normal(s.n_mean_PF, d);
      }
      // §4.2: z_c and the rotation about y_c in admittance; x_c, y_c and the rotation about
      // z_c in impedance (friction); the rotation about the line x_c is free (null force).
      s.Sc_diag << 0, 0, 1, 0, 1, 0;
      s.So_diag << 1, 1, 1, 0, 1, 1;
      break;
    }
    default: {
      // §4.3: Q_c = I for a sole contact; all DOFs constrained, x_c and y_c in impedance.
      if (!sole) s.Qc = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), s.n_mean_PF).toRotationMatrix();
      s.Sc_diag << 0, 0, 1, 1, 1, 1;
      s.So_diag << 1, 1, 1, 1, 1, 1;
      break;
    }
  }
}

Selection ContactGeometry::select(const Contacts& c, const Material& m, const Wrench& h_a_PF, const Mat3& Q,
                                  bool approaching, double max_signed_pen_m) {
  Selection s;
  case_matrices(c, cfg_, s);
  // The push-direction rule: the component of the foot's force against the object's normal,
  // while the foot touches the object.
  const double push_N = -s.n_mean_PF.dot(h_a_PF.head<3>());
  const bool nan_pen = std::isnan(max_signed_pen_m);
  if (c.count == 0 || nan_pen) {
    pushing_ = false;
  } else if (pushing_) {
    pushing_ = max_signed_pen_m >= -cfg_.release_gap_m && (approaching || push_N > cfg_.push_exit_N);
  } else {
    pushing_ = max_signed_pen_m >= -cfg_.approach_gap_m && (approaching || push_N > cfg_.push_enter_N);
  }
  s.pushing = pushing_;
  if (!pushing_) {
    // Not pushing: the contact is eliminated, free motion under null-force control.
    s.Sc_diag.setZero();
    s.So_diag.setZero();
  } else if (m.kind == MaterialKind::kSoft) {
    // A soft object is rendered in impedance, the normal included; the FOP still distributes.
    s.Sc_diag.setZero();
  }
  finish(s, Q);
  return s;
}

}  // namespace cdli::haptics
