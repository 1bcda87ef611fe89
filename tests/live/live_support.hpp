// SPDX-License-Identifier: Apache-2.0
#pragma once
// The live tests' harness: a cdli-launch run in a directory of its own (its pids file, its
// logs), an observer of the SafetyEvents on the run's DDS domain, and an observer of one CAN bus
// that learns each reel's epoch from its heartbeat and checks every status frame's CRC and seq
// (independent of the bridge).
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "Machine.h"
#include "can/can_backends.hpp"
#include "cdli/dds/node.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"
#include "cdli/rt/periodic.hpp"

extern char** environ;

namespace cdli::live_test {

using Clock = std::chrono::steady_clock;

template <typename Pred>
bool wait_for(Pred p, int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < end) {
    if (p()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return p();
}

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The observers time what they see: run the test's thread as a real-time one when permitted
// (SCHED_FIFO 60: above the reels' 50, below the sim's 70 and the bridge's 80), so that a loaded
// machine does not stamp the frames late. It sleeps between polls, so it never starves anyone.
inline bool observer_realtime() {
  sched_param sp{};
  sp.sched_priority = 60;
  return sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
}

inline bool alive(pid_t p) {
  return p > 0 && ::kill(p, 0) == 0;
}

// One cdli-launch run. The launcher's own port, HIL instance and DDS domain derive from this
// test process, so that concurrent test binaries never share them.
class Launch {
 public:
  Launch(const std::string& tag, std::vector<std::string> extra) {
    static int n = 0;
    ++n;
    const int id = static_cast<int>(getpid() % 1000) * 8 + n;
    dir_ = "/tmp/cdli-live-test-" + std::to_string(getpid()) + "-" + tag;
    domain_ = 1 + (id % 200);
    udp_base_ = 30000 + (id % 2500) * 4;
    std::vector<std::string> args{CDLI_LAUNCH_BIN,
                                  "--run-dir",
                                  dir_,
                                  "--udp-base",
                                  std::to_string(udp_base_),
                                  "--hil",
                                  "t" + std::to_string(getpid()) + tag,
                                  "--domain",
                                  std::to_string(domain_),
                                  "--status-every-s",
                                  "0",
                                  "--no-dashboard"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::string cmd;
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    (void)std::system(("rm -rf " + dir_ + " && mkdir -p " + dir_).c_str());
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    const std::string out = dir_ + "/launch.out";
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    // The launcher starts as a normal process even from a real-time observer thread (its
    // children choose their own scheduling).
    posix_spawnattr_t at;
    posix_spawnattr_init(&at);
    sched_param sp{};
    sp.sched_priority = 0;
    posix_spawnattr_setschedpolicy(&at, SCHED_OTHER);
    posix_spawnattr_setschedparam(&at, &sp);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSCHEDULER);
    if (posix_spawn(&pid_, argv[0], &fa, &at, argv.data(), environ) != 0) pid_ = -1;
    posix_spawnattr_destroy(&at);
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Launch() {
    if (pid_ > 0) {
      (void)::kill(pid_, SIGKILL);
      (void)waitpid(pid_, nullptr, 0);
    }
  }
  Launch(const Launch&) = delete;
  Launch& operator=(const Launch&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] int domain() const { return domain_; }
  [[nodiscard]] std::string bus(int b) const { return "udp:239.255.0.1:" + std::to_string(udp_base_ + b); }
  [[nodiscard]] std::string log(const std::string& name) const { return slurp(dir_ + "/" + name); }
  [[nodiscard]] bool bridge_says(const std::string& text) const {
    return log("bridge.log").find(text) != std::string::npos;
  }
  // name -> pid from the launcher's pids file.
  [[nodiscard]] std::map<std::string, pid_t> pids() const {
    std::map<std::string, pid_t> m;
    std::istringstream in(slurp(dir_ + "/pids"));
    std::string name;
    long pid = 0;
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      if (ls >> name >> pid) m[name] = static_cast<pid_t>(pid);
    }
    return m;
  }
  bool started(int timeout_ms) {
    return wait_for([&] { return log("launch.out").find("processes started") != std::string::npos; }, timeout_ms);
  }
  // SIGINT and wait for the launcher's exit (its teardown); returns its exit status.
  int stop(int timeout_ms) {
    if (pid_ <= 0) return -1;
    (void)::kill(pid_, SIGINT);
    int st = 0;
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (Clock::now() < end) {
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -2;
  }
  void forget() { pid_ = -1; }

 private:
  std::string dir_;
  int domain_{0};
  int udp_base_{0};
  pid_t pid_{-1};
};

// The bridge's SafetyEvents on the run's domain (reliable, transient-local: none is missed).
class SafetyListener {
 public:
  explicit SafetyListener(int domain) {
    dds::NodeOptions o;
    o.domain = static_cast<dds_domainid_t>(domain);
    error_ = node_.open(o);
    if (error_.empty()) (void)node_.reader(dds::Topic::kSafetyEvent);
  }
  [[nodiscard]] const std::string& error() const { return error_; }
  void poll() {
    std::array<cdli_msg_SafetyEvent, 16> ev{};
    int n = 0;
    while ((n = node_.take(dds::Topic::kSafetyEvent, ev.data(), sizeof(cdli_msg_SafetyEvent), 16)) > 0) {
      for (int i = 0; i < n; ++i) events_.push_back(ev[static_cast<std::size_t>(i)]);
    }
  }
  // The first event at or after `from_ns` on `platform` whose code has `bits`; nullptr if none.
  const cdli_msg_SafetyEvent* first(std::uint16_t bits, int platform, std::int64_t from_ns) {
    poll();
    for (const auto& e : events_) {
      if (e.stamp_ns >= from_ns && (e.code & bits) != 0U && (platform < 0 || e.platform == platform)) return &e;
    }
    return nullptr;
  }
  [[nodiscard]] std::size_t count_since(std::int64_t from_ns) {
    poll();
    std::size_t c = 0;
    for (const auto& e : events_) c += e.stamp_ns >= from_ns ? 1U : 0U;
    return c;
  }

 private:
  dds::Node node_;
  std::string error_;
  std::vector<cdli_msg_SafetyEvent> events_;
};

// One bus: per reel slot (node - first_node), its newest status and when a state was first seen.
class BusListener {
 public:
  BusListener(const std::string& bus, int first_node) : first_(first_node) {
    auto o = can::open_port(bus);
    port_ = std::move(o.port);
  }
  [[nodiscard]] bool ok() const { return port_ != nullptr; }
  void pump() {
    can::Frame f;
    while (port_->receive(f) == can::PortStatus::kOk) {
      std::uint8_t node = 0;
      const auto lo = static_cast<std::uint32_t>(first_);
      if (f.id >= 0x600U + lo && f.id < 0x604U + lo) {
        protocol::NodeHeartbeat hb{};
        if (protocol::receive(f, hb_[f.id - 0x600U - lo], rx_, hb, node)) {
          (void)st_[f.id - 0x600U - lo].announce_epoch(hb.epoch);
        }
      } else if (f.id >= 0x100U + lo && f.id < 0x104U + lo) {
        protocol::ReelStatus st{};
        const std::size_t i = f.id - 0x100U - lo;
        if (protocol::receive(f, st_[i], rx_, st, node)) {
          last_[i] = st;
          seen_[i] = true;
          const std::int64_t now = rt::mono_ns();
          last_ns_[i] = now;
          if (first_in_state_[i][st.state & 7U] < 0) first_in_state_[i][st.state & 7U] = now;
          if (st.state == static_cast<std::uint8_t>(protocol::ReelState::kActive) && since_reset_[i] > 0U) {
            active_after_first_[i] = true;
          }
          ++since_reset_[i];
        }
      }
    }
  }
  [[nodiscard]] bool seen(int i) const { return seen_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const protocol::ReelStatus& status(int i) const { return last_[static_cast<std::size_t>(i)]; }
  // When slot i first reported `state` (mono ns), -1 if never.
  [[nodiscard]] std::int64_t first_in(int i, protocol::ReelState s) const {
    return first_in_state_[static_cast<std::size_t>(i)][static_cast<std::size_t>(s)];
  }
  void reset_states() {
    for (auto& a : first_in_state_) a.fill(-1);
    since_reset_.fill(0U);
    active_after_first_.fill(false);
  }
  // An ACTIVE status after the first one since reset_states(). The first may have been computed
  // before a SIGSTOP that caught the process between its control task and its send, and leaves
  // only on SIGCONT; a reel that resumed tracking sends ACTIVE again after it.
  [[nodiscard]] bool active_after_first(int i) const { return active_after_first_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const protocol::RxStats& rx() const { return rx_; }

 private:
  int first_;
  std::unique_ptr<can::CanPort> port_;
  std::array<protocol::E2eStream, 4> hb_{};
  std::array<protocol::E2eStream, 4> st_{};
  protocol::RxStats rx_{};
  std::array<protocol::ReelStatus, 4> last_{};
  std::array<bool, 4> seen_{};
  std::array<std::int64_t, 4> last_ns_{};
  std::array<std::uint32_t, 4> since_reset_{};
  std::array<bool, 4> active_after_first_{};
  std::array<std::array<std::int64_t, 8>, 4> first_in_state_{{{-1, -1, -1, -1, -1, -1, -1, -1},
                                                              {-1, -1, -1, -1, -1, -1, -1, -1},
                                                              {-1, -1, -1, -1, -1, -1, -1, -1},
                                                              {-1, -1, -1, -1, -1, -1, -1, -1}}};
};

}  // namespace cdli::live_test
