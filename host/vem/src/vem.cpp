// SPDX-License-Identifier: Apache-2.0
#include "cdli/vem/vem.hpp"

#include <algorithm>
#include <cmath>

#include "cdli/haptics/contact_dds.hpp"

namespace cdli::vem {

namespace {

bool rigid(const Eigen::Isometry3d& x) {
  if (!x.matrix().allFinite()) return false;
  const Mat3 R = x.linear();
  return (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6 && R.determinant() > 0.0;
}

}  // namespace

const char* to_string(SampleKind k) {
  switch (k) {
    case SampleKind::kNone:
      return "none";
    case SampleKind::kFull:
      return "full";
    case SampleKind::kHeartbeat:
      return "heartbeat";
    case SampleKind::kRejected:
      return "rejected";
  }
  return "?";
}

void to_wire(const haptics::MaterialTable& in, MaterialWire& storage, cdli_haptics_msg_MaterialTable& out) {
  const int n = std::clamp(in.count, 0, haptics::kMaxMaterials);
  for (int i = 0; i < n; ++i) {
    const haptics::Material& m = in.materials[static_cast<std::size_t>(i)];
    cdli_haptics_msg_Material& w = storage.m[static_cast<std::size_t>(i)];
    w.id = m.id;
    w.kind = m.kind == haptics::MaterialKind::kSoft ? 1U : 0U;
    w.stiffness_N_m = static_cast<float>(m.stiffness_N_m);
    w.damping_N_s_m = static_cast<float>(m.damping_N_s_m);
    w.inertia_kg = static_cast<float>(m.inertia_kg);
    w.mu_s = static_cast<float>(m.mu_s);
    w.mu_c = static_cast<float>(m.mu_c);
    w.restitution = static_cast<float>(m.restitution);
  }
  out.version = in.version;
  out.materials = {static_cast<std::uint32_t>(haptics::kMaxMaterials), static_cast<std::uint32_t>(n), storage.m.data(),
                   false};
}

Vem::Vem(const Scene& scene, const VemConfig& cfg)
    : cfg_(cfg), world_(scene, cfg.ode_contacts), materials_(scene.material_table()) {
  cfg_.rate_hz = std::clamp(std::isfinite(cfg_.rate_hz) ? cfg_.rate_hz : 200.0, 100.0, 10000.0);
  period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / cfg_.rate_hz));
  // The wire size depends on the count only (fixed-size fields, float32 sequences): measure it
  // once with the real serializer and cap the points at what the budget allows.
  haptics::ContactSet probe;
  haptics::WireStorage storage;
  cdli_haptics_msg_ContactSet wire{};
  max_points_ = 0;
  for (int n = 0; n <= haptics::kMaxContacts; ++n) {
    probe.count = n;
    haptics::to_wire(probe, storage, wire);
    bytes_[static_cast<std::size_t>(n)] = haptics::serialized_size(wire);
    if (bytes_[static_cast<std::size_t>(n)] <= cfg_.budget_bytes && n <= cfg_.select.max_points) max_points_ = n;
  }
  cfg_.select.max_points = max_points_;
  const std::uint16_t first = scene.materials.empty() ? 0 : scene.materials.front().material.id;
  for (FootState& f : feet_) f.idle_material = first;
}

std::uint32_t Vem::sample_bytes(int count) const {
  return bytes_[static_cast<std::size_t>(std::clamp(count, 0, haptics::kMaxContacts))];
}

bool Vem::changed(const haptics::ContactSet& now, const haptics::ContactSet& sent) const {
  if (now.count != sent.count || now.object_id != sent.object_id || now.material.id != sent.material.id) return true;
  const Deadband& d = cfg_.deadband;
  const double cos_max = std::cos(d.normal_rad);
  std::array<bool, haptics::kMaxContacts> used{};
  // Each point needs a partner in the sent set within every threshold (greedy, nearest first).
  for (int i = 0; i < now.count; ++i) {
    const haptics::ContactPoint& p = now.points[static_cast<std::size_t>(i)];
    int best = -1;
    double best_d = d.position_m;
    for (int j = 0; j < sent.count; ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      const haptics::ContactPoint& s = sent.points[static_cast<std::size_t>(j)];
      const double dist = (p.q_PF - s.q_PF).norm();
      if (dist <= best_d && p.n_PF.dot(s.n_PF) >= cos_max &&
          std::abs(p.penetration_m - s.penetration_m) <= d.penetration_m) {
        best = j;
        best_d = dist;
      }
    }
    if (best < 0) return true;
    used[static_cast<std::size_t>(best)] = true;
  }
  return false;
}

