// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/gait_replay.hpp"

#include "cdli/haptics/contact_geometry.hpp"

namespace cdli::haptics::gait {

ContactSet replay_contacts(const ReplayConfig& cfg) {
  ContactSet s;
  s.material = cfg.floor;
  s.count = 4;
  const double xs[4] = {cfg.half_length_m, cfg.half_length_m, -cfg.half_length_m, -cfg.half_length_m};
  const double ys[4] = {cfg.half_width_m, -cfg.half_width_m, -cfg.half_width_m, cfg.half_width_m};
  for (std::size_t i = 0; i < 4; ++i) {
    s.points[i].q_PF = Vec3(xs[i], ys[i], 0.0);
    s.points[i].n_PF = Vec3::UnitZ();
    s.points[i].t_PF = Vec3::UnitX();
  }
  return s;
}

std::vector<ReplaySample> replay(const Gait& g, const ReplayConfig& cfg) {
  std::vector<ReplaySample> out;
  out.reserve(g.samples.size());
  const ContactSet set = replay_contacts(cfg);
  const Contacts c = merge_contacts(set, 0.010);
  ContactGeometry geo;
  Fop fop;
  for (const GaitSample& gs : g.samples) {
    ReplaySample r;
    r.t_s = gs.t_s;
    r.stance = gs.stance;
    r.h_a_PF = gs.h_a_PF;
    r.vertical_N = gs.vertical_N;
    const Contacts none{};
    const Contacts& cc = gs.stance ? c : none;
    const Selection sel = geo.select(cc, cfg.floor, gs.h_a_PF, Mat3::Identity());
    const FopResult f = fop.solve(cc, sel, cfg.floor.mu_s, gs.h_a_PF);
    // The static equilibrium depth of each point: the pushing points share the floor's stiffness
    // (render()), so a point pushing with p sinks n_push p / K.
    Penetrations pen{};
    int n_push = 0;
    for (int i = 0; i < cc.count; ++i) {
      n_push +=
          -cc.points[static_cast<std::size_t>(i)].n_PF.dot(f.gamma_a_PF[static_cast<std::size_t>(i)]) > 0.0 ? 1 : 0;
    }
    for (int i = 0; i < cc.count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      pen[k].depth_m = static_cast<double>(n_push) * -cc.points[k].n_PF.dot(f.gamma_a_PF[k]) / cfg.floor.stiffness_N_m;
    }
    const HdrResult h = render(cc, cfg.floor, f, pen);
    r.h_r_PF = h.h_r_PF;
    r.status = f.status;
    r.residual = f.residual;
    for (std::size_t k = 0; k < 4; ++k) {
      r.gamma_a[k] = f.gamma_a_PF[k];
      r.gamma_r[k] = h.gamma_r_PF[k];
      r.gamma_f[k] = h.gamma_f_PF[k];
      r.cone_cos[k] = f.cone_cos[k];
      r.slip[k] = f.slip[k];
      r.normal_sum_N += -f.gamma_a_PF[k].z();
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace cdli::haptics::gait
