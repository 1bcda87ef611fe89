// SPDX-License-Identifier: Apache-2.0
// cdli-gait-replay: the real gait through FOP and HDR (seed §5.3), drawing the seed's
// Fig. 12-15 as PNG files with their data (TSV beside each) and printing the checks.
//   cdli-gait-replay [file.mot] [out_dir] [--left]
#include <cmath>
#include <cstdio>
#include <string>

#include "cdli/haptics/gait.hpp"
#include "cdli/haptics/gait_replay.hpp"
#include "plot.hpp"

using namespace cdli::haptics;

int main(int argc, char** argv) {
  std::string path = CDLI_GAIT_FILE;
  std::string out_dir = "docs/haptics";
  bool left = false;
  int pos = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--left") {
      left = true;
    } else if (pos == 0) {
      path = a;
      ++pos;
    } else {
      out_dir = a;
    }
  }
  std::string err;
  const auto table = gait::load_mot(path, err);
  if (!table) {
    std::fprintf(stderr, "cdli-gait-replay: %s\n", err.c_str());
    return 1;
  }
  gait::GaitConfig gc;
  const auto g = gait::convert(*table, left ? gait::left_foot_columns() : gait::right_foot_columns(), gc, err);
  if (!g) {
    std::fprintf(stderr, "cdli-gait-replay: %s\n", err.c_str());
    return 1;
  }
  gait::ReplayConfig rc;
  rc.floor.mu_s = 0.6;
  rc.floor.mu_c = 0.5;
  const auto rs = gait::replay(*g, rc);

  const double bw = gc.target_mass_kg * kGravity_m_s2;
  const double cos_alpha = 1.0 / std::sqrt(1.0 + rc.floor.mu_s * rc.floor.mu_s);
  int stance = 0, stick = 0, slip = 0, unbalanced = 0, flag_mismatch = 0;
  double max_res = 0.0, max_sum_err = 0.0;
  for (const auto& r : rs) {
    if (!r.stance) continue;
    ++stance;
    stick += r.status == FopStatus::kStick ? 1 : 0;
    slip += r.status == FopStatus::kSlip ? 1 : 0;
    unbalanced += r.status == FopStatus::kUnbalanced ? 1 : 0;
    max_res = std::max(max_res, r.residual);
    if (r.vertical_N > 0.05 * bw) {
      max_sum_err = std::max(max_sum_err, std::abs(r.normal_sum_N - r.vertical_N) / r.vertical_N);
    }
    for (std::size_t k = 0; k < 4; ++k) {
      const bool outside = r.gamma_a[k].norm() > 1e-9 && r.cone_cos[k] < cos_alpha - 1e-9;
      flag_mismatch += r.slip[k] != outside ? 1 : 0;
    }
  }
  std::printf("gait replay: %s, %s foot, %.1f kg -> %.1f kg (x%.4f), %.0f Hz\n", path.c_str(), left ? "left" : "right",
              gc.subject_mass_kg, gc.target_mass_kg, g->scale, gc.rate_hz);
  for (const auto& st : g->stances) {
    std::printf("  stance %.3f-%.3f s: belt %.3f m/s (estimated), CoP excursion along the foot %.3f m\n", st.t0_s,
                st.t1_s, st.belt_speed_m_s, st.cop_range_m);
  }
  std::printf("  samples %zu, in stance %d: stick %d, slip %d, unbalanced %d\n", rs.size(), stance, stick, slip,
              unbalanced);
  std::printf("  max |Pi_o (h_a - R G_a)| = %.3e (N, N·m)\n", max_res);
  std::printf("  max |sum normal - file vertical| / vertical = %.3e (where vertical > 5 %% BW)\n", max_sum_err);
  std::printf("  slip flags vs cone condition: %d mismatches\n", flag_mismatch);

  using cdli::util::Plot;
  using cdli::util::Series;
  const char* names[6] = {"Fx", "Fy", "Fz", "Mx", "My", "Mz"};
  Plot f12;
  f12.title = "Fig. 12: reaction wrench h_r on the right platform (N, N·m)";
  f12.xlabel = "time (s)";
  f12.ylabel = "N  /  N·m";
  for (int j = 0; j < 6; ++j) {
    Series s;
    s.title = std::string(names[j]) + (j < 3 ? " (N)" : " (N·m)");
    for (const auto& r : rs) {
      s.x.push_back(r.t_s);
      s.y.push_back(r.h_r_PF(j));
    }
    f12.series.push_back(s);
  }
  Plot f13, f14, f15;
  f13.title = "Fig. 13: contact reaction forces |G_r,i| / body weight";
  f13.xlabel = "time (s)";
  f13.ylabel = "|G_r,i| / BW";
  f14.title = "Fig. 14: friction-cone condition -n^T G_a,i / |G_a,i| (slip below cos alpha)";
  f14.xlabel = "time (s)";
  f14.ylabel = "cos of the force's angle to -n";
  f15.title = "Fig. 15: friction force |G_f,i| (N)";
  f15.xlabel = "time (s)";
  f15.ylabel = "N";
  const char* corner[4] = {"toe left", "toe right", "heel right", "heel left"};
  for (std::size_t k = 0; k < 4; ++k) {
    Series a, b, c;
    a.title = b.title = c.title = std::string("contact ") + std::to_string(k) + " (" + corner[k] + ")";
    for (const auto& r : rs) {
      a.x.push_back(r.t_s);
      a.y.push_back(r.gamma_r[k].norm() / bw);
      if (r.stance && r.gamma_a[k].norm() > 1e-6) {
        b.x.push_back(r.t_s);
        b.y.push_back(r.cone_cos[k]);
      }
      c.x.push_back(r.t_s);
      c.y.push_back(r.gamma_f[k].norm());
    }
    b.style = "points pt 7 ps 0.4";
    f13.series.push_back(a);
    f14.series.push_back(b);
    f15.series.push_back(c);
  }
  Series ca;
  ca.title = "cos(alpha), mu_s = 0.6";
  ca.x = {rs.front().t_s, rs.back().t_s};
  ca.y = {cos_alpha, cos_alpha};
  f14.series.push_back(ca);
  f14.extra.push_back("set yrange [0.5:1.02]");
  const std::string figs[4] = {"fig12_reaction_wrench.png", "fig13_contact_forces.png", "fig14_friction_cone.png",
                               "fig15_friction_force.png"};
  const Plot* plots[4] = {&f12, &f13, &f14, &f15};
  for (int i = 0; i < 4; ++i) {
    const std::string e = cdli::util::render_png(*plots[i], out_dir + "/" + figs[i]);
    if (!e.empty()) {
      std::fprintf(stderr, "cdli-gait-replay: %s\n", e.c_str());
      return 1;
    }
    std::printf("  wrote %s/%s (+ .tsv)\n", out_dir.c_str(), figs[i].c_str());
  }
  return (unbalanced == 0 && flag_mismatch == 0 && max_res < 1e-6 && max_sum_err < 0.01) ? 0 : 2;
}
