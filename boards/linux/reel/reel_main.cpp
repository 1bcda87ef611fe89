// SPDX-License-Identifier: Apache-2.0
// cdli-reel: one reel controller as a Linux process.
//   cdli-reel --node N --bus <port> [--platform P] [--params FILE] [--hil INSTANCE]
//             [--epoch E] [--run-for-s S] [--watchdog-ms MS] [--provision]
// SIGTERM/SIGINT stop it cleanly (brake on, current off); SIGUSR1 opens the e-stop chain,
// SIGUSR2 closes it again (the hardwired input, for standalone runs).
#include <sched.h>
#include <sys/mman.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <string_view>

#include "core/param_store.hpp"
#include "core/reel_controller.hpp"
#include "core/reel_params.hpp"
#include "reel/alloc_guard.hpp"
#include "reel/linux_board.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_estop = -1;  // -1: untouched, 1: open, 0: closed

void on_stop(int) {
  g_stop = 1;
}
void on_estop(int sig) {
  g_estop = (sig == SIGUSR1) ? 1 : 0;
}

int usage(const char* why) {
  std::fprintf(
      stderr,
      "cdli-reel: %s\n"
      "usage: cdli-reel --node N --bus <port> [--platform P] [--params FILE] [--hil INSTANCE]\n"
      "                 [--epoch E] [--run-for-s S] [--watchdog-ms MS] [--period-us US] [--provision]\n"
      "  --provision     write the default parameter set (with its CRC) to the params file and exit\n"
      "  --node N        0..7, the reel's index on its platform (setpoint slot, CAN ID offset)\n"
      "  --bus PORT      socketcan:can0 | udp:239.255.0.1:47000 | mem:NAME\n"
      "  --platform P    0 left (default), 1 right\n"
      "  --params FILE   non-volatile parameter file (default /tmp/cdli-reel-P-N.nvm)\n"
      "  --hil INSTANCE  sensors/actuators from the simulator's /cdli-hil-INSTANCE (default: built-in plant)\n"
      "  --period-us US  the control period, 200..10000 (default 1000); --provision derives the gains for it\n",
      why);
  return 2;
}

bool parse_u32(const char* s, std::uint32_t max, std::uint32_t& out) {
  char* end = nullptr;
  errno = 0;
  const unsigned long v = std::strtoul(s, &end, 0);
  if ((errno != 0) || (end == s) || (*end != '\0') || (v > max)) return false;
  out = static_cast<std::uint32_t>(v);
  return true;
}

timespec add_ns(timespec t, long ns) {
  t.tv_nsec += ns;
  while (t.tv_nsec >= 1000000000L) {
    t.tv_nsec -= 1000000000L;
    ++t.tv_sec;
  }
  return t;
}

double seconds_between(const timespec& a, const timespec& b) {
  return static_cast<double>(b.tv_sec - a.tv_sec) + static_cast<double>(b.tv_nsec - a.tv_nsec) * 1e-9;
}

// The controller lives in static storage, built once the board's HAL exists: no heap.
alignas(cdli::fw::ReelController) unsigned char g_controller_storage[sizeof(cdli::fw::ReelController)];

}  // namespace