void Vem::merge_seam(std::uint32_t deepest) {
  const SceneObject* deep = deepest != 0 ? world_.scene().object(deepest) : nullptr;
  const haptics::Material* dm = deep != nullptr ? materials_.find(deep->material_id) : nullptr;
  if (dm == nullptr) return;
  for (int i = 0; i < raw_.count; ++i) {
    RawContact& c = raw_.c[static_cast<std::size_t>(i)];
    if (c.object_id == deepest) continue;
    const SceneObject* o = world_.scene().object(c.object_id);
    const haptics::Material* m = o != nullptr ? materials_.find(o->material_id) : nullptr;
    if (m != nullptr && m->kind == dm->kind) c.object_id = deepest;
  }
}

const VemOutput& Vem::step(std::int64_t now_ns, const std::array<Eigen::Isometry3d, 2>& lab_from_PF,
                           const Eigen::Isometry3d& world_from_lab) {
  const bool world_ok = rigid(world_from_lab);
  for (int f = 0; f < 2; ++f) {
    const auto k = static_cast<std::size_t>(f);
    FootState& st = feet_[k];
    out_.send[k] = false;
    out_.kind[k] = SampleKind::kNone;
    out_.raw_contacts[k] = 0;
    if (!world_ok || !rigid(lab_from_PF[k]) || (st.have_query && now_ns < st.last_query_ns)) {
      out_.kind[k] = SampleKind::kRejected;
      ++stats_.rejected_input[k];
      continue;
    }
    st.have_query = true;
    st.last_query_ns = now_ns;
    // The box is collided lowered by the margin (along its own z): a point of that box is the foot's
    // point with the same box coordinates, its depth less the margin along the normal.
    const Eigen::Isometry3d world_from_PF =
        world_from_lab * lab_from_PF[k] * Eigen::Translation3d(0.0, 0.0, -cfg_.contact_margin_m);
    world_.collide(cfg_.foot[k], world_from_PF, raw_);
    out_.raw_contacts[k] = raw_.count;
    stats_.raw_dropped[k] += static_cast<std::uint64_t>(raw_.dropped);

    haptics::ContactSet& cur = out_.current[k];
    cur.foot = static_cast<std::uint8_t>(f);
    cur.stamp_ns = now_ns;
    const std::uint32_t object = deepest_object(raw_);
    merge_seam(object);
    const int distinct = select_points(raw_, object, world_from_PF, cfg_.select, cur);
    if (distinct > cur.count) ++stats_.points_capped[k];
    bool clamped = false;
    for (int i = 0; i < cur.count; ++i) {
      haptics::ContactPoint& cp = cur.points[static_cast<std::size_t>(i)];
      double& b = cp.penetration_m;
      b -= cfg_.contact_margin_m * cp.n_PF.z();
      clamped = clamped || b > cfg_.max_penetration_m;
      b = std::min(b, cfg_.max_penetration_m);
    }
    if (clamped) ++stats_.depth_clamped[k];
    const SceneObject* obj = object != 0 ? world_.scene().object(object) : nullptr;
    if (obj != nullptr) st.idle_material = obj->material_id;
    // An empty set still names a material the host knows (its validation requires one).
    const haptics::Material* m = materials_.find(obj != nullptr ? obj->material_id : st.idle_material);
    cur.material = m != nullptr ? *m : haptics::Material{};

    const bool full = !st.have_sent || changed(cur, st.sent) || now_ns - st.full_ns >= cfg_.max_hold_ns;
    // A heartbeat is due when the next query would come later than heartbeat_ns after the last sample.
    const bool beat = st.have_sent && now_ns - st.last_sample_ns + period_ns_ > cfg_.heartbeat_ns;
    if (full) {
      st.sent = cur;
      st.full_ns = now_ns;
      st.have_sent = true;
      out_.kind[k] = SampleKind::kFull;
      ++stats_.full[k];
    } else if (beat) {
      // The held points keep their query's stamp, plus 1 ns per repeat: stamps then strictly
      // increase along the stream, which the host's restart detection requires (ContactInbox),
      // while the pose the host anchors them at (1 ms history) stays that of the query.
      ++st.sent.stamp_ns;
      out_.kind[k] = SampleKind::kHeartbeat;
      ++stats_.heartbeats[k];
    } else {
      ++stats_.quiet[k];
      continue;
    }
    st.sent.seq = ++st.seq;
    st.last_sample_ns = now_ns;
    out_.set[k] = st.sent;
    out_.send[k] = true;
    out_.bytes[k] = sample_bytes(st.sent.count);
  }
  return out_;
}

}  // namespace cdli::vem
