// SPDX-License-Identifier: Apache-2.0
// cdli-sil: the lockstep SIL of the whole machine from the command line; writes the report
// (summary.json, PNG plots, index.html) into --out DIR. See docs/sil.md.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdli/sil/sil.hpp"
#include "plot.hpp"

using cdli::sil::FaultSpec;
using cdli::sil::SilConfig;
using nlohmann::json;

namespace {

void usage() {
  std::cerr << "usage: cdli-sil [--scene FILE] [--gait FILE | --gait-speed M_S --cadence STEPS_MIN] [--mass KG]\n"
               "                [--duration-s S] [--seed N] [--fault KIND@T_S[,key=value...]]... [--static-host]\n"
               "                [--vem-latency-ms MS] [--out DIR]\n"
               "                [--inertia-scale 0..1] [--imu-filter-hz HZ] [--load-N N (down on the left foot)]\n"
               "faults: cable-cut, adc-stuck, adc-rail-low, adc-rail-high, encoder-loss, reel-silent (reel=0..15),\n"
               "        can-drop, can-corrupt (bus=0..3, rate=P), can-delay (bus, delay_ms), vem-silent (dur_s),\n"
               "        wrench-spike, push-out (platform=0|1, force_N, dur_s); see docs/sil.md\n";
}

bool number(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(out);
}

void progress(double f, void*) {
  const int w = 40;
  const int n = static_cast<int>(f * w);
  std::fprintf(stderr, "\r[%s%s] %3d %%", std::string(static_cast<std::size_t>(n), '#').c_str(),
               std::string(static_cast<std::size_t>(w - n), ' ').c_str(), static_cast<int>(f * 100.0));
  if (f >= 1.0) std::fprintf(stderr, "\n");
}

json fault_json(const cdli::sil::FaultOutcome& o) {
  return json{{"kind", cdli::sil::to_string(o.spec.kind)},
              {"t_s", o.spec.t_s},
              {"reel", o.spec.reel},
              {"bus", o.spec.bus},
              {"platform", o.spec.platform},
              {"injected", o.injected},
              {"firmware_detection_s", o.fw_detect_s},
              {"firmware_reaction", o.fw_reaction},
              {"host_detection_s", o.host_detect_s},
              {"host_reaction", o.host_reaction},
              {"cables_within_limits", o.cables_within_limits},
              {"longest_below_tau_min_s", o.max_slack_s},
              {"min_tension_N", o.min_tension_N},
              {"max_tension_N", o.max_tension_N}};
}

std::string plots(const std::string& dir, const cdli::sil::Sil& sil, const cdli::sil::SilSummary& s, double bw_N,
                  std::vector<std::pair<std::string, std::string>>& figs) {
  using cdli::util::Plot;
  using cdli::util::Series;
  auto mk = [](std::string title, std::vector<double> x, std::vector<double> y) {
    Series se;
    se.title = std::move(title);
    se.x = std::move(x);
    se.y = std::move(y);
    return se;
  };
  auto plot = [](const char* title, const char* xl, const char* yl) {
    Plot pl;
    pl.title = title;
    pl.xlabel = xl;
    pl.ylabel = yl;
    pl.width_px = 1100;
    pl.height_px = 600;
    return pl;
  };
  const auto& tr = sil.trace();
  if (tr.empty()) return {};
  std::vector<double> t;
  t.reserve(tr.size());
  for (const auto& r : tr) t.push_back(r.t_s);
  auto col = [&](auto get) {
    std::vector<double> v;
    v.reserve(tr.size());
    for (const auto& r : tr) v.push_back(static_cast<double>(get(r)));
    return v;
  };
  std::string err;
  {
    Plot p = plot("Cable tensions (truth) against tau_min / tau_max", "t [s]", "tension [N]");
    for (int i = 0; i < 16; ++i) {
      p.series.push_back(mk("reel " + std::to_string(i), t,
                            col([i](const auto& r) { return r.tension_N[static_cast<std::size_t>(i)]; })));
    }
    p.series.push_back(mk("tau_min", t, std::vector<double>(t.size(), s.tau_min_N)));
    p.series.push_back(mk("tau_max", t, std::vector<double>(t.size(), s.tau_max_N)));
    err += cdli::util::render_png(p, dir + "/tensions.png");
    figs.emplace_back("tensions.png", "Cable tensions of all 16 reels against the limits");
  }
  {
    Plot p = plot("Wrench tracking: the foot's force on the platform vs the rendered reaction h_r (z)", "t [s]",
                  "force z [N]");
    for (int k = 0; k < 2; ++k) {
      const int ii = k * 3 + 2;
      const auto i = static_cast<std::size_t>(ii);
      p.series.push_back(
          mk("foot on platform " + std::to_string(k), t, col([i](const auto& r) { return r.force_N[i]; })));
      p.series.push_back(mk("h_r host " + std::to_string(k), t, col([i](const auto& r) { return r.h_r_N[i]; })));
    }
    err += cdli::util::render_png(p, dir + "/wrench_tracking.png");
    figs.emplace_back("wrench_tracking.png", "Wrench tracking (vertical)");
  }
  {
    Plot p = plot("Fig. 12 (simulated walk): reaction wrench h_r rendered by the host", "t [s]", "force [N]");
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 2; ++k) {
      for (int a = 0; a < 3; ++a) {
        const int ii = k * 3 + a;
        const auto i = static_cast<std::size_t>(ii);
        p.series.push_back(mk(std::string("h_r ") + ax[a] + " foot " + std::to_string(k), t,
                              col([i](const auto& r) { return r.h_r_N[i]; })));
      }
    }
    err += cdli::util::render_png(p, dir + "/fig12_reaction_wrench.png");
    figs.emplace_back("fig12_reaction_wrench.png", "Seed Fig. 12 for the simulated walk: the reaction wrench");
  }
  {
    // The seed's Fig. 13-15 for the simulated walk, per foot and merged contact point.
    Plot f13 = plot("Fig. 13 (simulated walk): contact reaction forces |G_r,i| / body weight", "t [s]", "|G_r,i| / BW");
    Plot f14 = plot("Fig. 14 (simulated walk): friction-cone condition -n^T G_a,i / |G_a,i| (slip below cos alpha)",
                    "t [s]", "cos of the force's angle to -n");
    Plot f15 = plot("Fig. 15 (simulated walk): friction force |G_f,i|", "t [s]", "N");
    for (int k = 0; k < 2; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      for (std::size_t i = 0; i < 4U; ++i) {
        const std::string name = std::string(k == 0 ? "left" : "right") + " contact " + std::to_string(i);
        f13.series.push_back(mk(name, t, col([&](const auto& r) { return r.gamma_r_N[ku][i] / bw_N; })));
        std::vector<double> tx, cy;
        for (const auto& r : tr) {
          if (r.gamma_a_N[ku][i] > 1e-3F) {
            tx.push_back(r.t_s);
            cy.push_back(static_cast<double>(r.cone_cos[ku][i]));
          }
        }
        Series pts = mk(name, tx, cy);
        pts.style = "points pt 7 ps 0.4";
        f14.series.push_back(pts);
        f15.series.push_back(mk(name, t, col([&](const auto& r) { return r.gamma_f_N[ku][i]; })));
      }
    }
    f14.extra.push_back("set yrange [0.5:1.02]");
    err += cdli::util::render_png(f13, dir + "/fig13_contact_forces.png");
    figs.emplace_back("fig13_contact_forces.png", "Seed Fig. 13 for the simulated walk: per-contact reaction forces");
    err += cdli::util::render_png(f14, dir + "/fig14_friction_cone.png");
    figs.emplace_back("fig14_friction_cone.png", "Seed Fig. 14 for the simulated walk: the friction-cone condition");
    err += cdli::util::render_png(f15, dir + "/fig15_friction_force.png");
    figs.emplace_back("fig15_friction_force.png", "Seed Fig. 15 for the simulated walk: per-contact friction forces");
  }
  {
    Plot p = plot("Platform trajectories (truth) and the walker's desired foot positions", "t [s]", "position [m]");
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 2; ++k) {
      for (int a = 0; a < 3; ++a) {
        const int ii = k * 3 + a;
        const auto i = static_cast<std::size_t>(ii);
        p.series.push_back(mk(std::string("p") + ax[a] + " platform " + std::to_string(k), t,
                              col([i](const auto& r) { return r.p_m[i]; })));
        p.series.push_back(mk(std::string("desired ") + ax[a] + " " + std::to_string(k), t,
                              col([i](const auto& r) { return r.p_d_m[i]; })));
      }
    }
    err += cdli::util::render_png(p, dir + "/trajectories.png");
    figs.emplace_back("trajectories.png", "Platform trajectories");
  }
  {
    Plot p = plot("Avatar in the world", "x [m]", "z [m]");
    p.series.push_back(
        mk("hip", col([](const auto& r) { return r.avatar_m[0]; }), col([](const auto& r) { return r.avatar_m[2]; })));
    err += cdli::util::render_png(p, dir + "/avatar.png");
    figs.emplace_back("avatar.png", "The avatar's path (world x, z)");
  }
  return err;
}

}  // namespace

