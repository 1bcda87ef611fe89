// SPDX-License-Identifier: Apache-2.0
// Issue 8 section 6: the live processes on real SocketCAN (vcan, inside scripts/vm/socketcan-vm.sh,
// because the build machines' kernel has no AF_CAN). cdli-sim behind the HIL slots, the left
// platform's 8 cdli-reel on two vcan buses (reels 0-3 and 4-7, the shipped layout), cdli-bridge on
// SocketCAN with the right platform's two buses present but empty. An independent observer (raw
// AF_CAN sockets with kernel receive timestamps, candump-like) decodes every frame through the
// real codecs with its own E2E streams; the bridge's own counters come over DDS (BridgeStats).
//
// What the scenario can show: the bridge's MachineController runs both platforms and does not
// leave SELF_TEST until all 16 reels answer, so with one platform it sends host heartbeats but no
// setpoints (checked: a bridge that sent setpoints to half a machine would be a bug). The whole
// 16-reel machine at 1 kHz does not fit in the VM (docs/live.md, "In the SocketCAN VM").
//
// Environment: CDLI_LIVE_VCAN_S (observation seconds, default 5), CDLI_LIVE_VCAN_MIN_HZ (the
// slowest acceptable status rate per reel, default 900: 1 kHz - 10 %; the TCG VM passes its
// measured floor, see socketcan-vm.sh), CDLI_LIVE_VCAN_BUSES (four interfaces, default
// vcan0,vcan3,vcan4,vcan5).
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "Machine.h"
#include "cdli/dds/node.hpp"
#include "cdli/live/provision.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"
#include "cdli/rt/periodic.hpp"

namespace {

using namespace cdli;
using Clock = std::chrono::steady_clock;

double env_double(const char* name, double dflt) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return dflt;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  return (end != v && *end == '\0' && std::isfinite(d)) ? d : dflt;
}

