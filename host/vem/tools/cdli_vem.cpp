// SPDX-License-Identifier: Apache-2.0
// cdli-vem: the VEM stand-in as a process of the live system (docs/live.md). It follows the
// platforms (the bridge's PlatformState: the pose estimate once ACTIVE, the home pose before,
// and the avatar transform), collides both feet with the scene (cdli::vem::Vem: ODE, point
// selection within 512 bytes, deadband, a heartbeat at least every 10 ms) and publishes the
// contact sets on the haptics' topics (haptics::ContactDds) at the VEM rate (200 Hz default).
//   cdli-vem [--scene FILE] [--config FILE] [--rate-hz HZ] [--domain N] [--machine NAME]
//            [--run-for-s S] [--status-every-s S]
#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "Machine.h"
#include "cdli/dds/node.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/rt/periodic.hpp"
#include "cdli/vem/pose_source.hpp"
#include "cdli/vem/vem.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int /*sig*/) {
  g_stop = 1;
}

int usage(const char* why) {
  if (why != nullptr) std::fprintf(stderr, "cdli-vem: %s\n", why);
  std::fprintf(stderr,
               "usage: cdli-vem [--scene FILE] [--config FILE] [--rate-hz HZ] [--domain N] [--machine NAME]\n"
               "                [--run-for-s S] [--status-every-s S]\n"
               "  --scene FILE   the scene YAML (default %s/demo.yaml)\n"
               "  --rate-hz HZ   collision queries per second, >= 100 (default 200)\n",
               CDLI_SCENE_DIR);
  return 2;
}

