// SPDX-License-Identifier: Apache-2.0
// cdli-sim: the plant and the walker of the live system, behind the reels' HIL slots and on the
// buses as the F/T and IMU nodes (docs/live.md).
//   cdli-sim (--udp-base PORT | --buses L0,L1,R0,R1) [--hil INSTANCE] [--config FILE] [--scene FILE]
//            [--gait FILE | --gait-speed V [--cadence C] [--mass KG]] [--walk-from-s S]
//            [--fixture hold|active] [--plant-step-us US] [--tick-us US] [--catch-up-per-tick N] [--sync-boards-us US]
//            [--stale-reel-ms MS]
//            [--seed N] [--no-noise]
//            [--cmd FIFO] [--fault SPEC]... [--no-dds] [--domain N] [--machine NAME]
//            [--fifo PRIO] [--cpu N] [--no-mlock] [--run-for-s S] [--status-every-s S]
// Run-time commands, one per line into the FIFO (default /tmp/cdli-sim-INSTANCE.cmd):
//   fault KIND@DELAY_S[,key=value...]   the SIL's fault form, the time counted from now
//   clear | estop | estop-release
// Each command is answered on stdout: "cdli-sim: command ok: ..." or "cdli-sim: command refused: ...".
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "Machine.h"
#include "cdli/dds/node.hpp"
#include "cdli/live/live_sim.hpp"
#include "cdli/rt/periodic.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int /*sig*/) {
  g_stop = 1;
}

int usage(const char* why) {
  if (why != nullptr) std::fprintf(stderr, "cdli-sim: %s\n", why);
  std::fprintf(stderr,
               "usage: cdli-sim (--udp-base PORT | --buses L0,L1,R0,R1) [--hil INSTANCE] [--config FILE]\n"
               "                [--scene FILE] [--gait FILE | --gait-speed V [--cadence C] [--mass KG]]\n"
               "                [--walk-from-s S] [--fixture hold|active] [--plant-step-us US] [--tick-us US] "
               "[--catch-up-per-tick N]\n"
               "                [--sync-boards-us US] [--recorder FILE [--recorder-ms MS]] [--stale-reel-ms MS] "
               "[--seed N] [--no-noise] [--cmd FIFO] [--fault SPEC]...\n"
               "                [--no-dds] [--domain N] [--machine NAME] [--fifo PRIO] [--cpu N] [--no-mlock]\n"
               "                [--run-for-s S] [--status-every-s S]\n"
               "  --fixture hold    the homing fixture never releases (platforms held at home)\n"
               "  --fixture active  released once the bridge reports the platform ACTIVE (default)\n"
               "  --cmd FIFO        run-time commands: 'fault KIND@DELAY_S[,k=v...]', 'clear', 'estop',\n"
               "                    'estop-release' (default /tmp/cdli-sim-INSTANCE.cmd)\n"
               "  --sync-boards-us  every US of plant time the HIL sample triggers the reels' control period\n"
               "                    (synchronous boards, hil_slot.hpp; 0: they run on their own clocks)\n"
               "  --recorder FILE   at exit, the last MS (10000) of plant as CSV, a row per simulated ms\n");
  return 2;
}

bool parse_double(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0' && std::isfinite(out);
}

const char* state_name(std::uint8_t s) {
  static const char* const kNames[] = {"BOOT", "SELF_TEST", "READY", "ARMED", "ACTIVE", "SAFE_STOP", "ESTOP"};
  return s < 7U ? kNames[s] : "?";
}

}  // namespace