int main(int argc, char** argv) {
  std::uint32_t node = 0xFFU;
  std::uint32_t platform = 0U;
  std::uint32_t epoch = 0U;
  bool epoch_given = false;
  std::uint32_t run_for_s = 0U;
  bool provision = false;
  cdli::board::LinuxBoardOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a(argv[i]);
    if (a == "--provision") {
      provision = true;
      continue;
    }
    const char* v = (i + 1 < argc) ? argv[i + 1] : nullptr;
    if (v == nullptr) return usage("missing value after an option");
    bool ok = true;
    if (a == "--node")
      ok = parse_u32(v, 7U, node);
    else if (a == "--platform")
      ok = parse_u32(v, 1U, platform);
    else if (a == "--bus")
      opt.bus = v;
    else if (a == "--params")
      opt.storage_path = v;
    else if (a == "--hil")
      opt.hil = v;
    else if (a == "--epoch")
      ok = epoch_given = parse_u32(v, 0xFFFFU, epoch);
    else if (a == "--run-for-s")
      ok = parse_u32(v, 86400U, run_for_s);
    else if (a == "--watchdog-ms")
      ok = parse_u32(v, 10000U, opt.watchdog_ms);
    else if (a == "--period-us")
      ok = parse_u32(v, cdli::board::linux_board::kMaxControlPeriodUs, opt.control_period_us) &&
           (opt.control_period_us >= cdli::board::linux_board::kMinControlPeriodUs);
    else
      return usage("unknown option");
    if (!ok) return usage("bad value for an option");
    ++i;
  }
  if (node > 7U) return usage("--node is required (0..7)");
  if (opt.bus.empty()) return usage("--bus is required");
  if (opt.storage_path.empty()) {
    opt.storage_path = "/tmp/cdli-reel-" + std::to_string(platform) + "-" + std::to_string(node) + ".nvm";
  }
  opt.hil_index = platform * 8U + node;
  if (!epoch_given) {
    // A new epoch at each start (docs/protocol.md, E2E): from the kernel's random source.
    std::uint16_t r = 0U;
    if (getrandom(&r, sizeof(r), 0) != static_cast<ssize_t>(sizeof(r))) {
      r = static_cast<std::uint16_t>(getpid() ^ time(nullptr));
    }
    epoch = r;
  }

  // Provisioning is a factory step before any control loop, which is what kicks the watchdog: its
  // parameter write ends in fdatasync, unbounded on a loaded Linux disk (over the 100 ms default
  // in a clean-clone CI run, which "reset" the provisioning process and failed the test).
  if (provision) opt.watchdog_ms = 10000U;
  static cdli::board::LinuxBoard board;
  const std::string err = board.open(opt);
  if (!err.empty()) {
    std::fprintf(stderr, "cdli-reel: %s\n", err.c_str());
    return 1;
  }
  if (provision) {
    // What the factory does to a fresh board: the default parameter set, written with its CRC,
    // so that the reel boots without the config fault (docs/reel-firmware.md). The control gains
    // are those of this board's period (ReelParams{} holds the MCU's 5 kHz ones: at this board's
    // 1 kHz they ring the pretension into the cable-cut check).
    cdli::fw::ParamStore ps(board.hal().storage, cdli::fw::kReelParamsVersion);
    cdli::fw::ReelParams defaults{};
    defaults.control =
        cdli::fw::default_control_params(1.0e6F / static_cast<float>(board.hal().facts.control_period_us));
    if (!ps.save(reinterpret_cast<const std::uint8_t*>(&defaults), sizeof(defaults))) {
      std::fprintf(stderr, "cdli-reel: could not write the parameters to %s\n", opt.storage_path.c_str());
      return 1;
    }
    std::fprintf(stderr, "cdli-reel: node %u platform %u provisioned with the default parameters in %s\n", node,
                 platform, opt.storage_path.c_str());
    return 0;
  }
  // Real-time scheduling when permitted; documented fallback: SCHED_OTHER, timing checks use
  // the Linux board's wide window either way.
  sched_param sp{};
  sp.sched_priority = 50;
  const bool rt = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
  const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;

  auto* ctl = new (g_controller_storage) cdli::fw::ReelController(
      board.hal(), cdli::fw::ReelIdentity{static_cast<std::uint8_t>(node), static_cast<std::uint8_t>(platform),
                                          static_cast<std::uint16_t>(epoch)});
  ctl->init();
  std::fprintf(stderr, "cdli-reel: node %u platform %u on %s, epoch 0x%04X, %s, %s, %s, state %u\n", node, platform,
               opt.bus.c_str(), epoch,
               opt.hil.empty() ? "built-in plant" : (board.hil_synchronous() ? "HIL, synchronous" : "HIL"),
               rt ? "SCHED_FIFO" : "SCHED_OTHER", locked ? "memory locked" : "memory not locked",
               static_cast<unsigned>(ctl->state()));
  (void)std::fflush(stderr);

  struct sigaction sa {};
  sa.sa_handler = on_stop;
  (void)sigaction(SIGTERM, &sa, nullptr);
  (void)sigaction(SIGINT, &sa, nullptr);
  sa.sa_handler = on_estop;
  (void)sigaction(SIGUSR1, &sa, nullptr);
  (void)sigaction(SIGUSR2, &sa, nullptr);

  // From here on the core must not allocate: any allocation aborts the process.
  cdli::board::alloc_guard::arm(cdli::board::alloc_guard::Mode::kAbort);

  const long period_ns = static_cast<long>(board.facts().control_period_us) * 1000L;
  timespec start{};
  (void)clock_gettime(CLOCK_MONOTONIC, &start);
  timespec next = start;
  timespec prev = start;
  // The first entry into FAULT, for the exit line: which check latched first, and when.
  double first_fault_s = -1.0;
  std::uint16_t first_fault_bits = 0U;
  auto first_fault_reason = cdli::fw::FaultReason::kNone;
  // Synchronous boards: the period starts on the simulator's tick; without one for 1.25 periods
  // (a stalled or dead simulator) the board runs on its own clock, so its watchdogs still run.
  const bool synchronous = board.hil_synchronous();
  while (g_stop == 0) {
    bool ticked = false;
    if (synchronous) {
      ticked = board.wait_for_tick(add_ns(prev, period_ns + period_ns / 4));
    } else {
      next = add_ns(next, period_ns);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
        if (g_stop != 0) break;
      }
    }
    timespec now{};
    (void)clock_gettime(CLOCK_MONOTONIC, &now);
    if (seconds_between(next, now) > 0.1) {
      next = now;  // far behind (suspended): re-phase instead of a burst of catch-up ticks
    }
    if (g_estop >= 0) {
      board.set_estop(g_estop == 1);
      g_estop = -1;
    }
    board.before_poll(seconds_between(prev, now));
    prev = now;
    ctl->poll();
    board.after_poll();
    if (ticked) board.answer_tick();
    if ((first_fault_s < 0.0) && (ctl->state() == cdli::fw::State::kFault)) {
      first_fault_s = seconds_between(start, now);
      first_fault_bits = ctl->safety().first_fault();
      first_fault_reason = ctl->safety().first_reason();
    }
    if (board.reset_requested()) {
      cdli::board::alloc_guard::disarm();
      std::fprintf(stderr, "cdli-reel: reboot requested\n");
      (void)execv("/proc/self/exe", argv);
      return 3;
    }
    if ((run_for_s != 0U) && (seconds_between(start, now) >= static_cast<double>(run_for_s))) {
      break;
    }
  }
  cdli::board::alloc_guard::disarm();
  board.hal().motor.set_current_A(0.0F);
  board.hal().motor.enable(false);
  board.hal().motor.brake(true);
  board.after_poll();
  std::fprintf(stderr, "cdli-reel: node %u stopped in state %u, faults 0x%04X, %u periods outside the window\n", node,
               static_cast<unsigned>(ctl->state()), static_cast<unsigned>(ctl->faults()),
               static_cast<unsigned>(ctl->period_monitor().misses()));
  if (first_fault_s >= 0.0) {
    std::fprintf(stderr, "cdli-reel: node %u first FAULT at %.3f s: fault 0x%04X, reason %u (fw::FaultReason)\n", node,
                 first_fault_s, static_cast<unsigned>(first_fault_bits), static_cast<unsigned>(first_fault_reason));
  }
  ctl->~ReelController();
  return 0;
}
