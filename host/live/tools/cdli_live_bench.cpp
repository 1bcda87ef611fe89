// SPDX-License-Identifier: Apache-2.0
// cdli-live-bench: the live timing figures of issue 8 section 8 in one run. The bridge (the real
// cdli::bridge::Bridge, its 1 kHz thread and its DDS thread, as cdli-bridge runs them) against 16
// cdli-reel processes on their built-in plants on the four UDP buses, armed and activated, for
// --seconds; a contact-set publisher (the VEM's class, 200 Hz per foot) on DDS; and a CAN
// observer on the first bus of each platform. Printed at the end:
//   - the bridge's cycle compute time p50/p99/p99.9, period jitter p99.9, and the deadline
//     misses by the 5 % rule over the whole run (CycleStats, as BridgeStats publishes them);
//   - the CAN round trip: a TensionSetpoints frame (seq s) to the first ReelStatus of each reel of
//     that bus whose setpoint_seq is s, i.e. the status that reports that setpoint accepted.
//     Both times are kernel receive stamps (SO_TIMESTAMPNS) at the observer's own socket, so the
//     observer's scheduling does not enter; what enters is the bridge's send, the reel's wake-up,
//     its acceptance and its status send. Matching needs no protocol change: the status echoes
//     the setpoint's seq (8 bits, so a match older than 100 ms is dropped as ambiguous);
//   - the contact-set age at the 1 kHz thread (publication stamp to the take).
// The bridge is the operator too: it arms when READY, activates when ARMED, resets a finished
// controlled stop and, if reels are then latched, sends the operator's clear faults; every such
// step is counted in the report (a false alarm on this machine stops a platform: issue 8's rate).
//   cdli-live-bench [--seconds S] [--udp-base PORT] [--domain N] [--dds-poll-ms N] [--json FILE]
#include <fcntl.h>
#include <linux/can.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "ContactSet.h"
#include "can/udp_socket.hpp"
#include "cdli/bridge/bridge.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/live/provision.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"
#include "cdli/rt/periodic.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using cdli::control::HostState;
namespace protocol = cdli::protocol;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

constexpr std::uint16_t kBridgeEpoch = 0x5A5BU;  // fixed, so the observer can decode its setpoints

