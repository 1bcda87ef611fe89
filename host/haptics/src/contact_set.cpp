// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/contact_set.hpp"

#include <cmath>

#include "ContactSet.h"

namespace cdli::haptics {

namespace {

bool finite3(const cdli_haptics_msg_Vec3f& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

Vec3 to_vec(const cdli_haptics_msg_Vec3f& v) {
  return {static_cast<double>(v.x), static_cast<double>(v.y), static_cast<double>(v.z)};
}

bool physical(const Material& m) {
  const bool finite = std::isfinite(m.stiffness_N_m) && std::isfinite(m.damping_N_s_m) && std::isfinite(m.inertia_kg) &&
                      std::isfinite(m.mu_s) && std::isfinite(m.mu_c) && std::isfinite(m.restitution);
  return finite && m.stiffness_N_m > 0.0 && m.damping_N_s_m >= 0.0 && m.inertia_kg >= 0.0 && m.mu_s >= 0.0 &&
         m.mu_c >= 0.0 && m.mu_c <= m.mu_s + 1e-12 && m.restitution >= 0.0 && m.restitution <= 1.0;
}

}  // namespace

const Material* MaterialTable::find(std::uint16_t id) const {
  for (int i = 0; i < count; ++i) {
    if (materials[static_cast<std::size_t>(i)].id == id) return &materials[static_cast<std::size_t>(i)];
  }
  return nullptr;
}

bool MaterialTable::put(const Material& m) {
  if (!physical(m)) return false;
  for (int i = 0; i < count; ++i) {
    if (materials[static_cast<std::size_t>(i)].id == m.id) {
      materials[static_cast<std::size_t>(i)] = m;
      return true;
    }
  }
  if (count >= kMaxMaterials) return false;
  materials[static_cast<std::size_t>(count++)] = m;
  return true;
}

const char* to_string(Reject r) {
  switch (r) {
    case Reject::kNone:
      return "none";
    case Reject::kNonFinite:
      return "non-finite number";
    case Reject::kTooMany:
      return "too many points";
    case Reject::kSizeMismatch:
      return "inconsistent sequence lengths";
    case Reject::kBadNormal:
      return "normal not unit";
    case Reject::kBadTangent:
      return "tangent not unit or not normal to the normal";
    case Reject::kBadPenetration:
      return "penetration out of range";
    case Reject::kOutOfRange:
      return "point out of range";
    case Reject::kUnknownMaterial:
      return "unknown material";
    case Reject::kWrongFoot:
      return "wrong foot";
    case Reject::kStale:
      return "stale sequence number";
    case Reject::kRestartPending:
      return "restarted VEM, not yet confirmed";
    case Reject::kCount:
      break;
  }
  return "?";
}

Reject validate(const cdli_haptics_msg_ContactSet& wire, const MaterialTable& materials, std::uint8_t foot,
                const ValidationLimits& limits, ContactSet& out) {
  const std::uint32_t n = wire.points_PF._length;
  if (n > static_cast<std::uint32_t>(kMaxContacts)) return Reject::kTooMany;
  if (wire.normals_PF._length != n || wire.tangents_PF._length != n || wire.penetrations_m._length != n) {
    return Reject::kSizeMismatch;
  }
  if (n > 0 && (wire.points_PF._buffer == nullptr || wire.normals_PF._buffer == nullptr ||
                wire.tangents_PF._buffer == nullptr || wire.penetrations_m._buffer == nullptr)) {
    return Reject::kSizeMismatch;
  }
  if (wire.foot != foot) return Reject::kWrongFoot;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!finite3(wire.points_PF._buffer[i]) || !finite3(wire.normals_PF._buffer[i]) ||
        !finite3(wire.tangents_PF._buffer[i]) || !std::isfinite(wire.penetrations_m._buffer[i])) {
      return Reject::kNonFinite;
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const Vec3 q = to_vec(wire.points_PF._buffer[i]);
    const Vec3 nn = to_vec(wire.normals_PF._buffer[i]);
    const Vec3 t = to_vec(wire.tangents_PF._buffer[i]);
    const double b = static_cast<double>(wire.penetrations_m._buffer[i]);
    if (std::abs(nn.norm() - 1.0) > limits.unit_tol) return Reject::kBadNormal;
    if (std::abs(t.norm() - 1.0) > limits.unit_tol || std::abs(t.dot(nn)) > limits.unit_tol) {
      return Reject::kBadTangent;
    }
    if (b < -limits.max_gap_m || b > limits.max_penetration_m) return Reject::kBadPenetration;
    if (q.norm() > limits.max_point_distance_m) return Reject::kOutOfRange;
  }
  const Material* m = materials.find(wire.material_id);
  if (m == nullptr) return Reject::kUnknownMaterial;

