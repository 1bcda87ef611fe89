// SPDX-License-Identifier: Apache-2.0
// cdli-dashboard: the operator's safety page (docs/dashboard.md). A DDS subscriber (PlatformState,
// ReelStates, SafetyEvent, BridgeStats, Geometry, CommandReply, the VEM's contact sets) and an
// HTTP server (Debian's cpp-httplib) that serves the bundled page, pushes the state at 25 Hz
// over Server-Sent Events and takes commands. E-stop needs no login and also goes out as the
// CAN e-stop broadcast on every --can port; arming commands need the operator token and are
// signed here with the authority code the bridge verifies.
#include <sched.h>
#include <sys/random.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ContactSet.h"
#include "can/can_backends.hpp"
#include "cdli/dashboard/api.hpp"
#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"
#include "cdli/haptics/contact_dds.hpp"
#include "cdli/protocol/protocol.hpp"
// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen (a parameter name there).
#include <httplib.h>

namespace {

using namespace cdli;

std::atomic<bool> g_stop{false};
constexpr int kMaxStreams = 8;

void on_signal(int) {
  g_stop = true;
}

std::int64_t mono_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::int64_t realtime_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::uint64_t random_u64() {
  std::uint64_t r = 0;
  if (getrandom(&r, sizeof(r), 0) != static_cast<ssize_t>(sizeof(r))) {
    r = static_cast<std::uint64_t>(realtime_ns()) ^ static_cast<std::uint64_t>(mono_ns() << 17U);
  }
  // JavaScript numbers carry 53 bits exactly; the nonce is echoed to the page.
  return (r & ((1ULL << 53U) - 1ULL)) | 1ULL;
}

struct Options {
  std::string bind{"127.0.0.1"};
  int port{8080};
  bool allow_remote{false};
  std::string token_path;
  bool token_given{false};
  std::string machine{"default"};
  std::uint32_t domain{0};
  std::vector<std::string> can;
  std::string web_dir{CDLI_DASHBOARD_WEB_DIR};
  double rate_hz{25.0};
  int fifo{10};
};

int usage(const char* why) {
  std::fprintf(
      stderr,
      "cdli-dashboard: %s\n"
      "usage: cdli-dashboard [--bind ADDR] [--port N] [--allow-remote] [--token FILE]\n"
      "                      [--machine NAME] [--domain N] [--can SPEC]... [--web DIR] [--rate-hz HZ] [--fifo PRIO]\n"
      "  --bind ADDR     listen address (default 127.0.0.1); a non-loopback one needs --allow-remote\n"
      "                  and --token\n"
      "  --port N        TCP port (default 8080; 0 picks a free one, printed at start)\n"
      "  --token FILE    operator token (created 0600 at first start and printed once;\n"
      "                  default $HOME/.config/cdli/operator.token)\n"
      "  --can SPEC      a CAN port to the machine (udp:239.255.0.1:47300, socketcan:can0), up to 4:\n"
      "                  the e-stop button also sends the CAN e-stop broadcast there itself\n"
      "  --rate-hz HZ    state push rate over Server-Sent Events, 20..30 (default 25)\n"
      "  --fifo PRIO     SCHED_FIFO priority of the whole process when permitted (default 10, 0: off),\n"
      "                  below the reels and the bridge, above builds and browsers: the e-stop path\n",
      why);
  return 2;
}

// The dashboard's own CAN e-stop sender: every port, at once on the click, then repeated at
// 20 Hz for 0.5 s (the protocol's rate for an active stop; bounded, so that a later clear works).
class CanEStop {
 public:
  std::string open(const std::vector<std::string>& specs) {
    for (const std::string& s : specs) {
      can::OpenResult r = can::open_port(s);
      if (!r.port) return "--can " + s + ": " + r.error;
      ports_.push_back(std::move(r.port));
    }
    epoch_ = static_cast<std::uint16_t>((random_u64() & 0xFFFEU) | 1U);
    if (!ports_.empty()) thread_ = std::thread([this] { loop(); });
    return {};
  }
  ~CanEStop() {
    stop_ = true;
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  [[nodiscard]] bool enabled() const { return !ports_.empty(); }
  // Sends now (from the HTTP thread) and arms the repeats. Returns the frames sent.
  int trigger() {
    std::lock_guard<std::mutex> lk(mu_);
    repeat_until_ns_ = mono_ns() + 500'000'000LL;
    const int n = send_locked();
    cv_.notify_all();
    return n;
  }

 private:
  int send_locked() {
    protocol::EStop m{};
    m.sender = static_cast<std::uint8_t>(protocol::Sender::kDashboard);
    m.reason = 1U;  // operator
    m.platform_mask = 0xFFU;
    m.epoch = epoch_;
    m.seq = seq_++;
    can::Frame f;
    if (!protocol::encode(m, 0U, epoch_, f).ok()) return 0;
    int sent = 0;
    for (auto& p : ports_) sent += p->send(f) == can::PortStatus::kOk ? 1 : 0;
    return sent;
  }
  void loop() {
    std::unique_lock<std::mutex> lk(mu_);
    while (!stop_) {
      (void)cv_.wait_for(lk, std::chrono::milliseconds(50));
      if (stop_) break;
      // Nothing is read: the kernel drops what the full receive queue cannot take, which costs
      // less than draining 16 kHz of status frames per bus here.
      if (mono_ns() < repeat_until_ns_) (void)send_locked();
    }
  }

  std::vector<std::unique_ptr<can::CanPort>> ports_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::int64_t repeat_until_ns_{0};
  std::uint16_t epoch_{1};
  std::uint8_t seq_{0};
};

// Replies of the bridge, by nonce, for the HTTP threads that wait on them.
class Replies {
 public:
  void put(const cdli_msg_CommandReply& r) {
    std::lock_guard<std::mutex> lk(mu_);
    got_[r.nonce] = r;
    while (got_.size() > 256U) got_.erase(got_.begin());
    cv_.notify_all();
  }
  bool wait(std::uint64_t nonce, int timeout_ms, cdli_msg_CommandReply& out) {
    std::unique_lock<std::mutex> lk(mu_);
    const bool ok = cv_.wait_for(lk, std::chrono::milliseconds(timeout_ms), [&] { return got_.count(nonce) != 0U; });
    if (ok) {
      out = got_[nonce];
      got_.erase(nonce);
    }
    return ok;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::uint64_t, cdli_msg_CommandReply> got_;
};

std::string json_error(int http, const std::string& msg) {
  std::string esc;
  for (const char c : msg) {
    if (c == '"' || c == '\\') esc += '\\';
    if (static_cast<unsigned char>(c) >= 0x20U) esc += c;
  }
  return "{\"ok\":false,\"http\":" + std::to_string(http) + ",\"error\":\"" + esc + "\"}";
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  if (const char* home = std::getenv("HOME")) opt.token_path = std::string(home) + "/.config/cdli/operator.token";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "--allow-remote") {
      opt.allow_remote = true;
    } else if (a == "--bind" && v) {
      opt.bind = argv[++i];
    } else if (a == "--port" && v) {
      char* end = nullptr;
      const long p = std::strtol(argv[++i], &end, 10);
      if (end == nullptr || *end != '\0' || p < 0 || p > 65535) return usage("--port must be 0..65535");
      opt.port = static_cast<int>(p);
    } else if (a == "--token" && v) {
      opt.token_path = argv[++i];
      opt.token_given = true;
    } else if (a == "--machine" && v) {
      opt.machine = argv[++i];
    } else if (a == "--domain" && v) {
      char* end = nullptr;
      const unsigned long d = std::strtoul(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || d > 230UL) return usage("--domain must be 0..230");
      opt.domain = static_cast<std::uint32_t>(d);
    } else if (a == "--can" && v) {
      if (opt.can.size() >= 4U) return usage("at most 4 --can ports");
      opt.can.emplace_back(argv[++i]);
    } else if (a == "--web" && v) {
      opt.web_dir = argv[++i];
    } else if (a == "--fifo" && v) {
      char* end = nullptr;
      const long f = std::strtol(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || f < 0 || f > 49) return usage("--fifo must be 0..49 (the reels run at 50)");
      opt.fifo = static_cast<int>(f);
    } else if (a == "--rate-hz" && v) {
      char* end = nullptr;
      opt.rate_hz = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0') return usage("--rate-hz must be a number");
      if (!(opt.rate_hz >= 20.0 && opt.rate_hz <= 30.0)) return usage("--rate-hz must be 20..30");
    } else {
      return usage(("unknown option or missing value: " + a).c_str());
    }
  }
  if (opt.token_path.empty()) return usage("no --token FILE and no $HOME for the default");

