// SPDX-License-Identifier: Apache-2.0
// cdli-launch: starts the live system in order, watches it, tears it down (docs/live.md).
//   cdli-launch [--run-dir DIR] [--udp-base PORT] [--hil INSTANCE] [--duration-s S] [--grace-s S]
//               [--scene FILE] [--gait FILE | --gait-speed V] [--fixture hold|active] [--no-vem]
//               [--domain N] [--reel-watchdog-ms MS] [--no-sim]
// --no-sim: the reels run their built-in single-reel plants (far ends fixed: the platforms are
// held where they are) and the bridge runs without F/T and IMU (--no-sensors).
//               [--no-auto-arm | --arm-only] [--no-restart] [--dashboard PATH | --no-dashboard]
//               [--dashboard-port N] [--status-every-s S]
//               [--sim-arg ARG]... [--bridge-arg ARG]...
// Order: the reels' parameter files (provisioned for this machine), cdli-sim (ready: its HIL
// region exists), 16 cdli-reel on the HIL slots (ready: each has booted), cdli-vem (ready: its
// scene is loaded), cdli-bridge --auto-arm, cdli-dashboard when it exists. Every child runs in
// one process group of its own (not the launcher's: a Ctrl-C reaches the launcher only, which
// then stops them in order) with PR_SET_PDEATHSIG, so a killed launcher leaves nothing behind.
// A child that dies is reported and the rest keep running: the safety chain must handle that
// death. A reel that exits 75 (its emulated IWDG fired: the board resets) is restarted, as a
// board reboots, unless --no-restart.
// Teardown (Ctrl-C, SIGTERM, or --duration-s): the bridge (and dashboard) first; the reels then
// go to their safe state on their own setpoint watchdog; after --grace-s the VEM, the reels and
// the sim get SIGTERM; whatever is left after 2 s gets SIGKILL. A second Ctrl-C kills at once.
#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "Machine.h"
#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"
#include "cdli/live/provision.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "reel/board_facts.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int /*sig*/) {
  g_stop = g_stop + 1;
}

using Clock = std::chrono::steady_clock;

struct Child {
  std::string name;
  std::vector<std::string> args;
  std::string log;
  pid_t pid{0};
  bool alive{false};
  int restarts{0};
  std::string death;  // how it ended, once it did
  bool essential_stop_first{false};
};

pid_t g_pgid = 0;

int usage(const char* why) {
  if (why != nullptr) std::fprintf(stderr, "cdli-launch: %s\n", why);
  std::fprintf(stderr,
               "usage: cdli-launch [--run-dir DIR] [--udp-base PORT] [--hil INSTANCE] [--duration-s S] [--grace-s S]\n"
               "                   [--scene FILE] [--gait FILE | --gait-speed V] [--fixture hold|active] [--no-vem]\n"
               "                   [--no-auto-arm | --arm-only] [--auto-clear | --no-auto-clear] [--no-restart]\n"
               "                   [--sync-boards] [--reel-period-us US]\n"
               "                   [--dashboard PATH | --no-dashboard]\n"
               "                   [--dashboard-port N] [--status-every-s S]\n"
               "                   [--sim-arg ARG]... [--bridge-arg ARG]...\n");
  return 2;
}

bool number(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0';
}

std::string describe(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) +
           ")";
  }
  return "stopped";
}

bool start(Child& c) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    // The child: the launcher's group of children, death with the launcher, output to its log.
    (void)setpgid(0, g_pgid);
    (void)prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);  // the launcher died before the prctl
    struct sigaction sa {};
    sa.sa_handler = SIG_DFL;
    (void)sigaction(SIGINT, &sa, nullptr);
    (void)sigaction(SIGTERM, &sa, nullptr);
    const int fd = ::open(c.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd >= 0) {
      (void)dup2(fd, 1);
      (void)dup2(fd, 2);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) (void)dup2(devnull, 0);
    std::vector<char*> argv;
    for (std::string& a : c.args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    std::fprintf(stderr, "cdli-launch: cannot run %s: %s\n", argv[0], std::strerror(errno));
    _exit(127);
  }
  if (g_pgid == 0) g_pgid = pid;
  (void)setpgid(pid, g_pgid);  // both sides set it: whichever runs first
  c.pid = pid;
  c.alive = true;
  c.death.clear();
  return true;
}