struct Args {
  double seconds{60.0};
  int udp_base{0};
  int domain{-1};
  int dds_poll_ms{0};
  std::string json;
  std::string config{CDLI_DEFAULT_CONFIG};
};

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    const bool v = i + 1 < argc;
    if (s == "--seconds" && v) {
      a.seconds = std::atof(argv[++i]);
    } else if (s == "--udp-base" && v) {
      a.udp_base = std::atoi(argv[++i]);
    } else if (s == "--domain" && v) {
      a.domain = std::atoi(argv[++i]);
    } else if (s == "--dds-poll-ms" && v) {
      a.dds_poll_ms = std::atoi(argv[++i]);
    } else if (s == "--json" && v) {
      a.json = argv[++i];
    } else if (s == "--config" && v) {
      a.config = argv[++i];
    } else {
      return false;
    }
  }
  return a.seconds >= 1.0 && a.seconds <= 3600.0 && (a.udp_base == 0 || (a.udp_base >= 1024 && a.udp_base <= 65000)) &&
         a.dds_poll_ms >= 0 && a.dds_poll_ms <= 100 && a.domain < 230;
}

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  argv.reserve(args.size() + 1U);
  for (const std::string& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

double pct(std::vector<double>& v, double q) {
  if (v.empty()) return NAN;
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1U), std::floor(q * static_cast<double>(v.size() - 1U))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

// The observer of one bus: its own multicast socket with kernel receive stamps.
struct BusObserver {
  int fd{-1};
  protocol::E2eStream setpoint_stream{};
  std::array<protocol::E2eStream, 16> hb_stream{};
  std::array<protocol::E2eStream, 16> st_stream{};
  protocol::RxStats rx{};
  std::array<std::int64_t, 256> sp_stamp_ns{};    // kernel stamp of the newest setpoint frame per seq
  std::array<int, 16> last_echo{};                // the setpoint seq each reel last reported
  std::array<std::int64_t, 16> last_status_ns{};  // per reel: gaps in its status stream on the wire
  std::uint64_t gaps_over_3ms{0};
  double max_gap_ms{0.0};
  std::vector<double> rtt_us;
  std::uint64_t setpoints{0}, statuses{0}, dropped{0};
};

bool open_observer(int port, BusObserver& o, std::string& err) {
  sockaddr_in g{};
  g.sin_family = AF_INET;
  g.sin_port = htons(static_cast<std::uint16_t>(port));
  g.sin_addr.s_addr = htonl(0xEFFF0001U);  // 239.255.0.1, the UDP bus's group
  int rcvbuf = 0;
  o.fd = cdli::can::detail::open_udp_rx_socket(g, &rcvbuf, &err);
  if (o.fd < 0) return false;
  const int on = 1;
  if (setsockopt(o.fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) != 0) {
    err = std::string("SO_TIMESTAMPNS: ") + std::strerror(errno);
    return false;
  }
  (void)o.setpoint_stream.announce_epoch(kBridgeEpoch);
  o.last_echo.fill(-1);
  o.rtt_us.reserve(1U << 20U);
  return true;
}

void observe(BusObserver& o, std::int64_t frame_ns, const cdli::can::Frame& f) {
  const protocol::Classified c = protocol::classify(f.id);
  std::uint8_t node = 0U;
  if (c.id == protocol::MsgId::TensionSetpoints) {
    protocol::TensionSetpoints sp{};
    if (protocol::receive(f, o.setpoint_stream, o.rx, sp, node)) {
      o.sp_stamp_ns[sp.seq] = frame_ns;
      ++o.setpoints;
    }
  } else if (c.id == protocol::MsgId::NodeHeartbeat && c.node < 16U) {
    protocol::NodeHeartbeat hb{};
    if (protocol::receive(f, o.hb_stream[c.node], o.rx, hb, node)) (void)o.st_stream[c.node].announce_epoch(hb.epoch);
  } else if (c.id == protocol::MsgId::ReelStatus && c.node < 16U) {
    protocol::ReelStatus st{};
    if (!protocol::receive(f, o.st_stream[c.node], o.rx, st, node)) return;
    ++o.statuses;
    // The reel-silent rule is 3 stale cycles at the bridge: a gap over 3 ms here is a reel that
    // was silent on the wire itself (kernel stamps), whatever the bridge did meanwhile.
    const std::int64_t prev = o.last_status_ns[c.node];
    o.last_status_ns[c.node] = frame_ns;
    if (prev > 0) {
      const double gap_ms = static_cast<double>(frame_ns - prev) * 1e-6;
      if (gap_ms > 3.0) ++o.gaps_over_3ms;
      o.max_gap_ms = std::max(o.max_gap_ms, gap_ms);
    }
    if (o.last_echo[c.node] == st.setpoint_seq) return;  // not the first status echoing it
    o.last_echo[c.node] = st.setpoint_seq;
    const std::int64_t sent = o.sp_stamp_ns[st.setpoint_seq];
    const std::int64_t rtt = frame_ns - sent;
    if (sent > 0 && rtt >= 0 && rtt < 100'000'000LL) o.rtt_us.push_back(static_cast<double>(rtt) * 1e-3);
  }
}

void drain(BusObserver& o) {
  for (int k = 0; k < 4096; ++k) {
    canfd_frame w{};
    std::array<char, 256> ctl{};
    iovec iov{&w, sizeof(w)};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = ctl.data();
    m.msg_controllen = ctl.size();
    const ssize_t n = recvmsg(o.fd, &m, MSG_DONTWAIT);
    if (n < 0) return;
    if (n != static_cast<ssize_t>(sizeof(w)) || w.len > 64U) {
      ++o.dropped;
      continue;
    }
    std::int64_t ns = 0;
    for (cmsghdr* h = CMSG_FIRSTHDR(&m); h != nullptr; h = CMSG_NXTHDR(&m, h)) {
      if (h->cmsg_level == SOL_SOCKET && h->cmsg_type == SO_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(h), sizeof(ts));
        ns = static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
      }
    }
    if (ns == 0) {
      ++o.dropped;
      continue;
    }
    cdli::can::Frame f;
    f.id = w.can_id & CAN_SFF_MASK;
    f.len = w.len;
    const unsigned fd_bit = (w.flags & 0x04U) != 0U ? static_cast<unsigned>(cdli::can::kFlagFd) : 0U;
    const unsigned brs_bit = (w.flags & CANFD_BRS) != 0U ? static_cast<unsigned>(cdli::can::kFlagBrs) : 0U;
    f.flags = static_cast<std::uint8_t>(fd_bit | brs_bit);
    std::memcpy(f.data, w.data, w.len);
    observe(o, ns, f);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse(argc, argv, a)) {
    std::fprintf(stderr,
                 "usage: cdli-live-bench [--seconds S (60)] [--udp-base PORT] [--domain N] [--dds-poll-ms N] "
                 "[--json FILE] [--config FILE]\n");
    return 2;
  }
  if (std::getenv("CYCLONEDDS_URI") == nullptr) (void)setenv("CYCLONEDDS_URI", CDLI_DDS_CONFIG, 1);
  const int base = a.udp_base != 0 ? a.udp_base : 52000 + static_cast<int>(getpid() % 3000) * 4;
  const int domain = a.domain >= 0 ? a.domain : 180 + static_cast<int>(getpid() % 40);
  (void)std::signal(SIGINT, on_signal);
  (void)std::signal(SIGTERM, on_signal);

  cdli::mech::Machine machine;
  const std::string merr = cdli::mech::load_machine_file(a.config, machine);
  if (!merr.empty()) {
    std::fprintf(stderr, "cdli-live-bench: %s\n", merr.c_str());
    return 1;
  }
  const std::string dir = "/tmp/cdli-live-bench-" + std::to_string(getpid());
  (void)mkdir(dir.c_str(), 0755);
  std::array<std::string, 4> buses;
  for (int b = 0; b < 4; ++b) buses[static_cast<std::size_t>(b)] = "udp:239.255.0.1:" + std::to_string(base + b);

  // The observers first, so that they see the reels' first heartbeats.
  std::array<BusObserver, 2> obs{};
  for (std::size_t i = 0; i < 2; ++i) {
    std::string err;
    if (!open_observer(base + static_cast<int>(i) * 2, obs[i], err)) {
      std::fprintf(stderr, "cdli-live-bench: observer on bus %zu: %s\n", i * 2U, err.c_str());
      return 1;
    }
  }
  std::atomic<bool> obs_stop{false};
  std::thread obs_thread([&] {
    std::array<pollfd, 2> p{pollfd{obs[0].fd, POLLIN, 0}, pollfd{obs[1].fd, POLLIN, 0}};
    while (!obs_stop.load()) {
      (void)poll(p.data(), p.size(), 20);
      for (BusObserver& o : obs) drain(o);
    }
  });

  std::array<pid_t, 16> reels{};
  auto stop_reels = [&] {
    for (pid_t& p : reels) {
      if (p > 0) (void)kill(p, SIGTERM);
    }
    for (pid_t& p : reels) {
      if (p > 0) (void)waitpid(p, nullptr, 0);
      p = 0;
    }
  };
  for (int p = 0; p < 2; ++p) {
    for (int n = 0; n < 8; ++n) {
      const std::string params = dir + "/reel-" + std::to_string(p) + "-" + std::to_string(n) + ".nvm";
      const std::string perr = cdli::live::provision_reel_params(params, machine);
      if (!perr.empty()) {
        std::fprintf(stderr, "cdli-live-bench: %s\n", perr.c_str());
        stop_reels();
        obs_stop = true;
        obs_thread.join();
        return 1;
      }
      const std::vector<std::string> args{
          CDLI_REEL_BIN,
          "--node",
          std::to_string(n),
          "--platform",
          std::to_string(p),
          "--bus",
          buses[(static_cast<std::size_t>(p) * 2U) + (static_cast<std::size_t>(n) / 4U)],
          "--params",
          params,
          "--watchdog-ms",
          "5000",
          "--run-for-s",
          std::to_string(static_cast<int>(a.seconds) + 60)};
      reels[(static_cast<std::size_t>(p) * 8U) + static_cast<std::size_t>(n)] =
          spawn(args, dir + "/reel-" + std::to_string(p) + "-" + std::to_string(n) + ".log");
    }
  }

  cdli::bridge::BridgeOptions opt;
  opt.config_path = a.config;
  opt.buses = buses;
  opt.machine = "bench-" + std::to_string(getpid());
  opt.domain = static_cast<std::uint32_t>(domain);
  opt.epoch = kBridgeEpoch;
  opt.control.require_sensors = false;  // no F/T or IMU node process on the built-in plants
  opt.dds_poll_ms = a.dds_poll_ms;
  cdli::bridge::Bridge br;
  const std::string berr = br.open(opt);
  if (!berr.empty()) {
    std::fprintf(stderr, "cdli-live-bench: bridge: %s\n", berr.c_str());
    stop_reels();
    obs_stop = true;
    obs_thread.join();
    return 1;
  }
  // The VEM side: the material table, then heartbeat contact sets for both feet at 200 Hz.
  std::atomic<bool> vem_stop{false};
  std::atomic<std::uint64_t> vem_written{0};
  std::thread vem([&] {
    cdli::haptics::ContactDds dds;
    std::string err;
    if (!dds.open(static_cast<dds_domainid_t>(domain), true, false, err, opt.machine)) {
      std::fprintf(stderr, "cdli-live-bench: contact publisher: %s\n", err.c_str());
      return;
    }
    (void)dds.wait_matched(0, 5000);
    cdli_haptics_msg_Material mat{1, 0, 1e5F, 300.0F, 0.0F, 0.6F, 0.5F, 0.3F};
    cdli_haptics_msg_MaterialTable table{1, {1, 1, &mat, false}};
    (void)dds.write(table);
    std::uint32_t seq = 0;
    auto next = Clock::now();
    while (!vem_stop.load()) {
      // 4.93 ms, not 5: a period that is no multiple of the bridge's 1 ms sweeps every phase
      // between the two clocks, so the hand-over's share is not one phase's constant.
      next += std::chrono::microseconds(4930);
      std::this_thread::sleep_until(next);
      ++seq;
      for (std::uint8_t f = 0; f < 2; ++f) {
        cdli_haptics_msg_ContactSet s{};
        s.foot = f;
        s.seq = seq;
        s.material_id = 1;
        s.stamp_ns = cdli::rt::mono_ns();
        if (dds.write(s)) vem_written.fetch_add(1);
      }
    }
  });

  br.start();
  const auto t0 = Clock::now();
  std::array<double, 7> state_s{};
  int arms = 0, activations = 0, resets = 0, clears = 0, hazards = 0;
  HostState last = HostState::kBoot;
  auto last_t = t0, last_op = t0;
  std::string first_hazard;
  double first_active_s = -1.0;
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const auto now = Clock::now();
    const HostState s = br.state();
    state_s[static_cast<std::size_t>(s)] += std::chrono::duration<double>(now - last_t).count();
    last_t = now;
    if (s == HostState::kActive && first_active_s < 0.0)
      first_active_s = std::chrono::duration<double>(now - t0).count();
    cdli::bridge::HazardEvent e;
    while (br.take_hazard(e)) {
      if (e.readmitted_reels != 0U) continue;  // a re-admission ends a silence: not a new hazard
      // Only what stops an armed platform: before arming the bits say "not heard yet".
      const auto hs = static_cast<HostState>(e.host_state);
      if (hs != HostState::kArmed && hs != HostState::kActive && hs != HostState::kSafeStop) continue;
      ++hazards;
      if (first_hazard.empty()) {
        char buf[160];
        (void)std::snprintf(buf, sizeof(buf), "platform %u hazards 0x%04x at %.2f s: %s", e.platform, e.hazards,
                            std::chrono::duration<double>(now - t0).count(), e.text.data());
        first_hazard = buf;
      }
    }
    // The operator: one action per state, repeated at most every 500 ms.
    if (s != last || now - last_op > std::chrono::milliseconds(500)) {
      last_op = now;
      if (s == HostState::kReady) {
        arms += br.request(cdli::bridge::RtOp::kArm) ? 1 : 0;
      } else if (s == HostState::kArmed) {
        activations += br.request(cdli::bridge::RtOp::kActivate) ? 1 : 0;
      } else if (s == HostState::kSafeStop) {
        resets += br.request(cdli::bridge::RtOp::kReset) ? 1 : 0;
      } else if (s == HostState::kSelfTest && br.latched() != 0U) {
        clears += br.request(cdli::bridge::RtOp::kClearFaults) ? 1 : 0;
      }
    }
    last = s;
    if (std::chrono::duration<double>(now - t0).count() >= a.seconds) break;
  }
  const double run_s = std::chrono::duration<double>(Clock::now() - t0).count();
  br.stop();
  cdli::rt::CycleSummary cs;
  const bool have_cs = br.stats(cs);
  cdli::rt::LatencySummary age, handover;
  const bool have_age = br.contact_age(age);
  const bool have_handover = br.contact_handover_age(handover);
  vem_stop = true;
  vem.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  obs_stop = true;
  obs_thread.join();
  stop_reels();

  std::vector<double> rtt;
  std::uint64_t sps = 0, sts = 0, rejected = 0, dropped = 0, gaps = 0;
  double max_gap_ms = 0.0;
  for (BusObserver& o : obs) {
    gaps += o.gaps_over_3ms;
    max_gap_ms = std::max(max_gap_ms, o.max_gap_ms);
    rtt.insert(rtt.end(), o.rtt_us.begin(), o.rtt_us.end());
    sps += o.setpoints;
    sts += o.statuses;
    rejected += o.rx.rejected() - o.rx.no_epoch;
    dropped += o.dropped;
    (void)close(o.fd);
  }
  const double within_1ms =
      rtt.empty()
          ? NAN
          : 100.0 * static_cast<double>(std::count_if(rtt.begin(), rtt.end(), [](double x) { return x <= 1000.0; })) /
                static_cast<double>(rtt.size());
  const double rtt_p50 = pct(rtt, 0.5), rtt_p99 = pct(rtt, 0.99), rtt_p999 = pct(rtt, 0.999);
  const cdli::rt::RtReport& rr = br.rt_report();

  std::printf(
      "live bench: %.1f s, the bridge (%s%s) with 16 cdli-reel on their built-in plants on 4 UDP buses, "
      "contact sets at 203 Hz per foot over DDS (%s)\n",
      run_s, rr.fifo ? "SCHED_FIFO 80" : "SCHED_OTHER", rr.memory_locked ? ", memory locked" : "",
      a.dds_poll_ms > 0 ? "1 ms poll" : "waitset");
  std::printf(
      "  states: ACTIVE %.1f s, ARMED %.1f s, READY %.1f s, SELF_TEST %.1f s, SAFE_STOP %.1f s; first ACTIVE at "
      "%.2f s; hazards while armed %d%s%s; operator steps: %d arm, %d activate, %d reset, %d clear faults\n",
      state_s[4], state_s[3], state_s[2], state_s[1], state_s[5], first_active_s, hazards,
      first_hazard.empty() ? "" : ", first: ", first_hazard.c_str(), arms, activations, resets, clears);
  if (have_cs) {
    std::printf(
        "  bridge cycle: compute p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us; period jitter p99.9 %.0f us; "
        "deadline misses (+-5 %%) %llu of %llu periods = %.3f %%; skipped deadlines %llu\n",
        cs.compute_p50_us, cs.compute_p99_us, cs.compute_p999_us, cs.compute_max_us, cs.jitter_p999_us,
        static_cast<unsigned long long>(cs.misses), static_cast<unsigned long long>(cs.cycles), 100.0 * cs.miss_rate(),
        static_cast<unsigned long long>(cs.skipped));
  } else {
    std::printf("  bridge cycle: no statistics\n");
  }
  std::printf(
      "  CAN round trip (setpoint frame seq s -> first status echoing setpoint_seq s, kernel stamps at an "
      "observer on buses L0 and R0): %zu samples, p50 %.0f us, p99 %.0f us, p99.9 %.0f us, within 1 cycle "
      "(<= 1 ms) %.2f %%; %llu setpoint and %llu status frames seen, %llu rejected, %llu unreadable\n",
      rtt.size(), rtt_p50, rtt_p99, rtt_p999, within_1ms, static_cast<unsigned long long>(sps),
      static_cast<unsigned long long>(sts), static_cast<unsigned long long>(rejected),
      static_cast<unsigned long long>(dropped));
  std::printf(
      "  reel status streams on the wire (the 8 reels of L0 and R0): %llu gaps longer than 3 ms (the "
      "bridge's reel-silent bound), longest %.1f ms\n",
      static_cast<unsigned long long>(gaps), max_gap_ms);
  if (have_handover) {
    std::printf(
        "  contact-set age at the DDS thread's hand-over (VEM stamp -> inbox): p50 %.0f us, p99 %.0f us, "
        "p99.9 %.0f us, max %.0f us, mean %.0f us\n",
        handover.p50_us, handover.p99_us, handover.p999_us, handover.max_us, handover.mean_us);
  }
  if (have_age) {
    std::printf(
        "  contact-set age at the 1 kHz thread (VEM stamp -> take): %llu sets, p50 %.0f us, p99 %.0f us, "
        "p99.9 %.0f us, max %.0f us, mean %.0f us (%llu published; DDS thread woken by data %llu times)\n",
        static_cast<unsigned long long>(age.count), age.p50_us, age.p99_us, age.p999_us, age.max_us, age.mean_us,
        static_cast<unsigned long long>(vem_written.load()), static_cast<unsigned long long>(br.dds_data_wakes()));
  }
  if (!a.json.empty()) {
    FILE* f = std::fopen(a.json.c_str(), "w");
    if (f != nullptr) {
      std::fprintf(f,
                   "{\"seconds\":%.1f,\"fifo\":%s,\"active_s\":%.2f,\"hazards\":%d,\"cycles\":%llu,\"misses\":%llu,"
                   "\"miss_rate\":%.6f,\"compute_p50_us\":%.0f,\"compute_p99_us\":%.0f,\"compute_p999_us\":%.0f,"
                   "\"jitter_p999_us\":%.0f,\"rtt_samples\":%zu,\"rtt_p50_us\":%.0f,\"rtt_p99_us\":%.0f,"
                   "\"rtt_within_1ms_pct\":%.3f,\"contact_age_p50_us\":%.0f,\"contact_age_p99_us\":%.0f,"
                   "\"handover_age_p50_us\":%.0f,\"handover_age_p99_us\":%.0f,\"status_gaps_over_3ms\":%llu}\n",
                   run_s, rr.fifo ? "true" : "false", state_s[4], hazards, static_cast<unsigned long long>(cs.cycles),
                   static_cast<unsigned long long>(cs.misses), cs.miss_rate(), cs.compute_p50_us, cs.compute_p99_us,
                   cs.compute_p999_us, cs.jitter_p999_us, rtt.size(), rtt_p50, rtt_p99, within_1ms, age.p50_us,
                   age.p99_us, handover.p50_us, handover.p99_us, static_cast<unsigned long long>(gaps));
      (void)std::fclose(f);
    }
  }
  const bool ok = have_cs && !rtt.empty();
  if (!ok) std::fprintf(stderr, "cdli-live-bench: incomplete run (logs in %s)\n", dir.c_str());
  return ok ? 0 : 1;
}