bool number(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(out);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path = std::string(CDLI_SCENE_DIR) + "/demo.yaml";
  std::string machine_path = cdli::mech::default_config_path();
  cdli::dds::NodeOptions nopt;
  double rate_hz = 200.0;
  double run_for_s = 0.0;
  double status_every_s = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--scene" && has) {
      scene_path = argv[++i];
    } else if (a == "--config" && has) {
      machine_path = argv[++i];
    } else if (a == "--rate-hz" && has) {
      if (!number(argv[++i], rate_hz) || rate_hz < 100.0 || rate_hz > 2000.0)
        return usage("--rate-hz must be a number in [100, 2000]");
    } else if (a == "--domain" && has) {
      nopt.domain = static_cast<dds_domainid_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--machine" && has) {
      nopt.machine = argv[++i];
    } else if (a == "--run-for-s" && has) {
      if (!number(argv[++i], run_for_s)) return usage("--run-for-s needs a number");
    } else if (a == "--status-every-s" && has) {
      if (!number(argv[++i], status_every_s)) return usage("--status-every-s needs a number");
    } else {
      return usage(("unknown or incomplete option '" + a + "'").c_str());
    }
  }
  std::string error;
  cdli::mech::Machine machine;
  error = cdli::mech::load_machine_file(machine_path, machine);
  if (!error.empty()) {
    std::fprintf(stderr, "cdli-vem: %s\n", error.c_str());
    return 1;
  }
  const auto scene = cdli::vem::load_scene(scene_path, error);
  if (!scene) {
    std::fprintf(stderr, "cdli-vem: %s\n", error.c_str());
    return 1;
  }
  cdli::vem::VemConfig vc;
  vc.rate_hz = rate_hz;
  for (std::size_t k = 0; k < 2; ++k) {
    vc.foot[k] = cdli::vem::FootBox{machine.platform[k].foot_PF.lo, machine.platform[k].foot_PF.hi};
  }
  cdli::vem::Vem vem(*scene, vc);
  // The lab height of the virtual ground, as the lockstep SIL and cdli-sim place it: the left
  // foot's sole at home stands on the scene's ground under it.
  Eigen::Isometry3d scene_from_world = Eigen::Isometry3d::Identity();
  {
    const auto& home = machine.platform[0].home;
    cdli::vem::GroundHit hit;
    const double gz = vem.ground(home.p.x(), home.p.y(), hit) ? hit.z_m : 0.0;
    scene_from_world.translation() = cdli::vem::Vec3(0.0, 0.0, gz - home.p.z());
  }

  cdli::haptics::ContactDds contacts;
  if (!contacts.open(nopt.domain, true, false, error, nopt.machine)) {
    std::fprintf(stderr, "cdli-vem: contact topics: %s\n", error.c_str());
    return 1;
  }
  cdli::dds::Node node;
  error = node.open(nopt);
  if (!error.empty()) {
    std::fprintf(stderr, "cdli-vem: DDS: %s\n", error.c_str());
    return 1;
  }
  (void)node.reader(cdli::dds::Topic::kPlatformState);
  {
    cdli::vem::MaterialWire mw;
    cdli_haptics_msg_MaterialTable t{};
    cdli::vem::to_wire(vem.materials(), mw, t);
    if (!contacts.write(t)) std::fprintf(stderr, "cdli-vem: the material table was not written\n");
  }

  // Soft real time, but the host's VEM watchdog fires after 30 ms without a set: on a loaded
  // machine a SCHED_OTHER process is descheduled that long (seen), so SCHED_FIFO when permitted.
  cdli::rt::RtRequest rq;
  rq.fifo_priority = 40;
  rq.lock_memory = false;
  const cdli::rt::RtReport rr = cdli::rt::setup_current_thread(rq);
  std::fprintf(stderr, "cdli-vem: %s\n%s", rr.fifo ? "SCHED_FIFO" : "SCHED_OTHER", rr.notes.c_str());
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  (void)sigaction(SIGINT, &sa, nullptr);
  (void)sigaction(SIGTERM, &sa, nullptr);

  std::array<Eigen::Isometry3d, 2> home;
  for (std::size_t k = 0; k < 2; ++k) {
    home[k] = Eigen::Isometry3d::Identity();
    home[k].linear() = machine.platform[k].home.Q;
    home[k].translation() = machine.platform[k].home.p;
  }
  cdli::vem::PoseSource poses(home);
  std::uint64_t bad_poses = 0U;
  Eigen::Isometry3d world_from_lab = Eigen::Isometry3d::Identity();
  std::array<std::uint8_t, 2> host_state{};
  std::array<cdli_msg_PlatformState, 8> ps{};
  cdli::haptics::WireStorage ws;
  std::uint64_t written = 0U;
  std::uint64_t write_fail = 0U;
  std::uint64_t states = 0U;
  std::uint64_t last_written = 0U;

  cdli::rt::PeriodicTimer timer(vem.period_ns());
  const std::int64_t t0 = cdli::rt::mono_ns();
  timer.start(t0);
  std::int64_t next_status = t0;
  std::printf("cdli-vem: scene %s (%zu objects), %.0f Hz, heartbeat %.0f ms, %d points per set max\n",
              scene_path.c_str(), scene->objects.size(), rate_hz, static_cast<double>(vc.heartbeat_ns) * 1e-6,
              vem.max_points());
  std::fflush(stdout);
  while (g_stop == 0) {
    const std::int64_t now = timer.wait();
    const int n = node.take(cdli::dds::Topic::kPlatformState, ps.data(), sizeof(cdli_msg_PlatformState), 8);
    for (int i = 0; i < n; ++i) {
      const cdli_msg_PlatformState& s = ps[static_cast<std::size_t>(i)];
      if (s.platform > 1U) continue;
      ++states;
      host_state[s.platform] = s.host_state;
      const Eigen::Quaterniond q(s.q_wxyz[0], s.q_wxyz[1], s.q_wxyz[2], s.q_wxyz[3]);
      if (!poses.update(s.platform, s.host_state, cdli::vem::Vec3(s.p_m.x, s.p_m.y, s.p_m.z), q)) ++bad_poses;
      if (s.platform == 0U) {
        Eigen::Isometry3d W = Eigen::Isometry3d::Identity();
        bool finite = true;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) W.linear()(r, c) = s.world_from_lab[static_cast<std::size_t>(3 * r + c)];
          W.translation()(r) = s.world_from_lab[static_cast<std::size_t>(9 + r)];
        }
        finite = W.matrix().allFinite();
        if (finite) world_from_lab = W;
      }
    }
    const cdli::vem::VemOutput& o = vem.step(now, poses.lab_from_PF(), world_from_lab * scene_from_world);
    for (std::size_t f = 0; f < 2; ++f) {
      if (!o.send[f]) continue;
      cdli_haptics_msg_ContactSet w{};
      cdli::haptics::to_wire(o.set[f], ws, w);
      if (contacts.write(w)) {
        ++written;
      } else {
        ++write_fail;
      }
    }
    if (status_every_s > 0.0 && now >= next_status) {
      const double dt = status_every_s;
      next_status = now + static_cast<std::int64_t>(status_every_s * 1e9);
      const cdli::vem::VemStats& st = vem.stats();
      std::printf(
          "cdli-vem: %.0f samples/s, full %llu/%llu heartbeats %llu/%llu quiet %llu/%llu, %d/%d points, host %u/%u, "
          "%llu states (%llu poses refused), %llu write failures\n",
          static_cast<double>(written - last_written) / dt, static_cast<unsigned long long>(st.full[0]),
          static_cast<unsigned long long>(st.full[1]), static_cast<unsigned long long>(st.heartbeats[0]),
          static_cast<unsigned long long>(st.heartbeats[1]), static_cast<unsigned long long>(st.quiet[0]),
          static_cast<unsigned long long>(st.quiet[1]), o.current[0].count, o.current[1].count, host_state[0],
          host_state[1], static_cast<unsigned long long>(states), static_cast<unsigned long long>(bad_poses),
          static_cast<unsigned long long>(write_fail));
      std::fflush(stdout);
      last_written = written;
    }
    if (run_for_s > 0.0 && static_cast<double>(now - t0) * 1e-9 >= run_for_s) break;
  }
  std::printf("cdli-vem: %llu contact sets written, %llu write failures\n", static_cast<unsigned long long>(written),
              static_cast<unsigned long long>(write_fail));
  return 0;
}