int main(int argc, char** argv) {
  cdli::live::LiveSimConfig cfg;
  std::string cmd_path;
  std::string recorder_path;
  std::vector<std::string> start_faults;
  bool dds_on = true;
  cdli::dds::NodeOptions nopt;
  cdli::rt::RtRequest rtreq;
  rtreq.fifo_priority = 70;  // below the bridge (80), above the reels (50): the plant feeds both
  double run_for_s = 0.0;
  double status_every_s = 1.0;
  std::uint64_t catch_up_per_tick = 1U;  // --catch-up-per-tick: extra ticks per wake-up after an overrun
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    auto need = [&](double& out) {
      if (!has || !parse_double(argv[++i], out)) return false;
      return true;
    };
    double d = 0.0;
    if (a == "--udp-base" && has) {
      const long base = std::strtol(argv[++i], nullptr, 10);
      if (base < 1024 || base > 65000) return usage("--udp-base must be 1024..65000");
      for (int b = 0; b < 4; ++b)
        cfg.buses[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(base + b);
    } else if (a == "--buses" && has) {
      std::string s = argv[++i];
      for (std::size_t b = 0; b < 4; ++b) {
        const std::size_t c = s.find(',');
        cfg.buses[b] = s.substr(0, c);
        s = c == std::string::npos ? std::string() : s.substr(c + 1);
      }
    } else if (a == "--hil" && has) {
      cfg.hil_instance = argv[++i];
    } else if (a == "--config" && has) {
      cfg.machine_file = argv[++i];
    } else if (a == "--scene" && has) {
      cfg.scene_file = argv[++i];
    } else if (a == "--gait" && has) {
      cfg.gait = cdli::sil::GaitKind::kFile;
      cfg.gait_file = argv[++i];
    } else if (a == "--gait-speed") {
      if (!need(cfg.gait_speed_m_s)) return usage("--gait-speed needs a number (m/s)");
      cfg.gait = cdli::sil::GaitKind::kParametric;
    } else if (a == "--cadence") {
      if (!need(cfg.gait_cadence_steps_min)) return usage("--cadence needs a number (steps/min)");
    } else if (a == "--mass") {
      if (!need(cfg.body_mass_kg)) return usage("--mass needs a number (kg)");
    } else if (a == "--walk-from-s") {
      if (!need(cfg.walk_from_s)) return usage("--walk-from-s needs a number (s)");
    } else if (a == "--fixture" && has) {
      const std::string m = argv[++i];
      if (m == "hold") {
        cfg.fixture = cdli::live::FixtureMode::kHold;
      } else if (m == "active") {
        cfg.fixture = cdli::live::FixtureMode::kReleaseOnActive;
      } else {
        return usage("--fixture must be hold or active");
      }
    } else if (a == "--plant-step-us") {
      if (!need(d)) return usage("--plant-step-us needs a number");
      cfg.plant_step_s = d * 1e-6;
    } else if (a == "--catch-up-per-tick") {
      if (!need(d) || d < 1.0 || d > 20.0) return usage("--catch-up-per-tick needs a count of 1..20");
      catch_up_per_tick = static_cast<std::uint64_t>(std::lround(d));
    } else if (a == "--tick-us") {
      if (!need(d)) return usage("--tick-us needs a number");
      cfg.tick_us = std::lround(d);
    } else if (a == "--sync-boards-us") {
      if (!need(d)) return usage("--sync-boards-us needs a number (us, 0: off)");
      cfg.sync_period_us = std::lround(d);
    } else if (a == "--stale-reel-ms") {
      if (!need(cfg.stale_reel_ms)) return usage("--stale-reel-ms needs a number");
    } else if (a == "--seed" && has) {
      cfg.seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--no-noise") {
      cfg.sensor_noise = false;
    } else if (a == "--cmd" && has) {
      cmd_path = argv[++i];
    } else if (a == "--recorder" && has) {
      recorder_path = argv[++i];
      if (cfg.recorder_ms == 0) cfg.recorder_ms = 10000;
    } else if (a == "--recorder-ms") {
      if (!need(d)) return usage("--recorder-ms needs a number (ms of plant kept)");
      cfg.recorder_ms = static_cast<int>(std::lround(d));
    } else if (a == "--fault" && has) {
      start_faults.emplace_back(argv[++i]);
    } else if (a == "--no-dds") {
      dds_on = false;
    } else if (a == "--domain" && has) {
      nopt.domain = static_cast<dds_domainid_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--machine" && has) {
      nopt.machine = argv[++i];
    } else if (a == "--fifo" && has) {
      rtreq.fifo_priority = std::atoi(argv[++i]);
    } else if (a == "--cpu" && has) {
      rtreq.cpu = std::atoi(argv[++i]);
    } else if (a == "--no-mlock") {
      rtreq.lock_memory = false;
    } else if (a == "--run-for-s") {
      if (!need(run_for_s)) return usage("--run-for-s needs a number");
    } else if (a == "--status-every-s") {
      if (!need(status_every_s)) return usage("--status-every-s needs a number");
    } else {
      return usage(("unknown or incomplete option '" + a + "'").c_str());
    }
  }
  if (cmd_path.empty()) cmd_path = "/tmp/cdli-sim-" + cfg.hil_instance + ".cmd";
  std::vector<cdli::live::SimCommand> initial;
  for (const std::string& f : start_faults) {
    cdli::live::SimCommand c;
    const std::string err = cdli::live::parse_command("fault " + f, c);
    if (!err.empty()) {
      std::string msg = "--fault ";
      msg += f;
      msg += ": ";
      msg += err;
      return usage(msg.c_str());
    }
    initial.push_back(c);
  }
  if (!cfg.gait_file.empty() && cfg.scene_file.empty()) {
    std::fprintf(stderr, "cdli-sim: walking without --scene: flat ground at the home height\n");
  }

  std::string error;
  auto sim = cdli::live::LiveSim::create(cfg, error);
  if (!sim) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  for (const auto& c : initial) (void)sim->submit(c);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  (void)sigaction(SIGINT, &sa, nullptr);
  (void)sigaction(SIGTERM, &sa, nullptr);
  (void)std::signal(SIGPIPE, SIG_IGN);

  std::atomic<bool> stop{false};
  const std::int64_t tick_ns = static_cast<std::int64_t>(cfg.tick_us) * 1000;
  // After an overrun: at most 4 ms of plant owed, paid back catch_up_per_tick ticks per wake-up
  // (live_sim.hpp, CatchUp).
  cdli::live::CatchUp catch_up;
  catch_up.max_owed = static_cast<std::uint64_t>(4000L / std::max(1L, cfg.tick_us));
  catch_up.per_tick = catch_up_per_tick;
  cdli::rt::CycleStats stats(tick_ns, 0.05, 500U);
  std::atomic<bool> rt_reported{false};
  cdli::rt::RtReport rt_report;

  // The real-time thread: tick_us ticks on absolute deadlines; after an overrun the plant pays the
  // missed ticks back a few per wake-up, so that simulated time keeps up with the wall clock.
  std::thread rt_thread([&] {
    rt_report = cdli::rt::setup_current_thread(rtreq);
    rt_reported.store(true);
    cdli::rt::PeriodicTimer timer(tick_ns);
    timer.start(cdli::rt::mono_ns());
    while (!stop.load(std::memory_order_relaxed)) {
      const std::int64_t wake = timer.wait();
      const std::uint64_t sk = timer.skipped();
      sim->tick(wake, catch_up.take(sk));
      stats.record(wake, cdli::rt::mono_ns(), sk);
    }
  });

  // The DDS side (soft): the bridge's PlatformState gives the host state (fixture release, walk
  // start) and the avatar transform (the walker's world).
  std::thread dds_thread;
  if (dds_on) {
    dds_thread = std::thread([&] {
      cdli::dds::Node node;
      const std::string e = node.open(nopt);
      if (!e.empty()) {
        std::fprintf(stderr, "cdli-sim: DDS: %s (no host view: the fixture holds, the walker waits)\n", e.c_str());
        return;
      }
      cdli::live::HostView view;
      std::array<cdli_msg_PlatformState, 8> ps{};
      while (!stop.load(std::memory_order_relaxed)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        const int n = node.take(cdli::dds::Topic::kPlatformState, ps.data(), sizeof(cdli_msg_PlatformState), 8);
        for (int i = 0; i < n; ++i) {
          const cdli_msg_PlatformState& s = ps[static_cast<std::size_t>(i)];
          if (s.platform > 1U) continue;
          view.host_state[s.platform] = s.host_state;
          if (s.platform == 0U) {
            for (std::size_t j = 0; j < 12; ++j) view.world_from_lab[j] = s.world_from_lab[j];
          }
          view.fresh = true;
        }
        if (n > 0) sim->set_host_view(view);
      }
    });
  }

  // The command FIFO (soft): opened read-write so that it never reads end-of-file between writers.
  (void)::unlink(cmd_path.c_str());
  if (::mkfifo(cmd_path.c_str(), 0600) != 0) {
    std::fprintf(stderr, "cdli-sim: cannot create the command FIFO %s: %s (no run-time commands)\n", cmd_path.c_str(),
                 std::strerror(errno));
  }
  std::thread cmd_thread([&] {
    const int fd = ::open(cmd_path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return;
    std::string buf;
    while (!stop.load(std::memory_order_relaxed)) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char chunk[512];
      const ssize_t n = ::read(fd, chunk, sizeof(chunk));
      if (n <= 0) continue;
      buf.append(chunk, static_cast<std::size_t>(n));
      if (buf.size() > 4096U) buf.clear();  // a line that long is not a command
      std::size_t nl = 0;
      while ((nl = buf.find('\n')) != std::string::npos) {
        const std::string line = buf.substr(0, nl);
        buf.erase(0, nl + 1U);
        if (line.empty()) continue;
        cdli::live::SimCommand c;
        const std::string err = cdli::live::parse_command(line, c);
        if (!err.empty()) {
          std::printf("cdli-sim: command refused: %s\n", err.c_str());
        } else if (!sim->submit(c)) {
          std::printf("cdli-sim: command refused: the queue is full: %s\n", line.c_str());
        } else {
          std::printf("cdli-sim: command ok: %s (t=%.6f s)\n", line.c_str(),
                      static_cast<double>(cdli::rt::mono_ns()) * 1e-9);
        }
        std::fflush(stdout);
      }
    }
    (void)::close(fd);
  });

  std::printf("cdli-sim: HIL %s, commands %s, plant step %.0f us (%.0f Hz) in ticks of %ld us, fixture %s\n",
              sim->shm_name().c_str(), cmd_path.c_str(), cfg.plant_step_s * 1e6, 1.0 / cfg.plant_step_s, cfg.tick_us,
              cfg.fixture == cdli::live::FixtureMode::kHold ? "hold" : "released when ACTIVE");
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  auto next_status = t0;
  bool rt_printed = false;
  // The events of the run (host state per platform, the walk's start), at the 20 ms of this loop.
  std::array<std::uint8_t, 2> seen_state{0xFFU, 0xFFU};
  bool seen_walking = false;
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = std::chrono::steady_clock::now();
    if (!rt_printed && rt_reported.load()) {
      std::fprintf(stderr, "cdli-sim: %s%s%s\n%s", rt_report.fifo ? "SCHED_FIFO" : "SCHED_OTHER",
                   rt_report.memory_locked ? ", memory locked" : "", rt_report.pinned ? ", pinned" : "",
                   rt_report.notes.c_str());
      rt_printed = true;
    }
    cdli::live::SimStatus ev;
    if (sim->status(ev)) {
      for (std::size_t k = 0; k < 2; ++k) {
        if (ev.host_state[k] != seen_state[k]) {
          seen_state[k] = ev.host_state[k];
          std::printf("cdli-sim: t %.3f s: platform %zu host %s\n", ev.sim_time_s, k, state_name(ev.host_state[k]));
        }
      }
      if (ev.walking && !seen_walking) {
        seen_walking = true;
        std::printf("cdli-sim: t %.3f s: the walker starts\n", ev.sim_time_s);
      }
      std::fflush(stdout);
    }
    if (status_every_s > 0.0 && now >= next_status) {
      next_status = now + std::chrono::milliseconds(static_cast<long>(status_every_s * 1000.0));
      cdli::live::SimStatus st;
      cdli::rt::CycleSummary cs;
      if (sim->status(st) && stats.published(cs)) {
        float tmin = 1e9F;
        float tmax = -1e9F;
        for (const auto& pl : st.tension_N) {
          for (const float t : pl) {
            tmin = std::min(tmin, t);
            tmax = std::max(tmax, t);
          }
        }
        std::printf(
            "cdli-sim: t %.1f s, host %s/%s, fixture %s/%s, %s, tensions %.0f..%.0f N, dead reels 0x%04x, faults %u, "
            "tick p50 %.0f us p99.9 %.0f us, %.2f %% outside +-5 %%, catch-up %llu ticks\n",
            st.sim_time_s, state_name(st.host_state[0]), state_name(st.host_state[1]), st.fixture_on[0] ? "on" : "off",
            st.fixture_on[1] ? "on" : "off", st.walking ? "walking" : "standing", static_cast<double>(tmin),
            static_cast<double>(tmax), st.dead_reels, st.active_faults, cs.compute_p50_us, cs.compute_p999_us,
            100.0 * cs.miss_rate(), static_cast<unsigned long long>(st.lag_ticks));
        std::fflush(stdout);
      }
    }
    if (run_for_s > 0.0 && std::chrono::duration<double>(now - t0).count() >= run_for_s) break;
  }
  stop.store(true);
  rt_thread.join();
  if (dds_thread.joinable()) dds_thread.join();
  cmd_thread.join();
  (void)::unlink(cmd_path.c_str());
  if (!recorder_path.empty()) {
    const std::string e = sim->write_recorder(recorder_path);
    std::fprintf(stderr, "cdli-sim: %s\n",
                 e.empty() ? ("flight recorder written to " + recorder_path).c_str() : e.c_str());
  }
  const cdli::rt::CycleSummary s = stats.summary();
  cdli::live::SimStatus st;
  (void)sim->status(st);
  std::printf(
      "cdli-sim: %llu ticks of %ld us (%.1f s simulated), plant %.0f Hz, tick compute p50 %.0f us p99 %.0f us p99.9 "
      "%.0f us max %.0f us, %.3f %% outside +-5 %%, %llu deadlines skipped, %llu catch-up ticks (%llu more "
      "dropped: simulated time slipped), synchronous boards: %llu ticks, %llu unanswered in time\n",
      static_cast<unsigned long long>(s.cycles), cfg.tick_us, st.sim_time_s, 1.0 / cfg.plant_step_s, s.compute_p50_us,
      s.compute_p99_us, s.compute_p999_us, s.compute_max_us, 100.0 * s.miss_rate(),
      static_cast<unsigned long long>(s.skipped), static_cast<unsigned long long>(st.lag_ticks),
      static_cast<unsigned long long>(catch_up.dropped), static_cast<unsigned long long>(st.sync_ticks),
      static_cast<unsigned long long>(st.sync_timeouts));
  return 0;
}