  // The e-stop path must not wait behind a compiler or a browser on the same machine: the whole
  // process (every thread it starts inherits the policy) runs SCHED_FIFO when permitted. It
  // sleeps or blocks on sockets in every loop, so it never holds a CPU.
  bool fifo = false;
  if (opt.fifo > 0) {
    sched_param sp{};
    sp.sched_priority = opt.fifo;
    fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    if (!fifo) std::fprintf(stderr, "cdli-dashboard: SCHED_FIFO not permitted, running at the normal priority\n");
  }
  // The exposure rule first: a refused start leaves no token file behind.
  dashboard::BindPolicy bp;
  bp.address = opt.bind;
  bp.allow_remote = opt.allow_remote;
  bp.have_token = opt.token_given;
  const std::string be = dashboard::check_bind(bp);
  if (!be.empty()) {
    std::fprintf(stderr, "cdli-dashboard: %s\n", be.c_str());
    return 1;
  }
  dds::Token token{};
  bool created = false;
  const std::string te = dds::load_or_create_token(opt.token_path, token, created);
  if (!te.empty()) {
    std::fprintf(stderr, "cdli-dashboard: operator token %s: %s\n", opt.token_path.c_str(), te.c_str());
    return 1;
  }
  if (created) {
    std::printf("cdli-dashboard: new operator token (shown once; stored 0600 in %s):\n  %s\n", opt.token_path.c_str(),
                dds::to_hex(token.data(), token.size()).c_str());
  }