  out.seq = wire.seq;
  out.stamp_ns = wire.stamp_ns;
  out.foot = wire.foot;
  out.object_id = wire.object_id;
  out.material = *m;
  out.count = static_cast<int>(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    ContactPoint& p = out.points[i];
    p.q_PF = to_vec(wire.points_PF._buffer[i]);
    // Renormalised in double: float32 unit vectors are unit to about 1e-7 only.
    p.n_PF = to_vec(wire.normals_PF._buffer[i]).normalized();
    const Vec3 t = to_vec(wire.tangents_PF._buffer[i]);
    p.t_PF = (t - p.n_PF * p.n_PF.dot(t)).normalized();
    p.penetration_m = static_cast<double>(wire.penetrations_m._buffer[i]);
  }
  return Reject::kNone;
}

Reject convert(const cdli_haptics_msg_MaterialTable& wire, MaterialTable& out) {
  if (wire.materials._length > static_cast<std::uint32_t>(kMaxMaterials)) return Reject::kTooMany;
  if (wire.materials._length > 0 && wire.materials._buffer == nullptr) return Reject::kSizeMismatch;
  MaterialTable t;
  t.version = wire.version;
  for (std::uint32_t i = 0; i < wire.materials._length; ++i) {
    const cdli_haptics_msg_Material& w = wire.materials._buffer[i];
    Material m;
    m.id = w.id;
    if (w.kind > 1) return Reject::kOutOfRange;
    m.kind = w.kind == 0 ? MaterialKind::kRigid : MaterialKind::kSoft;
    m.stiffness_N_m = static_cast<double>(w.stiffness_N_m);
    m.damping_N_s_m = static_cast<double>(w.damping_N_s_m);
    m.inertia_kg = static_cast<double>(w.inertia_kg);
    m.mu_s = static_cast<double>(w.mu_s);
    m.mu_c = static_cast<double>(w.mu_c);
    m.restitution = static_cast<double>(w.restitution);
    if (!t.put(m)) return Reject::kNonFinite;
  }
  out = t;
  return Reject::kNone;
}

Reject ContactInbox::offer(const cdli_haptics_msg_ContactSet& wire, const MaterialTable& materials) {
  ContactSet s;
  Reject r = validate(wire, materials, foot_, limits_, s);
  // Wrap-safe "newer than": the VEM's counter may wrap after 2^32 sets.
  if (r == Reject::kNone && have_seq_ && static_cast<std::int32_t>(wire.seq - last_good_.seq) <= 0) {
    if (wire.stamp_ns > last_good_.stamp_ns) {
      // Behind in seq, ahead in time: a reordered old set cannot be newer than the last good one,
      // so this is a restarted VEM (or a second publisher). Confirm it over a few sets.
      const bool continues = restart_run_ > 0 && static_cast<std::int32_t>(wire.seq - restart_seq_) > 0 &&
                             wire.stamp_ns > restart_stamp_ns_;
      restart_run_ = continues ? restart_run_ + 1 : 1;
      restart_seq_ = wire.seq;
      restart_stamp_ns_ = wire.stamp_ns;
      if (restart_run_ >= limits_.restart_confirm_sets) {
        restart_run_ = 0;
        restarts_.fetch_add(1, std::memory_order_relaxed);
      } else {
        r = Reject::kRestartPending;
      }
    } else {
      r = Reject::kStale;
    }
  } else if (r == Reject::kNone && have_seq_ && wire.stamp_ns < last_good_.stamp_ns) {
    // Ahead in seq but behind in time: a late set of a stream that has since been replaced.
    r = Reject::kStale;
  } else if (r == Reject::kNone) {
    restart_run_ = 0;  // the current stream is alive: no restart
  }
  if (r != Reject::kNone) {
    rejected_[static_cast<std::size_t>(r)].fetch_add(1, std::memory_order_relaxed);
    rejected_total_.fetch_add(1, std::memory_order_relaxed);
    return r;
  }
  have_seq_ = true;
  last_good_ = s;
  slot_.publish(s);
  accepted_.fetch_add(1, std::memory_order_relaxed);
  return Reject::kNone;
}

}  // namespace cdli::haptics
