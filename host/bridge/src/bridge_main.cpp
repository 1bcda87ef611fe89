// SPDX-License-Identifier: Apache-2.0
// cdli-bridge: the live system's host at 1 kHz (docs/bridge.md).
//   cdli-bridge [--config FILE] (--udp-base PORT | --buses L0,L1,R0,R1) [--machine NAME]
//               [--domain N] [--token FILE] [--fifo PRIO] [--cpu N] [--no-mlock] [--no-sensors]
//               [--auto-arm] [--run-for-s S] [--no-dds] [--dds-poll-ms N] [--recorder FILE [--recorder-s S]]
#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "cdli/bridge/bridge.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

int usage() {
  std::fprintf(
      stderr,
      "usage: cdli-bridge [--config FILE] (--udp-base PORT | --buses L0,L1,R0,R1) [--machine NAME]\n"
      "                   [--domain N] [--token FILE] [--fifo PRIO] [--cpu N] [--no-mlock] [--no-sensors]\n"
      "                   [--auto-arm] [--run-for-s S] [--no-dds] [--dds-poll-ms N]\n"
      "                   [--recorder FILE [--recorder-s S]] [--reel-rate-hz HZ]\n"
      "  --udp-base PORT  the four buses on udp:239.255.0.1:PORT..PORT+3 (left 0, left 1, right 0, right 1)\n"
      "  --buses ...      four CanPort specs, e.g. socketcan:can0,socketcan:can1,socketcan:can2,socketcan:can3\n"
      "  --auto-arm       arm once the self-test passes and activate once armed (demo, tests); never clears\n"
      "                   a latched reel (the operator's clear faults does)\n"
      "  --dds-poll-ms N  the DDS thread polls every N ms instead of waiting on its waitset (comparison)\n"
      "  --reel-rate-hz HZ  the reels' control rate (default 1000, cdli-reel on Linux; 5000 on the MCU\n"
      "                   boards): the controller's fastest loops are matched to their tension bandwidth\n"
      "  --recorder FILE  keep the last S s (default 10) of cycles (pose, twist, wrench, setpoints, each reel's\n"
      "                   status and age) and write them to FILE as CSV at exit\n");
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  cdli::bridge::BridgeOptions opt;
  opt.config_path = CDLI_DEFAULT_CONFIG;
  double run_for_s = 0.0;
  bool auto_arm = false;
  std::string recorder_path;
  double recorder_s = 10.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "--config" && v) {
      opt.config_path = argv[++i];
    } else if (a == "--udp-base" && v) {
      const long base = std::strtol(argv[++i], nullptr, 10);
      if (base < 1024 || base > 65000) return usage();
      for (int b = 0; b < 4; ++b)
        opt.buses[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(base + b);
    } else if (a == "--buses" && v) {
      std::string s = argv[++i];
      for (std::size_t b = 0; b < 4; ++b) {
        const std::size_t c = s.find(',');
        opt.buses[b] = s.substr(0, c);
        s = c == std::string::npos ? std::string() : s.substr(c + 1);
      }
    } else if (a == "--machine" && v) {
      opt.machine = argv[++i];
    } else if (a == "--domain" && v) {
      opt.domain = static_cast<std::uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--token" && v) {
      opt.token_path = argv[++i];
    } else if (a == "--fifo" && v) {
      opt.rt.fifo_priority = std::atoi(argv[++i]);
    } else if (a == "--cpu" && v) {
      opt.rt.cpu = std::atoi(argv[++i]);
    } else if (a == "--no-mlock") {
      opt.rt.lock_memory = false;
    } else if (a == "--no-sensors") {
      opt.control.require_sensors = false;
    } else if (a == "--auto-arm") {
      auto_arm = true;
    } else if (a == "--run-for-s" && v) {
      run_for_s = std::atof(argv[++i]);
    } else if (a == "--no-dds") {
      opt.dds = false;
    } else if (a == "--recorder" && v) {
      recorder_path = argv[++i];
    } else if (a == "--recorder-s" && v) {
      recorder_s = std::atof(argv[++i]);
      if (!(recorder_s > 0.0 && recorder_s <= 600.0)) return usage();
    } else if (a == "--reel-rate-hz" && v) {
      opt.reel_rate_Hz = std::atof(argv[++i]);
      if (!(opt.reel_rate_Hz >= 100.0 && opt.reel_rate_Hz <= 20000.0)) return usage();
    } else if (a == "--dds-poll-ms" && v) {
      opt.dds_poll_ms = std::atoi(argv[++i]);
      if (opt.dds_poll_ms < 1 || opt.dds_poll_ms > 1000) return usage();
    } else {
      return usage();
    }
  }
  for (const std::string& b : opt.buses) {
    if (b.empty()) return usage();
  }
  if (!recorder_path.empty()) opt.recorder_cycles = static_cast<std::size_t>(recorder_s * 1000.0);
  cdli::bridge::Bridge bridge;
  const std::string err = bridge.open(opt);
  if (!err.empty()) {
    std::fprintf(stderr, "cdli-bridge: %s\n", err.c_str());
    return 1;
  }
  (void)std::signal(SIGINT, on_signal);
  (void)std::signal(SIGTERM, on_signal);
  bridge.start();
  const auto t0 = std::chrono::steady_clock::now();
  bool reported = false;
  cdli::control::HostState last = cdli::control::HostState::kBoot;
  cdli::bridge::LatchedReels last_latched = 0U;
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!reported && bridge.cycles() > 10U) {
      const cdli::rt::RtReport& r = bridge.rt_report();
      std::fprintf(stderr, "cdli-bridge: %s%s%s\n", r.fifo ? "SCHED_FIFO" : "SCHED_OTHER",
                   r.memory_locked ? ", memory locked" : "", r.pinned ? ", pinned" : "");
      if (!r.notes.empty()) std::fprintf(stderr, "%s", r.notes.c_str());
      reported = true;
    }
    const cdli::control::HostState s = bridge.state();
    if (s != last) {
      std::printf("cdli-bridge: %s\n", cdli::control::to_string(s));
      std::fflush(stdout);
      last = s;
      if (auto_arm && s == cdli::control::HostState::kReady) (void)bridge.request(cdli::bridge::RtOp::kArm);
      if (auto_arm && s == cdli::control::HostState::kArmed) (void)bridge.request(cdli::bridge::RtOp::kActivate);
    }
    // What the self-test holds SELF_TEST for (other states have their own hazards and lines).
    const cdli::bridge::LatchedReels l = s == cdli::control::HostState::kSelfTest ? bridge.latched() : 0U;
    if (l != last_latched) {
      if (l != 0U) {
        std::printf(
            "cdli-bridge: self-test: reels latched: %s (READY and arming refused until the operator's clear "
            "faults releases them)\n",
            cdli::bridge::describe_latched(l).c_str());
      } else {
        std::printf("cdli-bridge: no reel latched\n");
      }
      std::fflush(stdout);
      last_latched = l;
    }
    cdli::bridge::HazardEvent e;
    while (bridge.take_hazard(e)) {
      if (e.readmitted_reels != 0U) {
        std::printf("cdli-bridge: %s\n", cdli::bridge::describe_readmission(e).c_str());
      } else {
        std::printf("cdli-bridge: platform %u hazards 0x%04x %s\n", e.platform, e.hazards, e.text.data());
      }
      std::fflush(stdout);
    }
    if (run_for_s > 0.0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= run_for_s) {
      break;
    }
  }
  bridge.stop();
  if (const cdli::bridge::CycleRecorder* rec = bridge.recorder(); rec != nullptr) {
    const std::string werr = rec->write_csv(recorder_path);
    if (werr.empty()) {
      std::printf("cdli-bridge: flight recorder (%zu cycles) written to %s\n", rec->rows(), recorder_path.c_str());
    } else {
      std::fprintf(stderr, "cdli-bridge: %s\n", werr.c_str());
    }
  }
  cdli::rt::CycleSummary st;
  if (bridge.stats(st)) {
    std::printf("cdli-bridge: %llu cycles, %.3f %% outside +-5 %%, compute p50 %.0f us p99.9 %.0f us max %.0f us\n",
                static_cast<unsigned long long>(st.cycles), 100.0 * st.miss_rate(), st.compute_p50_us,
                st.compute_p999_us, st.compute_max_us);
  }
  cdli::rt::LatencySummary age;
  if (bridge.contact_age(age) && age.count > 0U) {
    std::printf(
        "cdli-bridge: contact-set age at the 1 kHz thread (%s): %llu sets, p50 %.0f us p99 %.0f us max %.0f us\n",
        opt.dds_poll_ms > 0 ? "poll" : "waitset", static_cast<unsigned long long>(age.count), age.p50_us, age.p99_us,
        age.max_us);
  }
  return 0;
}