  dds::Node node;
  dds::NodeOptions no;
  no.domain = opt.domain;
  no.machine = opt.machine;
  std::string err = node.open(no);
  if (!err.empty()) {
    std::fprintf(stderr, "cdli-dashboard: DDS: %s\n", err.c_str());
    return 1;
  }
  const dds::Topic subs[] = {dds::Topic::kPlatformState, dds::Topic::kReelStates,  dds::Topic::kSafetyEvent,
                             dds::Topic::kCommandReply,  dds::Topic::kBridgeStats, dds::Topic::kGeometry};
  for (const dds::Topic t : subs) {
    if (node.reader(t) <= 0) {
      std::fprintf(stderr, "cdli-dashboard: DDS reader: %s\n", node.error().c_str());
      return 1;
    }
  }
  if (node.writer(dds::Topic::kCommand) <= 0 || node.writer(dds::Topic::kSafetyEvent) <= 0) {
    std::fprintf(stderr, "cdli-dashboard: DDS writer: %s\n", node.error().c_str());
    return 1;
  }
  // The VEM's liveliness: its contact sets (outside the machine partition, like the bridge).
  haptics::ContactDds contacts;
  std::string ce;
  const bool have_contacts = contacts.open(opt.domain, false, true, ce, opt.machine);
  if (!have_contacts) std::fprintf(stderr, "cdli-dashboard: VEM contact sets not watched: %s\n", ce.c_str());

  CanEStop can_estop;
  err = can_estop.open(opt.can);
  if (!err.empty()) {
    std::fprintf(stderr, "cdli-dashboard: %s\n", err.c_str());
    return 1;
  }

  std::mutex mu;  // guards snap, gate and DDS writes from the HTTP threads
  dashboard::Snapshot snap;
  dashboard::CommandGate gate(token);
  Replies replies;
  std::atomic<std::uint32_t> event_seq{0};