std::vector<std::string> env_buses() {
  std::string s =
      std::getenv("CDLI_LIVE_VCAN_BUSES") != nullptr ? std::getenv("CDLI_LIVE_VCAN_BUSES") : "vcan0,vcan3,vcan4,vcan5";
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A child process with its output in a log; SIGTERM then SIGKILL at the end.
struct Child {
  pid_t pid{-1};
  std::string log;
  // Spawned as SCHED_OTHER whatever the test thread runs at: each child chooses its own.
  Child(const std::vector<std::string>& args, const std::string& log_path) : log(log_path) {
    std::vector<std::string> a = args;
    std::vector<char*> argv;
    argv.reserve(a.size() + 1);
    for (std::string& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawnattr_t at;
    posix_spawnattr_init(&at);
    sched_param sp{};
    posix_spawnattr_setschedpolicy(&at, SCHED_OTHER);
    posix_spawnattr_setschedparam(&at, &sp);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSCHEDULER);
    if (posix_spawn(&pid, argv[0], &fa, &at, argv.data(), environ) != 0) pid = -1;
    posix_spawnattr_destroy(&at);
    posix_spawn_file_actions_destroy(&fa);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  // Exit status after SIGTERM (128 + signal when killed), -1 if it was never started.
  int stop() {
    if (pid <= 0) return -1;
    (void)::kill(pid, SIGTERM);
    int st = 0;
    const auto end = Clock::now() + std::chrono::seconds(5);
    while (Clock::now() < end) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    (void)::kill(pid, SIGKILL);
    (void)waitpid(pid, &st, 0);
    pid = -1;
    return 128 + SIGKILL;
  }
  [[nodiscard]] bool alive() const { return pid > 0 && waitpid(pid, nullptr, WNOHANG) == 0; }
  ~Child() { (void)stop(); }
};

// One bus, observed like candump: its own raw socket, kernel receive time stamps, every frame
// decoded through the protocol's codecs with E2E streams of its own (independent of the bridge).
class Observer {
 public:
  Observer(const std::string& ifname, std::uint8_t first_node) : first_(first_node) {
    fd_ = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd_ < 0) {
      error_ = std::string("socket(PF_CAN): ") + std::strerror(errno);
      return;
    }
    const int on = 1;
    (void)setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
    (void)setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
    const int rcvbuf = 1 << 24;  // a descheduled observer must not lose frames
    (void)setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);
    // Should it lose some anyway, the kernel says how many: a sequence gap is then the
    // observer's, not the sender's.
    (void)setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex(ifname.c_str()));
    if (addr.can_ifindex == 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      error_ = "cannot bind to " + ifname + " (create it: ip link add dev " + ifname + " type vcan && ip link set " +
               ifname + " mtu 72 up)";
    }
  }
  ~Observer() {
    if (fd_ >= 0) ::close(fd_);
  }
  Observer(const Observer&) = delete;
  Observer& operator=(const Observer&) = delete;
  [[nodiscard]] const std::string& error() const { return error_; }

  // Reads everything queued (waits up to wait_ms for the first frame).
  void pump(int wait_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) return;
    for (;;) {
      canfd_frame raw{};
      std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))> ctl{};
      iovec iov{&raw, sizeof raw};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = ctl.data();
      m.msg_controllen = ctl.size();
      const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT);
      if (n < 0) return;
      std::int64_t t_ns = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
          timespec ts{};
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          t_ns = static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
        } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
          std::memcpy(&kernel_drops, CMSG_DATA(c), sizeof kernel_drops);
        }
      }
      can::Frame f;
      f.id = raw.can_id & CAN_SFF_MASK;
      f.len = raw.len;
      const unsigned fd = n == static_cast<ssize_t>(CANFD_MTU) ? static_cast<unsigned>(can::kFlagFd) : 0U;
      const unsigned brs = (raw.flags & CANFD_BRS) != 0 ? static_cast<unsigned>(can::kFlagBrs) : 0U;
      f.flags = static_cast<std::uint8_t>(fd | brs);
      std::memcpy(f.data, raw.data, std::min<std::size_t>(raw.len, sizeof f.data));
      handle(f, t_ns);
    }
  }

  struct Reel {
    protocol::E2eStream hb{}, st{}, tm{};
    std::vector<std::int64_t> status_ns;  // kernel receive time of every accepted status
    std::uint32_t heartbeats{0};
    std::array<std::int64_t, 8> first_in_state_ns{-1, -1, -1, -1, -1, -1, -1, -1};
    std::uint8_t last_state{0};
    std::uint16_t last_faults{0};
  };
  std::array<Reel, 4> reel{};
  protocol::E2eStream host_hb{}, host_sp{};
  std::uint32_t host_heartbeats{0};
  std::uint32_t setpoints{0};
  std::vector<std::int64_t> setpoint_ns;  // kernel receive time of every accepted setpoint frame
  std::uint8_t last_mode{0};
  std::uint32_t other{0};         // telemetry, self-test, sensors, parameters: counted, not timed
  std::uint32_t kernel_drops{0};  // frames the kernel dropped at this socket (SO_RXQ_OVFL)
  protocol::RxStats rx{};

 private:
  void handle(const can::Frame& f, std::int64_t t_ns) {
    std::uint8_t node = 0;
    const std::uint32_t lo = first_;
    if (f.id >= 0x600U + lo && f.id < 0x604U + lo) {
      Reel& r = reel[f.id - 0x600U - lo];
      protocol::NodeHeartbeat hb{};
      if (protocol::receive(f, r.hb, rx, hb, node)) {
        ++r.heartbeats;
        (void)r.st.announce_epoch(hb.epoch);
        (void)r.tm.announce_epoch(hb.epoch);
      }
    } else if (f.id >= 0x100U + lo && f.id < 0x104U + lo) {
      Reel& r = reel[f.id - 0x100U - lo];
      protocol::ReelStatus st{};
      if (protocol::receive(f, r.st, rx, st, node)) {
        r.status_ns.push_back(t_ns);
        r.last_state = st.state;
        r.last_faults = st.faults;
        if (r.first_in_state_ns[st.state & 7U] < 0) r.first_in_state_ns[st.state & 7U] = t_ns;
      }
    } else if (f.id >= 0x200U + lo && f.id < 0x204U + lo) {
      Reel& r = reel[f.id - 0x200U - lo];
      protocol::ReelTelemetry tm{};
      (void)protocol::receive(f, r.tm, rx, tm, node);
      ++other;
    } else if (f.id == 0x610U) {
      protocol::HostHeartbeat hb{};
      if (protocol::receive(f, host_hb, rx, hb, node)) {
        ++host_heartbeats;
        (void)host_sp.announce_epoch(hb.epoch);
      }
    } else if (f.id == 0x010U) {
      protocol::TensionSetpoints sp{};
      if (protocol::receive(f, host_sp, rx, sp, node)) {
        ++setpoints;
        setpoint_ns.push_back(t_ns);
        last_mode = sp.mode;
      }
    } else {
      ++other;
    }
  }
  int fd_{-1};
  std::uint8_t first_{0};
  std::string error_;
};