bool file_has(const std::string& path, const std::string& text) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    if (line.find(text) != std::string::npos) return true;
  }
  return false;
}

// New lines of a log since the last call.
struct LogTail {
  std::string path;
  std::streamoff off{0};
  std::string partial;
  template <typename F>
  void each(F f) {
    std::ifstream in(path);
    if (!in) return;
    in.seekg(off);
    std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    off += static_cast<std::streamoff>(chunk.size());
    partial += chunk;
    std::size_t nl = 0;
    while ((nl = partial.find('\n')) != std::string::npos) {
      f(partial.substr(0, nl));
      partial.erase(0, nl + 1U);
    }
  }
};

void write_pids(const std::string& dir, const std::vector<Child>& cs) {
  const std::string tmp = dir + "/pids.tmp";
  {
    std::ofstream o(tmp);
    o << "group " << g_pgid << "\n";
    for (const Child& c : cs) {
      if (c.pid > 0) o << c.name << " " << c.pid << (c.alive ? "" : " dead") << "\n";
    }
  }
  (void)std::rename(tmp.c_str(), (dir + "/pids").c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::string run_dir;
  int udp_base = 41000 + static_cast<int>(getpid() % 4000) * 4;
  std::string hil = "launch" + std::to_string(getpid());
  double duration_s = 0.0;
  double grace_s = 0.5;
  double status_every_s = 1.0;
  std::string scene = std::string(CDLI_SCENE_DIR) + "/demo.yaml";
  std::vector<std::string> sim_extra;
  std::vector<std::string> bridge_extra;
  std::string fixture = "active";
  bool vem_on = true;
  bool auto_arm = true;
  bool restart = true;
  bool sync_boards = false;  // --sync-boards: the reels run on the simulator's tick (hil_slot.hpp)
  // --reel-period-us: every cdli-reel's control period, its gains and the bridge's matched loops.
  std::uint32_t reel_period_us = cdli::board::linux_board::kFacts.control_period_us;
  bool arm_only = false;
  // With --auto-arm or --arm-only (or --auto-clear) the launcher is the operator: reels the
  // bridge's self-test finds latched at start are cleared by it through the operator's ClearFaults
  // command (signed, over DDS), reported; --no-auto-clear leaves the bridge in SELF_TEST naming them.
  int auto_clear_opt = -1;  // -1: with the arming modes, 0 never, 1 always
  bool sim_on = true;
  bool factory_params = false;
  // A DDS domain of its own (the contact topics have no partition): two launches, or a launch
  // and a test bridge, on one machine never see each other's contacts or commands.
  int domain = 1 + static_cast<int>(getpid() % 200);
  std::string reel_watchdog_ms = "100";
  std::string dashboard = CDLI_DASHBOARD_BIN;
  std::string dashboard_port = "8080";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    double d = 0.0;
    if (a == "--run-dir" && has) {
      run_dir = argv[++i];
    } else if (a == "--udp-base" && has) {
      udp_base = std::atoi(argv[++i]);
      if (udp_base < 1024 || udp_base > 65000) return usage("--udp-base must be 1024..65000");
    } else if (a == "--hil" && has) {
      hil = argv[++i];
    } else if (a == "--duration-s" && has && number(argv[i + 1], d)) {
      duration_s = d;
      ++i;
    } else if (a == "--grace-s" && has && number(argv[i + 1], d)) {
      grace_s = d;
      ++i;
    } else if (a == "--status-every-s" && has && number(argv[i + 1], d)) {
      status_every_s = d;
      ++i;
    } else if (a == "--scene" && has) {
      scene = argv[++i];
    } else if (a == "--gait" && has) {
      sim_extra.insert(sim_extra.end(), {"--gait", argv[++i]});
    } else if (a == "--gait-speed" && has) {
      sim_extra.insert(sim_extra.end(), {"--gait-speed", argv[++i]});
    } else if (a == "--fixture" && has) {
      fixture = argv[++i];
      if (fixture != "hold" && fixture != "active") return usage("--fixture must be hold or active");
    } else if (a == "--no-vem") {
      vem_on = false;
    } else if (a == "--no-auto-arm") {
      auto_arm = false;
    } else if (a == "--domain" && has) {
      domain = std::atoi(argv[++i]);
      if (domain < 0 || domain > 230) return usage("--domain must be 0..230");
    } else if (a == "--reel-watchdog-ms" && has) {
      reel_watchdog_ms = argv[++i];
    } else if (a == "--factory-params") {
      factory_params = true;
    } else if (a == "--no-sim") {
      sim_on = false;
    } else if (a == "--arm-only") {
      arm_only = true;
      auto_arm = false;
    } else if (a == "--no-auto-clear") {
      auto_clear_opt = 0;
    } else if (a == "--auto-clear") {
      auto_clear_opt = 1;
    } else if (a == "--no-restart") {
      restart = false;
    } else if (a == "--sync-boards") {
      sync_boards = true;
    } else if (a == "--reel-period-us" && has) {
      double us = 0.0;
      if (!number(argv[++i], us) || us < cdli::board::linux_board::kMinControlPeriodUs ||
          us > cdli::board::linux_board::kMaxControlPeriodUs || 1000000.0 / us != std::floor(1000000.0 / us)) {
        return usage("--reel-period-us must be 200..10000 us and divide a second");
      }
      reel_period_us = static_cast<std::uint32_t>(us);
    } else if (a == "--dashboard" && has) {
      dashboard = argv[++i];
    } else if (a == "--no-dashboard") {
      dashboard.clear();
    } else if (a == "--dashboard-port" && has) {
      dashboard_port = argv[++i];
    } else if (a == "--sim-arg" && has) {
      sim_extra.emplace_back(argv[++i]);
    } else if (a == "--bridge-arg" && has) {
      bridge_extra.emplace_back(argv[++i]);
    } else {
      return usage(("unknown or incomplete option '" + a + "'").c_str());
    }
  }
  if (run_dir.empty()) run_dir = "/tmp/cdli-live-" + std::to_string(getpid());
  (void)mkdir(run_dir.c_str(), 0755);
  // Every process on the repo's loopback-only DDS configuration unless the user chose another.
  (void)setenv("CYCLONEDDS_URI", CDLI_DDS_CONFIG, 0);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  (void)sigaction(SIGINT, &sa, nullptr);
  (void)sigaction(SIGTERM, &sa, nullptr);
  (void)std::signal(SIGPIPE, SIG_IGN);

  cdli::mech::Machine machine;
  const std::string merr = cdli::mech::load_machine_file(cdli::mech::default_config_path(), machine);
  if (!merr.empty()) {
    std::fprintf(stderr, "cdli-launch: %s\n", merr.c_str());
    return 1;
  }
  std::array<std::string, 4> bus;
  for (int b = 0; b < 4; ++b) bus[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(udp_base + b);

  std::vector<Child> kids;
  Child sim;
  sim.name = "cdli-sim";
  sim.args = {CDLI_SIM_BIN, "--udp-base", std::to_string(udp_base), "--hil", hil, "--fixture", fixture, "--cmd",
              run_dir + "/sim.cmd", "--scene", scene, "--domain", std::to_string(domain),
              // The last 10 s of plant, one row per ms: what a failure needs to be read afterwards.
              "--recorder", run_dir + "/sim-recorder.csv"};
  if (sync_boards) {
    // The reels' control period starts on the plant's sample, as an MCU's tick does with its ADC
    // (hil_slot.hpp). Not the default: on this 2-core machine the plant then waits for 16 processes
    // each millisecond and falls behind the wall clock (docs/live.md).
    sim.args.emplace_back("--sync-boards-us");
    sim.args.push_back(std::to_string(reel_period_us));
  }
  sim.args.insert(sim.args.end(), sim_extra.begin(), sim_extra.end());
  sim.log = run_dir + "/sim.log";
  if (sim_on) kids.push_back(sim);
  for (int p = 0; p < 2; ++p) {
    for (int n = 0; n < 8; ++n) {
      Child r;
      r.name = "cdli-reel-" + std::to_string(p) + "-" + std::to_string(n);
      const std::string params = run_dir + "/reel-" + std::to_string(p) + "-" + std::to_string(n) + ".nvm";
      std::string perr;
      if (factory_params) {
        // cdli-reel's own --provision (fw::ReelParams{}: the MCU's 5 kHz gains).
        (void)std::remove(params.c_str());
        const std::string cmd = std::string(CDLI_REEL_BIN) + " --provision --node " + std::to_string(n) +
                                " --platform " + std::to_string(p) + " --period-us " + std::to_string(reel_period_us) +
                                " --bus mem:provision --params " + params + " >/dev/null 2>&1";
        if (std::system(cmd.c_str()) != 0) perr = "cdli-reel --provision failed for " + params;
      } else {
        perr = cdli::live::provision_reel_params(params, machine, reel_period_us);
      }
      if (!perr.empty()) {
        std::fprintf(stderr, "cdli-launch: %s\n", perr.c_str());
        return 1;
      }
      r.args = {CDLI_REEL_BIN,
                "--node",
                std::to_string(n),
                "--platform",
                std::to_string(p),
                "--bus",
                bus[(static_cast<std::size_t>(p) * 2U) + (static_cast<std::size_t>(n) / 4U)],
                "--params",
                params,
                "--watchdog-ms",
                reel_watchdog_ms,
                "--period-us",
                std::to_string(reel_period_us)};
      if (sim_on) r.args.insert(r.args.end(), {"--hil", hil});
      r.log = run_dir + "/" + r.name + ".log";
      kids.push_back(r);
    }
  }
  if (vem_on) {
    Child v;
    v.name = "cdli-vem";
    v.args = {CDLI_VEM_BIN, "--scene", scene, "--domain", std::to_string(domain)};
    v.log = run_dir + "/vem.log";
    kids.push_back(v);
  }
  Child br;
  br.name = "cdli-bridge";
  // The last 10 s of cycles beside the sim's: the host's side of a failure.
  br.args = {CDLI_BRIDGE_BIN,        "--udp-base", std::to_string(udp_base),        "--domain",
             std::to_string(domain), "--recorder", run_dir + "/bridge-recorder.csv"};
  // The reels' rate, so that the bridge matches its loops to their tension bandwidth.
  br.args.emplace_back("--reel-rate-hz");
  br.args.push_back(std::to_string(1000000U / reel_period_us));
  if (auto_arm) br.args.emplace_back("--auto-arm");
  if (!sim_on) br.args.emplace_back("--no-sensors");  // no F/T or IMU node without the sim
  // The operator token: made here before the bridge starts, so that the launcher can sign the
  // arming command of --arm-only (the dashboard does the same for a person).
  const std::string token_path = run_dir + "/auth/token";
  cdli::dds::Token token{};
  {
    bool created = false;
    const std::string te = cdli::dds::load_or_create_token(token_path, token, created);
    if (!te.empty()) {
      std::fprintf(stderr, "cdli-launch: operator token %s: %s\n", token_path.c_str(), te.c_str());
      return 1;
    }
  }
  br.args.insert(br.args.end(), {"--token", token_path});
  br.args.insert(br.args.end(), bridge_extra.begin(), bridge_extra.end());
  br.log = run_dir + "/bridge.log";
  br.essential_stop_first = true;
  kids.push_back(br);
  if (!dashboard.empty() && access(dashboard.c_str(), X_OK) == 0) {
    Child d;
    d.name = "cdli-dashboard";
    // On the run's domain, with the run's operator token and the four buses (its e-stop also
    // goes out as the CAN broadcast).
    d.args = {dashboard, "--domain", std::to_string(domain), "--token", token_path, "--port", dashboard_port};
    for (const std::string& b : bus) d.args.insert(d.args.end(), {"--can", b});
    d.log = run_dir + "/dashboard.log";
    d.essential_stop_first = true;
    kids.push_back(d);
  }
  for (Child& c : kids) (void)std::remove(c.log.c_str());

  const auto t0 = Clock::now();
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto reap = [&](bool report) {
    int status = 0;
    pid_t pid = 0;
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0) {
      for (Child& c : kids) {
        if (c.pid != pid || !c.alive) continue;
        c.alive = false;
        c.death = describe(status);
        if (report) {
          std::printf("\ncdli-launch: %.3f s: %s (pid %d) %s; the rest keep running\n", since(), c.name.c_str(), pid,
                      c.death.c_str());
          std::fflush(stdout);
        }
        const bool watchdog_reset = WIFEXITED(status) && WEXITSTATUS(status) == 75;
        if (report && restart && watchdog_reset && c.name.rfind("cdli-reel", 0) == 0 && g_stop == 0) {
          // The emulated IWDG fired: the board resets and boots again.
          ++c.restarts;
          if (start(c)) {
            std::printf("cdli-launch: %s restarted after its watchdog reset (pid %d)\n", c.name.c_str(), c.pid);
            std::fflush(stdout);
          }
        }
      }
      write_pids(run_dir, kids);
    }
  };
  auto any_alive = [&] {
    for (const Child& c : kids) {
      if (c.alive) return true;
    }
    return false;
  };
  auto signal_all = [&](int sig, bool first_only) {
    for (Child& c : kids) {
      if (c.alive && c.essential_stop_first == first_only) (void)kill(c.pid, sig);
    }
  };
  auto teardown = [&](const char* why) {
    std::printf("\ncdli-launch: %.3f s: tearing down (%s)\n", since(), why);
    std::fflush(stdout);
    // 1. The host first: the reels lose their setpoints and go to their safe state on their own.
    signal_all(SIGTERM, true);
    const auto t_bridge = Clock::now();
    while (Clock::now() - t_bridge < std::chrono::seconds(2) && g_stop < 2) {
      reap(false);
      bool left = false;
      for (const Child& c : kids) left = left || (c.alive && c.essential_stop_first);
      if (!left) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    // 2. The grace period: the reels ramp to tau_min and brake (safe_ramp 2000 N/s, then the hold).
    const auto t_grace = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t_grace).count() < grace_s && g_stop < 2) {
      reap(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    // 3. Everything else, then whatever is left of the group.
    signal_all(SIGTERM, false);
    signal_all(SIGTERM, true);
    const auto t_rest = Clock::now();
    while (any_alive() && Clock::now() - t_rest < std::chrono::seconds(2) && g_stop < 2) {
      reap(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (g_pgid > 0) (void)kill(-g_pgid, SIGKILL);
    while (any_alive()) {
      int status = 0;
      const pid_t pid = waitpid(-1, &status, 0);
      if (pid < 0) break;
      for (Child& c : kids) {
        if (c.pid == pid && c.alive) {
          c.alive = false;
          c.death = describe(status);
        }
      }
    }
    write_pids(run_dir, kids);
    (void)shm_unlink(("/cdli-hil-" + hil).c_str());
  };
  auto fail_start = [&](const std::string& what) {
    std::fprintf(stderr, "cdli-launch: start-up failed: %s (logs in %s)\n", what.c_str(), run_dir.c_str());
    teardown("start-up failed");
    return 1;
  };
  auto wait_for = [&](auto pred, double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end && g_stop == 0) {
      if (pred()) return true;
      reap(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return pred();
  };

  std::printf("cdli-launch: run directory %s, buses udp %d..%d, HIL /cdli-hil-%s, DDS domain %d\n", run_dir.c_str(),
              udp_base, udp_base + 3, hil.c_str(), domain);
  std::fflush(stdout);
  // cdli-sim: ready once its HIL region exists (the reels map it at start).
  if (sim_on) {
    Child& s0 = kids[0];
    if (!start(s0)) return fail_start("cannot fork cdli-sim");
    write_pids(run_dir, kids);
    if (!wait_for([&] { return file_has(s0.log, "cdli-sim: HIL"); }, 10.0) || !s0.alive)
      return fail_start("cdli-sim did not come up: " + s0.death);
  }
  // The reels: ready once each has booted and printed its line.
  for (Child& c : kids) {
    if (c.name.rfind("cdli-reel", 0) == 0 && !start(c)) return fail_start("cannot fork " + c.name);
  }
  write_pids(run_dir, kids);
  for (Child& c : kids) {
    if (c.name.rfind("cdli-reel", 0) != 0) continue;
    if (!wait_for([&] { return file_has(c.log, "cdli-reel: node"); }, 10.0) || !c.alive)
      return fail_start(c.name + " did not boot: " + c.death);
  }
  for (Child& c : kids) {
    if (c.name == "cdli-vem") {
      if (!start(c)) return fail_start("cannot fork cdli-vem");
      if (!wait_for([&] { return file_has(c.log, "cdli-vem: scene"); }, 10.0) || !c.alive)
        return fail_start("cdli-vem did not come up: " + c.death);
    }
  }
  for (Child& c : kids) {
    if (c.name == "cdli-bridge" || c.name == "cdli-dashboard") {
      if (!start(c)) return fail_start("cannot fork " + c.name);
    }
  }
  write_pids(run_dir, kids);
  std::printf("cdli-launch: %zu processes started in %.2f s; Ctrl-C stops them\n", kids.size(), since());
  std::fflush(stdout);

  // The operator's signed commands over DDS (--arm-only's arm, the start-up clear).
  cdli::dds::Node node;
  bool node_ok = false;
  const bool auto_clear = auto_clear_opt < 0 ? (auto_arm || arm_only) : auto_clear_opt == 1;
  if (arm_only || auto_clear) {
    cdli::dds::NodeOptions no;
    no.domain = static_cast<dds_domainid_t>(domain);
    const std::string ne = node.open(no);
    node_ok = ne.empty() && node.writer(cdli::dds::Topic::kCommand) > 0;
    if (!node_ok) std::fprintf(stderr, "cdli-launch: DDS: %s (cannot send the operator's commands)\n", ne.c_str());
  }
  std::uint64_t nonce = static_cast<std::uint64_t>(getpid()) << 32U;
  auto send_command = [&](cdli::dds::CommandOp op) {
    cdli_msg_Command c{};
    c.op = static_cast<std::uint8_t>(op);
    c.platform = 255U;
    c.node = 255U;
    c.source = 3U;
    timespec rt{};
    (void)clock_gettime(CLOCK_REALTIME, &rt);
    const std::int64_t now_ns = static_cast<std::int64_t>(rt.tv_sec) * 1000000000LL + rt.tv_nsec;
    cdli::dds::sign(token, ++nonce, now_ns + 5000000000LL, c);
    (void)node.write(cdli::dds::Topic::kCommand, &c);
  };
  // Until the bridge is first READY: reels latched at start (the bridge prints them) get the
  // operator's clear faults, at most 5 times, 1 s apart, each reported.
  const std::string bridge_log = run_dir + "/bridge.log";
  int start_clears = 0;
  double last_clear_s = -10.0;
  bool start_ready = false;
  auto clear_at_start = [&] {
    if (start_ready || !auto_clear || !node_ok || start_clears >= 5 || since() - last_clear_s < 1.0) return;
    std::ifstream f(bridge_log);
    std::string line, latched;
    while (std::getline(f, line)) {
      if (line.rfind("cdli-bridge: READY", 0) == 0) start_ready = true;
      if (line.rfind("cdli-bridge: self-test: reels latched: ", 0) == 0) latched = line;
      if (line.rfind("cdli-bridge: no reel latched", 0) == 0) latched.clear();
    }
    if (start_ready || latched.empty()) return;
    send_command(cdli::dds::CommandOp::kClearFaults);
    ++start_clears;
    last_clear_s = since();
    std::printf("cdli-launch: %.3f s: %s -> clear faults sent as the operator (%d; --no-auto-clear to stop there)\n",
                since(), latched.c_str(), start_clears);
    std::fflush(stdout);
  };
  if (arm_only) {
    // ARMED and no further: the platforms held at pretension and homed, not ACTIVE.
    bool armed = false;
    if (node_ok) {
      const std::string bl = bridge_log;
      const bool ready = wait_for(
          [&] {
            clear_at_start();
            return file_has(bl, "cdli-bridge: READY");
          },
          30.0);
      while (ready && !armed && g_stop == 0 && since() < 60.0) {
        send_command(cdli::dds::CommandOp::kArm);
        // One command, then time for the whole sequence (clear, arm, pretension, homing): a
        // repeated arm restarts it.
        armed = wait_for([&] { return file_has(bl, "cdli-bridge: ARMED"); }, 15.0);
        std::array<cdli_msg_CommandReply, 4> rep{};
        const int nr = node.take(cdli::dds::Topic::kCommandReply, rep.data(), sizeof(cdli_msg_CommandReply), 4);
        for (int i = 0; i < nr; ++i) {
          std::printf("cdli-launch: the bridge answered the arming command: %s\n",
                      rep[static_cast<std::size_t>(i)].text);
        }
      }
    }
    std::printf("cdli-launch: %s\n", armed ? "bridge ARMED by the launcher (--arm-only)" : "could not arm the bridge");
    std::fflush(stdout);
  }
  bool url_printed = true;
  for (const Child& c : kids) url_printed = url_printed && c.name != "cdli-dashboard";
  LogTail bridge_tail;
  bridge_tail.path = run_dir + "/bridge.log";
  std::string bridge_state = "-";
  std::uint64_t hazard_lines = 0;
  std::uint64_t readmitted = 0;  // reel silences that ended within the ride-through (no stop)
  std::vector<std::string> hazards;
  double active_since = -1.0;
  double active_total_s = 0.0;
  const bool tty = isatty(1) != 0;
  auto next_status = Clock::now();
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    reap(true);
    clear_at_start();
    bridge_tail.each([&](const std::string& line) {
      const std::string p = "cdli-bridge: ";
      if (line.rfind(p, 0) != 0) return;
      const std::string rest = line.substr(p.size());
      if (rest.rfind("platform ", 0) == 0 && rest.find("hazards") != std::string::npos) {
        ++hazard_lines;
        if (hazards.size() < 256U) hazards.push_back(std::to_string(since()) + " s: " + line);
        std::printf("%scdli-launch: %.3f s: %s\n", tty ? "\n" : "", since(), line.c_str());
      } else if (rest.rfind("platform ", 0) == 0 && rest.find("re-admitted") != std::string::npos) {
        ++readmitted;
        std::printf("%scdli-launch: %.3f s: %s\n", tty ? "\n" : "", since(), line.c_str());
      } else if (rest.find(' ') == std::string::npos) {
        if (rest == "ACTIVE") active_since = since();
        if (bridge_state == "ACTIVE" && rest != "ACTIVE" && active_since >= 0.0)
          active_total_s += since() - active_since;
        bridge_state = rest;
      }
    });
    if (!url_printed) {
      for (const Child& c : kids) {
        if (c.name != "cdli-dashboard") continue;
        std::ifstream f(c.log);
        std::string line;
        while (std::getline(f, line)) {
          const std::size_t at = line.find("http://");
          if (at == std::string::npos) continue;
          std::printf("%scdli-launch: dashboard %s\n", tty ? "\n" : "", line.substr(at).c_str());
          url_printed = true;
          break;
        }
      }
    }
    if (status_every_s > 0.0 && Clock::now() >= next_status) {
      next_status = Clock::now() + std::chrono::milliseconds(static_cast<long>(status_every_s * 1000.0));
      int reels = 0;
      std::string dead;
      bool sim_ok = false;
      bool vem_ok = false;
      for (const Child& c : kids) {
        if (c.name.rfind("cdli-reel", 0) == 0 && c.alive) ++reels;
        if (c.name == "cdli-sim") sim_ok = c.alive;
        if (c.name == "cdli-vem") vem_ok = c.alive;
        if (!c.alive) dead += (dead.empty() ? "" : ",") + c.name;
      }
      if (!sim_on) sim_ok = true;
      std::printf("%s%7.1f s | sim %s | reels %d/16 | vem %s | bridge %s | hazard events %llu | dead: %s%s",
                  tty ? "\r\033[K" : "", since(), !sim_on ? "off (built-in reel plants)" : (sim_ok ? "up" : "DOWN"),
                  reels, vem_on ? (vem_ok ? "up" : "DOWN") : "off", bridge_state.c_str(),
                  static_cast<unsigned long long>(hazard_lines), dead.empty() ? "none" : dead.c_str(), tty ? "" : "\n");
      std::fflush(stdout);
    }
    if (duration_s > 0.0 && since() >= duration_s) break;
  }
  if (bridge_state == "ACTIVE" && active_since >= 0.0) active_total_s += since() - active_since;
  const double ran_s = since();
  teardown(g_stop != 0 ? "signal" : "duration reached");
  std::string bridge_stats;
  bridge_tail.each([&](const std::string& line) {
    if (line.find("cycles,") != std::string::npos) bridge_stats = line;
  });
  if (!bridge_stats.empty()) std::printf("cdli-launch: %s\n", bridge_stats.c_str());
  for (const Child& c : kids) {
    if (c.restarts > 0) std::printf("cdli-launch: %s restarted %d times\n", c.name.c_str(), c.restarts);
  }
  std::printf(
      "cdli-launch: ran %.1f s, bridge ACTIVE %.1f s, %llu hazard events (%.2f per hour of ACTIVE), %llu silent reels "
      "re-admitted, logs in %s\n",
      ran_s, active_total_s, static_cast<unsigned long long>(hazard_lines),
      active_total_s > 0.0 ? static_cast<double>(hazard_lines) * 3600.0 / active_total_s : 0.0,
      static_cast<unsigned long long>(readmitted), run_dir.c_str());
  // The run's report: what happened and the live timing figures each process printed at its end.
  auto last_line_with = [](const std::string& path, const std::string& text) {
    std::ifstream f(path);
    std::string line;
    std::string found;
    while (std::getline(f, line)) {
      if (line.find(text) != std::string::npos) found = line;
    }
    return found;
  };
  auto js = [](const std::string& v) {
    std::string o = "\"";
    for (const char ch : v) {
      if (ch == '"' || ch == '\\') o += '\\';
      if (static_cast<unsigned char>(ch) >= 0x20U) o += ch;
    }
    return o + "\"";
  };
  std::ofstream rep(run_dir + "/summary.json");
  rep << "{\n  \"ran_s\": " << ran_s << ",\n  \"bridge_active_s\": " << active_total_s
      << ",\n  \"bridge_final_state\": " << js(bridge_state) << ",\n  \"hazard_events\": " << hazard_lines
      << ",\n  \"reels_readmitted\": " << readmitted << ",\n  \"hazards\": [";
  for (std::size_t i = 0; i < hazards.size(); ++i) rep << (i == 0U ? "" : ", ") << js(hazards[i]);
  rep << "],\n  \"processes\": [";
  bool first = true;
  for (const Child& c : kids) {
    rep << (first ? "" : ", ") << "{\"name\": " << js(c.name) << ", \"restarts\": " << c.restarts
        << ", \"end\": " << js(c.death) << "}";
    first = false;
  }
  rep << "],\n  \"timing\": {\"bridge\": " << js(bridge_stats)
      << ", \"sim\": " << js(last_line_with(run_dir + "/sim.log", "ticks of"))
      << ", \"vem\": " << js(last_line_with(run_dir + "/vem.log", "contact sets written")) << "}\n}\n";
  std::printf("cdli-launch: report %s/summary.json\n", run_dir.c_str());
  return 0;
}