  std::thread dds_thread([&] {
    haptics::ContactInbox left(0U);
    haptics::ContactInbox right(1U);
    while (!g_stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      const std::int64_t now = mono_ns();
      const int vem = have_contacts ? contacts.poll(left, right) : 0;
      std::lock_guard<std::mutex> lk(mu);
      if (vem > 0) snap.vem_rx_ns = now;
      std::array<cdli_msg_PlatformState, 4> ps{};
      const int nps = node.take(dds::Topic::kPlatformState, ps.data(), sizeof(ps[0]), 4);
      for (int i = 0; i < nps; ++i) {
        const cdli_msg_PlatformState& s = ps[static_cast<std::size_t>(i)];
        if (s.platform > 1U) continue;
        snap.platform[s.platform] = s;
        snap.platform_rx_ns[s.platform] = now;
        ++snap.seq;
      }
      for (int k = 0; k < 8; ++k) {
        cdli_msg_ReelStates rs{};
        if (node.take(dds::Topic::kReelStates, &rs, sizeof(rs), 1) != 1) break;
        if (rs.platform <= 1U) {
          const std::size_t p = rs.platform;
          const std::uint32_t n = rs.reels._length < 8U ? rs.reels._length : 8U;
          for (std::uint32_t i = 0; i < n; ++i) snap.reels[p][i] = rs.reels._buffer[i];
          snap.reel_count[p] = n;
          snap.reels_head[p] = rs;
          snap.reels_head[p].reels = {};
          snap.reels_rx_ns[p] = now;
          ++snap.seq;
        }
        dds_sample_free(&rs, &cdli_msg_ReelStates_desc, DDS_FREE_CONTENTS);
      }
      std::array<cdli_msg_SafetyEvent, 16> ev{};
      const int nev = node.take(dds::Topic::kSafetyEvent, ev.data(), sizeof(ev[0]), 16);
      for (int i = 0; i < nev; ++i) {
        dashboard::add_event(snap, ev[static_cast<std::size_t>(i)], realtime_ns() / 1000000);
      }
      cdli_msg_BridgeStats bs{};
      while (node.take(dds::Topic::kBridgeStats, &bs, sizeof(bs), 1) == 1) {
        snap.stats = bs;
        snap.stats_rx_ns = now;
      }
      cdli_msg_Geometry g{};
      if (node.take(dds::Topic::kGeometry, &g, sizeof(g), 1) == 1) {
        snap.geometry = g;
        snap.have_geometry = true;
      }
      snap.bridge_alive_writers = node.alive_writers(dds::Topic::kPlatformState);
      std::array<cdli_msg_CommandReply, 8> rep{};
      const int nrep = node.take(dds::Topic::kCommandReply, rep.data(), sizeof(rep[0]), 8);
      for (int i = 0; i < nrep; ++i) replies.put(rep[static_cast<std::size_t>(i)]);
    }
  });

  httplib::Server svr;
  svr.new_task_queue = [] { return new httplib::ThreadPool(16); };
  svr.set_payload_max_length(dashboard::kMaxBodyBytes);
  // Every connection holds a pool thread: idle keep-alive connections are let go after 1 s and
  // the streams are capped, so that an E-STOP request always finds a free thread.
  svr.set_keep_alive_timeout(1);
  std::atomic<int> streams{0};
  if (!svr.set_mount_point("/", opt.web_dir)) {
    std::fprintf(stderr, "cdli-dashboard: the page's directory %s does not exist (build the dashboard-web target)\n",
                 opt.web_dir.c_str());
    g_stop = true;
    dds_thread.join();
    return 1;
  }
  svr.set_default_headers({{"Cache-Control", "no-store"}, {"X-Content-Type-Options", "nosniff"}});

  auto publish_estop_event = [&](const char* how) {
    cdli_msg_SafetyEvent e{};
    e.stamp_ns = mono_ns();
    e.seq = event_seq++;
    e.source = 2U;
    e.severity = 3U;
    e.platform = 255U;
    e.reel = 255U;
    e.code = 0U;
    (void)std::snprintf(e.text, sizeof(e.text), "operator e-stop from the dashboard (%s)", how);
    (void)node.write(dds::Topic::kSafetyEvent, &e);
  };
  // E-stop: CAN first (does not depend on the bridge), then the Command; never waits.
  auto do_estop = [&](httplib::Response& res) {
    const std::int64_t t_in_ns = realtime_ns();
    const int frames = can_estop.trigger();
    cdli_msg_Command c{};
    c.op = static_cast<std::uint8_t>(dds::CommandOp::kEStop);
    c.platform = 255U;
    c.node = 255U;
    c.source = 2U;
    c.nonce = random_u64();
    c.expiry_ns = realtime_ns() + dashboard::kMaxTtlNs;
    bool dds_ok = false;
    {
      std::lock_guard<std::mutex> lk(mu);
      dds_ok = node.write(dds::Topic::kCommand, &c);
    }
    publish_estop_event(frames > 0 ? "DDS and CAN" : "DDS");
    res.status = 200;
    // The handler's arrival time (Unix ms) lets a client see where a slow stop lost its time.
    res.set_content("{\"ok\":true,\"op\":\"estop\",\"dds\":" + std::string(dds_ok ? "true" : "false") +
                        ",\"can_frames\":" + std::to_string(frames) +
                        ",\"handled_unix_ms\":" + std::to_string(static_cast<double>(t_in_ns) * 1e-6) + "}",
                    "application/json");
  };

  svr.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
  svr.Post("/api/estop", [&](const httplib::Request&, httplib::Response& res) { do_estop(res); });