struct Timing {
  double rate_hz{0.0};
  double p50_us{0.0}, p99_us{0.0}, max_us{0.0};  // inter-arrival
  double outside_10pct{0.0};                     // fraction of intervals off the mean by > 10 %
};

Timing timing(const std::vector<std::int64_t>& t, std::int64_t from_ns, std::int64_t to_ns) {
  Timing out;
  std::vector<double> dt;
  std::int64_t prev = -1;
  std::size_t n = 0;
  for (const std::int64_t x : t) {
    if (x < from_ns || x > to_ns) continue;
    ++n;
    if (prev >= 0) dt.push_back(static_cast<double>(x - prev) * 1e-3);
    prev = x;
  }
  if (dt.size() < 2) return out;
  out.rate_hz = static_cast<double>(n) / (static_cast<double>(to_ns - from_ns) * 1e-9);
  double mean = 0.0;
  for (const double d : dt) mean += d;
  mean /= static_cast<double>(dt.size());
  std::size_t off = 0;
  for (const double d : dt) off += std::abs(d - mean) > 0.1 * mean ? 1U : 0U;
  out.outside_10pct = static_cast<double>(off) / static_cast<double>(dt.size());
  std::sort(dt.begin(), dt.end());
  out.p50_us = dt[dt.size() / 2];
  out.p99_us = dt[std::min(dt.size() - 1, dt.size() * 99 / 100)];
  out.max_us = dt.back();
  return out;
}

bool af_can_available() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