static int run(int argc, char** argv) {
  SilConfig cfg;
  cfg.trace_every_ms = 5;
  std::string out_dir = "sil-report";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto need = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::cerr << "cdli-sil: " << a << " needs " << what << "\n";
        std::exit(2);
      }
      return argv[++i];
    };
    double v = 0.0;
    if (a == "--scene") {
      cfg.scene_file = need("a scene file");
    } else if (a == "--gait") {
      cfg.gait = cdli::sil::GaitKind::kFile;
      cfg.gait_file = need("a gait file");
    } else if (a == "--gait-speed" || a == "--cadence" || a == "--mass" || a == "--duration-s" || a == "--seed" ||
               a == "--vem-latency-ms" || a == "--inertia-scale" || a == "--imu-filter-hz" || a == "--load-N") {
      const char* s = need("a number");
      if (!number(s, v) || v < 0.0) {
        std::cerr << "cdli-sil: " << a << " '" << s << "' is not a number >= 0\n";
        return 2;
      }
      if (a == "--gait-speed") {
        cfg.gait_speed_m_s = v;
        if (cfg.gait == cdli::sil::GaitKind::kNone) cfg.gait = cdli::sil::GaitKind::kParametric;
      }
      if (a == "--cadence") {
        cfg.gait_cadence_steps_min = v;
        if (cfg.gait == cdli::sil::GaitKind::kNone) cfg.gait = cdli::sil::GaitKind::kParametric;
      }
      if (a == "--mass") cfg.body_mass_kg = v;
      if (a == "--duration-s") cfg.duration_s = v;
      if (a == "--seed") cfg.seed = static_cast<std::uint64_t>(v);
      if (a == "--vem-latency-ms") cfg.vem_latency_s = v * 1e-3;
      if (a == "--inertia-scale") cfg.controller.platform.inertia_compensation_scale = v;
      if (a == "--imu-filter-hz") cfg.controller.platform.imu_accel_filter_hz = v;
      if (a == "--load-N") cfg.foot_wrench_G[0](2) = -v;
    } else if (a == "--fault") {
      FaultSpec f;
      const std::string e = cdli::sil::parse_fault(need("a fault spec"), f);
      if (!e.empty()) {
        std::cerr << "cdli-sil: " << e << "\n";
        return 2;
      }
      cfg.faults.push_back(f);
    } else if (a == "--static-host") {
      cfg.host = cdli::sil::HostKind::kStatic;
    } else if (a == "--out") {
      out_dir = need("a directory");
    } else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::cerr << "cdli-sil: unknown option '" << a << "'\n";
      usage();
      return 2;
    }
  }
  std::string err;
  auto sil = cdli::sil::Sil::create(cfg, err);
  if (!sil) {
    std::cerr << "cdli-sil: " << err << "\n";
    return 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::cerr << "cdli-sil: cannot create " << out_dir << ": " << ec.message() << "\n";
    return 1;
  }
  sil->run(isatty(STDERR_FILENO) != 0 ? progress : nullptr, nullptr);
  const auto& s = sil->summary();
  const auto& L = s.loop;
  json cables = json::array();
  for (int i = 0; i < 16; ++i) {
    const auto& c = s.cables[static_cast<std::size_t>(i)];
    cables.push_back({{"reel", i},
                      {"min_N", c.min_N},
                      {"max_N", c.max_N},
                      {"below_tau_min_s", c.below_min_s},
                      {"slack_s", c.slack_s},
                      {"above_tau_max_s", c.above_max_s},
                      {"tracking_rms_N", c.rms_error_N()}});
  }
  json faults = json::array();
  for (const auto& o : s.faults) faults.push_back(fault_json(o));
  const json j = {{"sim_time_s", s.sim_time_s},
                  {"wall_time_s", s.wall_time_s},
                  {"real_time_factor", s.wall_time_s > 0.0 ? s.sim_time_s / s.wall_time_s : 0.0},
                  {"seed", cfg.seed},
                  {"scene", cfg.scene_file},
                  {"gait", cfg.gait == cdli::sil::GaitKind::kFile
                               ? cfg.gait_file
                               : (cfg.gait == cdli::sil::GaitKind::kParametric ? "parametric" : "none")},
                  {"host_state", sil->host_state()},
                  {"hazards", {L.hazards_left, L.hazards_right}},
                  {"t_active_s", L.t_active_s},
                  {"tension",
                   {{"tau_min_N", s.tau_min_N},
                    {"tau_max_N", s.tau_max_N},
                    {"min_N", s.min_tension_N},
                    {"max_N", s.max_tension_N},
                    {"all_within_limits", s.all_within_limits},
                    {"tracking_rms_all_N", s.rms_error_all_N},
                    {"tracking_rms_worst_N", s.worst_rms_error_N},
                    {"tracking_rms_worst_cable", s.worst_rms_cable},
                    {"cables", cables}}},
                  {"tracking",
                   {{"pose_estimate_error_max_m", L.pose_est_error_max_m},
                    {"cable_wrench_error_rms_N", L.wrench_err_rms_N},
                    {"platform_offset_max_m", s.max_pose_error_m}}},
                  {"contact",
                   {{"penetration_max_m", L.max_penetration_m},
                    {"penetration_mean_m", L.mean_penetration_m},
                    {"contact_force_max_N", L.max_contact_force_N},
                    {"vem_samples", L.vem_samples}}},
                  {"otd",
                   {{"min_margin_N", L.min_otd_margin_N},
                    {"scaled_cycles", L.otd_scaled_cycles},
                    {"infeasible_cycles", L.otd_infeasible_cycles},
                    {"max_setpoint_step_N", L.max_setpoint_step_N},
                    {"max_setpoint_step_t_s", L.max_setpoint_step_t_s},
                    {"max_setpoint_step_reel", L.max_setpoint_step_reel},
                    {"max_class_switch_step_N", L.max_switch_setpoint_step_N},
                    {"max_class_switch_step_t_s", L.max_switch_setpoint_step_t_s},
                    {"max_class_switch_step_reel", L.max_switch_setpoint_step_reel},
                    {"max_class_switch_window_step_N", L.max_switch_window_step_N},
                    {"max_class_switch_window_step_t_s", L.max_switch_window_step_t_s},
                    {"max_class_switch_window_step_reel", L.max_switch_window_step_reel},
                    {"class_switch_cycles", L.class_switches}}},
                  {"deadline",
                   {{"host_cycle_p50_us", s.host_cycle_p50_us},
                    {"host_cycle_p99_us", s.host_cycle_p99_us},
                    {"host_cycle_max_us", s.host_cycle_max_us},
                    {"budget_us", 100.0}}},
                  {"walk",
                   {{"walk_time_s", L.walk_time_s},
                    {"avatar_advance_m", L.avatar_advance_m},
                    {"walk_active_s", L.walk_active_s},
                    {"avatar_advance_active_m", L.avatar_advance_active_m},
                    {"avatar_speed_m_s", L.avatar_speed_m_s},
                    {"gait_speed_m_s", L.gait_speed_m_s},
                    {"stairs_climbed", L.stairs_climbed},
                    {"walker_mean_xy_m", L.walker_mean_xy_m},
                    {"swing_h_a_rms_N", L.swing_h_a_rms_N}}},
                  {"frames_rejected", {{"host", s.frames_rejected_host}, {"firmware", s.frames_rejected_fw}}},
                  {"reels_active_at_end", s.reels_active},
                  {"tension_hash", s.tension_hash},
                  {"faults", faults}};
  std::ofstream(out_dir + "/summary.json") << j.dump(2) << "\n";
  std::vector<std::pair<std::string, std::string>> figs;
  const std::string perr = plots(out_dir, *sil, s, cfg.body_mass_kg * 9.80665, figs);
  if (!perr.empty()) std::cerr << "cdli-sil: plots: " << perr << "\n";
  std::ofstream html(out_dir + "/index.html");
  html << "<!doctype html><html><head><meta charset=\"utf-8\"><title>cdli-sil report</title></head><body>\n"
       << "<h1>cdli-sil report</h1>\n<p>simulated " << s.sim_time_s << " s in " << s.wall_time_s << " s; host state "
       << sil->host_state() << "; <a href=\"summary.json\">summary.json</a></p>\n<pre>" << j.dump(2) << "</pre>\n";
  for (const auto& [png, caption] : figs) {
    html << "<h2>" << caption << "</h2><img src=\"" << png << "\" alt=\"" << caption << "\">\n";
  }
  html << "</body></html>\n";
  std::cout << "cdli-sil: " << s.sim_time_s << " s simulated in " << s.wall_time_s << " s (x"
            << (s.wall_time_s > 0.0 ? s.sim_time_s / s.wall_time_s : 0.0) << "), host " << sil->host_state()
            << ", report in " << out_dir << "/index.html\n";
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    // Only the edges throw here (file output, JSON): a clear message, not a crash.
    std::cerr << "cdli-sil: " << e.what() << "\n";
    return 1;
  }
}