  svr.Post("/api/command", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string ct = req.get_header_value("Content-Type");
    if (ct.rfind("application/json", 0) != 0) {
      res.status = 415;
      res.set_content(json_error(415, "Content-Type must be application/json"), "application/json");
      return;
    }
    cdli_msg_Command c{};
    dashboard::ParseResult r;
    {
      std::lock_guard<std::mutex> lk(mu);
      r = gate.handle(req.body, realtime_ns(), random_u64(), c);
    }
    if (!r.ok()) {
      res.status = r.http;
      res.set_content(json_error(r.http, r.error), "application/json");
      return;
    }
    if (r.req.op == dds::CommandOp::kEStop) {
      do_estop(res);
      return;
    }
    bool written = false;
    {
      std::lock_guard<std::mutex> lk(mu);
      written = node.write(dds::Topic::kCommand, &c);
    }
    if (!written) {
      res.status = 503;
      res.set_content(json_error(503, "DDS write failed"), "application/json");
      return;
    }
    cdli_msg_CommandReply rep{};
    if (!replies.wait(c.nonce, 1000, rep)) {
      res.status = 504;
      res.set_content(json_error(504, "no reply from the bridge within 1 s (is it running?)"), "application/json");
      return;
    }
    std::string text(rep.text, strnlen(rep.text, sizeof(rep.text)));
    if (rep.accepted == 0U) {
      res.status = 409;
      res.set_content(json_error(409, "the bridge refused it: " + text), "application/json");
      return;
    }
    char buf[256];
    (void)std::snprintf(buf, sizeof(buf), "{\"ok\":true,\"op\":\"%s\",\"nonce\":%llu,\"value\":%.9g,\"text\":\"%s\"}",
                        dashboard::op_name(r.req.op), static_cast<unsigned long long>(c.nonce), rep.value,
                        text.c_str());
    res.set_content(buf, "application/json");
  });

  svr.Get("/api/state", [&](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lk(mu);
    res.set_content(dashboard::state_json(snap, mono_ns(), can_estop.enabled()), "application/json");
  });
  svr.Get("/api/geometry", [&](const httplib::Request&, httplib::Response& res) {
    std::lock_guard<std::mutex> lk(mu);
    res.set_content(dashboard::geometry_json(snap), "application/json");
  });
  const auto period = std::chrono::microseconds(static_cast<std::int64_t>(1e6 / opt.rate_hz));
  svr.Get("/api/stream", [&](const httplib::Request&, httplib::Response& res) {
    if (streams.load() >= kMaxStreams) {
      res.status = 503;
      res.set_content(json_error(503, "too many open pages (at most 8 streams)"), "application/json");
      return;
    }
    auto next = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    ++streams;
    res.set_chunked_content_provider(
        "text/event-stream",
        [&, next](std::size_t, httplib::DataSink& sink) {
          if (g_stop) return false;
          std::this_thread::sleep_until(*next);
          *next += period;
          if (*next < std::chrono::steady_clock::now()) *next = std::chrono::steady_clock::now() + period;
          std::string msg;
          {
            std::lock_guard<std::mutex> lk(mu);
            msg = "data: " + dashboard::state_json(snap, mono_ns(), can_estop.enabled()) + "\n\n";
          }
          return sink.write(msg.data(), msg.size());
        },
        [&](bool) { --streams; });
  });
  svr.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.body.empty()) {
      const char* what = res.status == 413 ? "request body too large" : res.status == 404 ? "not found" : "bad request";
      res.set_content(json_error(res.status, what), "application/json");
    }
  });

  (void)std::signal(SIGINT, on_signal);
  (void)std::signal(SIGTERM, on_signal);
  int port = opt.port;
  if (port == 0) {
    port = svr.bind_to_any_port(opt.bind);
  } else if (!svr.bind_to_port(opt.bind, port)) {
    port = -1;
  }
  if (port < 0) {
    std::fprintf(stderr, "cdli-dashboard: cannot listen on %s:%d (in use, or not an address of this machine)\n",
                 opt.bind.c_str(), opt.port);
    g_stop = true;
    dds_thread.join();
    return 1;
  }
  std::printf("cdli-dashboard: http://%s:%d/ (partition %s%s%s)\n", opt.bind.c_str(), port, node.partition().c_str(),
              can_estop.enabled() ? ", CAN e-stop on" : "", fifo ? ", SCHED_FIFO" : "");
  std::fflush(stdout);
  std::thread watcher([&] {
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    svr.stop();
  });
  (void)svr.listen_after_bind();
  g_stop = true;
  watcher.join();
  dds_thread.join();
  return 0;
}