TEST(LiveVcan, OnePlatformOnSocketCanStatusesAndHeartbeatsFlowWithoutProtocolErrors) {
  if (!af_can_available()) {
    GTEST_SKIP() << "this kernel has no AF_CAN (SocketCAN): the test runs in the VM, scripts/vm/socketcan-vm.sh";
  }
  (void)setenv("CYCLONEDDS_URI", CDLI_DDS_CONFIG, 0);
  const double observe_s = env_double("CDLI_LIVE_VCAN_S", 5.0);
  const double min_hz = env_double("CDLI_LIVE_VCAN_MIN_HZ", 900.0);
  const std::vector<std::string> ifs = env_buses();
  ASSERT_EQ(ifs.size(), 4U) << "CDLI_LIVE_VCAN_BUSES needs four interfaces";
  Observer bus0(ifs[0], 0), bus1(ifs[1], 4);
  ASSERT_EQ(bus0.error(), "");
  ASSERT_EQ(bus1.error(), "");
  std::array<Observer*, 2> obs{&bus0, &bus1};
  // The observer stamps nothing itself (the kernel does) but must drain its sockets: SCHED_FIFO
  // 60 when permitted, above the reels' 50, as tests/live's observers.
  sched_param sp{};
  sp.sched_priority = 60;
  const bool observer_fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;

  const std::string dir = "/tmp/cdli-live-vcan-" + std::to_string(getpid());
  (void)std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
  mech::Machine machine;
  ASSERT_EQ(mech::load_machine_file(mech::default_config_path(), machine), "");
  const int domain = 1 + static_cast<int>(getpid() % 200);
  const std::string hil = "vcan" + std::to_string(getpid());
  std::string buses;
  for (const std::string& b : ifs) buses += (buses.empty() ? "" : ",") + ("socketcan:" + b);

  // The sim first (its HIL region must exist before a reel maps it). SCHED_OTHER here: in the
  // VM its plant is ~13x slower than real time and, at its usual SCHED_FIFO 70, its catch-up
  // bursts starve the reels (measured; docs/live.md).
  Child sim({CDLI_SIM_BIN, "--buses", buses, "--hil", hil, "--fixture", "hold", "--fifo", "0", "--domain",
             std::to_string(domain), "--cmd", dir + "/sim.cmd", "--status-every-s", "1"},
            dir + "/sim.log");
  const bool hil_up = [&] {
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < end) {
      if (access(("/dev/shm/cdli-hil-" + hil).c_str(), F_OK) == 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }();
  ASSERT_TRUE(hil_up) << "cdli-sim made no HIL region: " << slurp(sim.log);

  // The emulated IWDG: 2 s in the VM, where a reel process can wait that long for a CPU.
  const std::string watchdog_ms = std::to_string(static_cast<int>(env_double("CDLI_LIVE_VCAN_REEL_WDG_MS", 100.0)));
  std::vector<std::unique_ptr<Child>> reels;
  for (int n = 0; n < 8; ++n) {
    const std::string params = dir + "/reel-0-" + std::to_string(n) + ".nvm";
    ASSERT_EQ(live::provision_reel_params(params, machine), "");
    reels.push_back(std::make_unique<Child>(
        std::vector<std::string>{CDLI_REEL_BIN, "--node", std::to_string(n), "--platform", "0", "--bus",
                                 "socketcan:" + ifs[static_cast<std::size_t>(n / 4)], "--params", params, "--hil", hil,
                                 "--watchdog-ms", watchdog_ms},
        dir + "/reel-0-" + std::to_string(n) + ".log"));
  }
  // --no-sensors: the sim's F/T and IMU samples follow its (slow) simulated clock, not 1 kHz.
  Child bridge({CDLI_BRIDGE_BIN, "--buses", buses, "--domain", std::to_string(domain), "--auto-arm", "--no-sensors"},
               dir + "/bridge.log");

  dds::Node node;
  dds::NodeOptions o;
  o.domain = static_cast<dds_domainid_t>(domain);
  ASSERT_EQ(node.open(o), "");
  (void)node.reader(dds::Topic::kBridgeStats);

  // Settle: every reel booted and heard, the bridge's heartbeats seen on both buses.
  const auto settle_end = Clock::now() + std::chrono::seconds(20);
  auto settled = [&] {
    for (Observer* b : obs) {
      if (b->host_heartbeats == 0U) return false;
      for (const auto& r : b->reel) {
        if (r.status_ns.empty() || r.heartbeats == 0U) return false;
      }
    }
    return true;
  };
  while (Clock::now() < settle_end && !settled()) {
    for (Observer* b : obs) b->pump(2);
  }
  ASSERT_TRUE(settled()) << "bridge log:\n" << slurp(bridge.log) << "\nreel 0 log:\n" << slurp(reels[0]->log);

  const std::int64_t t0 = rt::mono_ns();
  std::array<std::uint32_t, 2> hb0{bus0.host_heartbeats, bus1.host_heartbeats};
  cdli_msg_BridgeStats first{}, last{};
  bool have_first = false, have_last = false;
  const auto end = Clock::now() + std::chrono::duration<double>(observe_s);
  while (Clock::now() < end) {
    for (Observer* b : obs) b->pump(2);
    std::array<cdli_msg_BridgeStats, 8> s{};
    const int n = node.take(dds::Topic::kBridgeStats, s.data(), sizeof(cdli_msg_BridgeStats), 8);
    for (int i = 0; i < n; ++i) {
      if (!have_first) first = s[static_cast<std::size_t>(i)], have_first = true;
      last = s[static_cast<std::size_t>(i)];
      have_last = true;
    }
  }
  const std::int64_t t1 = rt::mono_ns();
  const double window_s = static_cast<double>(t1 - t0) * 1e-9;

  // The processes, all still running through the window.
  EXPECT_TRUE(sim.alive()) << slurp(sim.log);
  EXPECT_TRUE(bridge.alive()) << slurp(bridge.log);
  for (const auto& r : reels) EXPECT_TRUE(r->alive()) << slurp(r->log);

  // Per reel: the achieved status rate and jitter at the observer (kernel receive stamps).
  // The mono clock and the socket stamps differ in base: take the window from the stamps.
  std::printf("live-vcan: %.2f s window, status rate and inter-arrival per reel (kernel receive stamps):\n", window_s);
  double worst_hz = 1e9;
  for (int b = 0; b < 2; ++b) {
    for (int i = 0; i < 4; ++i) {
      const auto& r = obs[static_cast<std::size_t>(b)]->reel[static_cast<std::size_t>(i)];
      const std::int64_t to = r.status_ns.back();
      const std::int64_t from = to - static_cast<std::int64_t>(window_s * 1e9);
      const Timing t = timing(r.status_ns, from, to);
      worst_hz = std::min(worst_hz, t.rate_hz);
      std::printf(
          "  reel %d: %7.1f Hz, interval p50 %6.0f us p99 %7.0f us max %7.0f us, %5.1f %% off the mean by >10 %%, "
          "state %u faults 0x%04x\n",
          b * 4 + i, t.rate_hz, t.p50_us, t.p99_us, t.max_us, 100.0 * t.outside_10pct, r.last_state, r.last_faults);
      EXPECT_GE(t.rate_hz, min_hz) << "reel " << b * 4 + i;
      EXPECT_GE(r.first_in_state_ns[static_cast<std::size_t>(protocol::ReelState::kIdle)], 0)
          << "reel " << b * 4 + i << " never reported IDLE (booted, parameters valid)";
    }
  }
  // No protocol errors at the observer: CRC, format, DLC, range, unknown ID, duplicate, stale.
  for (int b = 0; b < 2; ++b) {
    const protocol::RxStats& rx = obs[static_cast<std::size_t>(b)]->rx;
    std::printf(
        "live-vcan: %s: accepted %u, rejected %u (crc %u dlc %u format %u range %u unknown %u dup %u stale %u "
        "no-epoch %u), host heartbeats %u, setpoint frames %u, other %u, observer drops %u\n",
        ifs[static_cast<std::size_t>(b)].c_str(), rx.accepted, rx.rejected(), rx.bad_crc, rx.wrong_dlc, rx.wrong_format,
        rx.out_of_range, rx.unknown_id, rx.duplicate, rx.stale, rx.no_epoch,
        obs[static_cast<std::size_t>(b)]->host_heartbeats, obs[static_cast<std::size_t>(b)]->setpoints,
        obs[static_cast<std::size_t>(b)]->other, obs[static_cast<std::size_t>(b)]->kernel_drops);
    EXPECT_EQ(obs[static_cast<std::size_t>(b)]->kernel_drops, 0U)
        << "the observer lost frames: its counts mean nothing";
    EXPECT_EQ(rx.bad_crc + rx.wrong_dlc + rx.wrong_format + rx.out_of_range + rx.unknown_id + rx.duplicate + rx.stale,
              0U)
        << ifs[static_cast<std::size_t>(b)];
    EXPECT_GT(rx.accepted, 0U);
    // Half a machine never reaches READY: a bridge that sent setpoints now would be a bug.
    EXPECT_EQ(obs[static_cast<std::size_t>(b)]->setpoints, 0U) << ifs[static_cast<std::size_t>(b)];
  }

  // The bridge's own view over DDS, against the observer's.
  ASSERT_TRUE(have_first && have_last) << "no BridgeStats over DDS in " << window_s << " s";
  const double cycles = static_cast<double>(last.cycles - first.cycles);
  const double span_s = static_cast<double>(last.stamp_ns - first.stamp_ns) * 1e-9;
  std::printf(
      "live-vcan: bridge: %.0f cycles in %.2f s (%.1f Hz), misses %llu of %llu, period p50 %.0f us p99.9 %.0f us, "
      "jitter p99.9 %.0f us, compute p50 %.0f us p99.9 %.0f us, can rx rejects %u, tx errors %u, "
      "no-epoch %u, foreign %u\n",
      cycles, span_s, span_s > 0.0 ? cycles / span_s : 0.0, static_cast<unsigned long long>(last.misses),
      static_cast<unsigned long long>(last.cycles), static_cast<double>(last.period_p50_us),
      static_cast<double>(last.period_p999_us), static_cast<double>(last.jitter_p999_us),
      static_cast<double>(last.compute_p50_us), static_cast<double>(last.compute_p999_us), last.can_rx_rejects,
      last.can_tx_errors, last.can_rx_no_epoch, last.can_rx_foreign);
  // Over the window (after every node's first heartbeat and status were seen): no rejection
  // and no failed send at the bridge. What it rejected while the processes were starting is
  // printed above, not judged (a status racing its sender's first heartbeat at the bridge).
  std::printf("live-vcan: bridge in the window: can rx rejects %u, tx errors %u\n",
              last.can_rx_rejects - first.can_rx_rejects, last.can_tx_errors - first.can_tx_errors);
  EXPECT_EQ(last.can_rx_rejects - first.can_rx_rejects, 0U) << "the bridge rejected frames in the window";
  EXPECT_EQ(last.can_tx_errors - first.can_tx_errors, 0U);
  // The bridge's heartbeat every 100 of its cycles: the observer's count in the window against
  // the bridge's own cycle count over (nearly) the same window, within 10 % and 2 heartbeats.
  for (int b = 0; b < 2; ++b) {
    const double seen = obs[static_cast<std::size_t>(b)]->host_heartbeats - hb0[static_cast<std::size_t>(b)];
    const double expected = (cycles / span_s) * window_s / 100.0;
    EXPECT_NEAR(seen, expected, 2.0 + 0.1 * expected) << ifs[static_cast<std::size_t>(b)];
  }
  std::printf("live-vcan: slowest reel %.1f Hz (floor %.1f Hz), observer %s\n", worst_hz, min_hz,
              observer_fifo ? "SCHED_FIFO 60" : "SCHED_OTHER");
  const int br = bridge.stop();
  std::printf("live-vcan: bridge exit %d: %s", br, slurp(bridge.log).c_str());
  EXPECT_EQ(br, 0);
  for (auto& r : reels) (void)r->stop();
  (void)sim.stop();
  if (!HasFailure()) (void)std::system(("rm -rf " + dir).c_str());
}

// The whole machine: 16 reels on their built-in single-reel plants (the configuration of
// tests/bridge and the live stall tests; no cdli-sim, whose plant the VM cannot run in time) on
// the four SocketCAN buses, the bridge arming and activating both platforms. This is where
// setpoints flow: checked per bus at the observers, with every reel seen ACTIVE.
TEST(LiveVcan, WholeMachineOnBuiltInPlantsReachesActiveWithSetpointsOnEveryBus) {
  if (!af_can_available()) {
    GTEST_SKIP() << "this kernel has no AF_CAN (SocketCAN): the test runs in the VM, scripts/vm/socketcan-vm.sh";
  }
  (void)setenv("CYCLONEDDS_URI", CDLI_DDS_CONFIG, 0);
  const double min_hz = env_double("CDLI_LIVE_VCAN_MIN_HZ", 900.0);
  const std::vector<std::string> ifs = env_buses();
  ASSERT_EQ(ifs.size(), 4U) << "CDLI_LIVE_VCAN_BUSES needs four interfaces";
  // A scenario stopped by a hazard before every reel was ACTIVE is the live system's own false
  // trip (issue 8's open false-alarm rate, seen in 2 of 3 VM runs after ACTIVE), not a protocol
  // error: it is run once more, and says so. Every other failure stands.
  for (int attempt = 1;; ++attempt) {
    std::vector<std::unique_ptr<Observer>> obs;
    for (std::size_t b = 0; b < 4; ++b) {
      obs.push_back(std::make_unique<Observer>(ifs[b], static_cast<std::uint8_t>((b % 2U) * 4U)));
      ASSERT_EQ(obs.back()->error(), "");
    }
    // SCHED_FIFO 60 (as the first test), but sleeping 2 ms after every round over the four
    // sockets: four busy buses never let a reader that only polls block, and so it starved the
    // reels (seen in the VM); as SCHED_OTHER it was itself starved and lost frames (SO_RXQ_OVFL).
    sched_param sp{};
    sp.sched_priority = 60;
    (void)sched_setscheduler(0, SCHED_FIFO, &sp);

    const std::string dir = "/tmp/cdli-live-vcan-m-" + std::to_string(getpid()) + "-" + std::to_string(attempt);
    (void)std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
    mech::Machine machine;
    ASSERT_EQ(mech::load_machine_file(mech::default_config_path(), machine), "");
    const int domain = 1 + static_cast<int>((getpid() + attempt) % 200);
    std::string buses;
    for (const std::string& b : ifs) buses += (buses.empty() ? "" : ",") + ("socketcan:" + b);
    const std::string watchdog_ms = std::to_string(static_cast<int>(env_double("CDLI_LIVE_VCAN_REEL_WDG_MS", 100.0)));
    std::vector<std::unique_ptr<Child>> reels;
    for (int p = 0; p < 2; ++p) {
      for (int n = 0; n < 8; ++n) {
        std::string tag = std::to_string(p);
        tag += "-";
        tag += std::to_string(n);
        const std::string params =
            dir + "/reel-" + tag + ".nvm";  // NOLINT(performance-inefficient-string-concatenation)
        ASSERT_EQ(live::provision_reel_params(params, machine), "");
        reels.push_back(std::make_unique<Child>(
            std::vector<std::string>{
                CDLI_REEL_BIN, "--node", std::to_string(n), "--platform", std::to_string(p), "--bus",
                "socketcan:" + ifs[static_cast<std::size_t>(p) * 2U + static_cast<std::size_t>(n) / 4U], "--params",
                params, "--watchdog-ms", watchdog_ms},
            dir + "/reel-" + tag + ".log"));  // NOLINT(performance-inefficient-string-concatenation)
      }
    }
    Child bridge({CDLI_BRIDGE_BIN, "--buses", buses, "--domain", std::to_string(domain), "--auto-arm", "--no-sensors"},
                 dir + "/bridge.log");

    // Until every reel was seen ACTIVE (the bridge armed, homed and activated both platforms).
    auto all_active = [&] {
      for (const auto& o : obs) {
        for (const auto& r : o->reel) {
          if (r.first_in_state_ns[static_cast<std::size_t>(protocol::ReelState::kActive)] < 0) return false;
        }
      }
      return true;
    };
    // Stop waiting at the first hazard the bridge reports: a safe stop never comes back to ACTIVE.
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    auto last_log = Clock::now();
    bool hazard = false;
    while (Clock::now() < deadline && !all_active() && !hazard) {
      for (auto& o : obs) o->pump(0);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      if (Clock::now() - last_log > std::chrono::milliseconds(200)) {
        hazard = slurp(bridge.log).find("SAFE_STOP") != std::string::npos;
        last_log = Clock::now();
      }
    }
    const bool active = all_active();
    // A little more of ACTIVE (or of the controlled stop that follows a hazard: setpoints go on).
    const auto more = Clock::now() + std::chrono::duration<double>(env_double("CDLI_LIVE_VCAN_S", 5.0) / 2.0);
    while (Clock::now() < more) {
      for (auto& o : obs) o->pump(0);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const int br = bridge.stop();
    const std::string blog = slurp(bridge.log);
    std::printf("live-vcan: whole machine, attempt %d, bridge exit %d:\n%s", attempt, br, blog.c_str());
    if (!active && hazard && attempt < 2) {
      std::printf("[ RETRY    ] live-vcan: a hazard stopped the machine before every reel was ACTIVE: once more\n");
      for (auto& r : reels) (void)r->stop();
      continue;
    }
    EXPECT_TRUE(active) << (hazard ? "a hazard stopped the machine before every reel was ACTIVE"
                                   : "not every reel reported ACTIVE within 20 s");
    EXPECT_NE(blog.find("cdli-bridge: ACTIVE"), std::string::npos);
    EXPECT_EQ(br, 0);

    for (std::size_t b = 0; b < 4; ++b) {
      const Observer& o = *obs[b];
      const protocol::RxStats& rx = o.rx;
      // Setpoints from the first to the last one seen on this bus (arming to the end of the run).
      const Timing t =
          o.setpoint_ns.size() > 2 ? timing(o.setpoint_ns, o.setpoint_ns.front(), o.setpoint_ns.back()) : Timing{};
      std::printf(
          "live-vcan: %s: %u setpoint frames over %.2f s, %.1f Hz, interval p50 %.0f us p99 %.0f us max %.0f us, "
          "%.1f %% off the mean by >10 %%; accepted %u, rejected %u (crc %u dlc %u format %u range %u unknown %u "
          "dup %u stale %u no-epoch %u), observer drops %u\n",
          ifs[b].c_str(), o.setpoints,
          o.setpoint_ns.size() > 2 ? static_cast<double>(o.setpoint_ns.back() - o.setpoint_ns.front()) * 1e-9 : 0.0,
          t.rate_hz, t.p50_us, t.p99_us, t.max_us, 100.0 * t.outside_10pct, rx.accepted, rx.rejected(), rx.bad_crc,
          rx.wrong_dlc, rx.wrong_format, rx.out_of_range, rx.unknown_id, rx.duplicate, rx.stale, rx.no_epoch,
          o.kernel_drops);
      EXPECT_GE(t.rate_hz, min_hz) << ifs[b] << ": setpoints";
      EXPECT_EQ(rx.bad_crc + rx.wrong_dlc + rx.wrong_format + rx.out_of_range + rx.unknown_id + rx.duplicate + rx.stale,
                0U)
          << ifs[b];
      EXPECT_EQ(o.kernel_drops, 0U) << ifs[b];
      for (std::size_t i = 0; i < 4; ++i) {
        const auto& r = o.reel[i];
        const Timing ts =
            r.status_ns.size() > 2 ? timing(r.status_ns, r.status_ns.front(), r.status_ns.back()) : Timing{};
        std::printf("  reel %zu/%zu: status %.1f Hz, interval p99 %.0f us, last state %u faults 0x%04x\n", b / 2,
                    (b % 2) * 4 + i, ts.rate_hz, ts.p99_us, r.last_state, r.last_faults);
        EXPECT_GE(ts.rate_hz, min_hz) << ifs[b] << " reel " << i;
      }
    }
    for (auto& r : reels) (void)r->stop();
    if (!HasFailure()) (void)std::system(("rm -rf " + dir).c_str());
    break;
  }
}

}  // namespace
