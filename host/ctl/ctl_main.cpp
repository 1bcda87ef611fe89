// SPDX-License-Identifier: Apache-2.0
// cdli-ctl: the operator's terminal tool (docs/dashboard.md): the dashboard's operations over
// the same DDS topics, human-readable by default, --json for scripts. Exit codes:
//   0 done; 1 refused by the bridge (or the parameter service); 2 usage; 3 no bridge answered
//   within the timeout; 4 operator token missing or unreadable; 5 DDS could not start.
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdli/dashboard/api.hpp"
#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"

namespace {

using namespace cdli;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

enum Exit : int { kOk = 0, kRefused = 1, kUsage = 2, kNoBridge = 3, kNoToken = 4, kDds = 5 };

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

std::int64_t realtime_ns() {
  timespec ts{};
  (void)clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::uint64_t random_nonce() {
  std::uint64_t r = 0;
  if (getrandom(&r, sizeof(r), 0) != static_cast<ssize_t>(sizeof(r))) r = static_cast<std::uint64_t>(realtime_ns());
  return (r & ((1ULL << 53U) - 1ULL)) | 1ULL;
}

int usage(const char* why) {
  std::fprintf(stderr,
               "cdli-ctl: %s\n"
               "usage: cdli-ctl [--json] [--machine NAME] [--domain N] [--token FILE] [--timeout-s S] COMMAND\n"
               "  status                       both platforms and all 16 reels, as a table\n"
               "  watch [--count N]            the same, refreshed in place every 0.5 s (Ctrl-C ends it)\n"
               "  enable [--arm-only]          arm both platforms, then activate once armed (needs the token)\n"
               "  disable                      controlled stop (no token)\n"
               "  estop                        emergency stop (no token)\n"
               "  clear                        clear latched reel faults; arming is then enable (needs the token)\n"
               "  params get|set|save NODE NAME [VALUE]   a reel's parameter; NODE is L0..L7 or R0..R7\n"
               "  info                         firmware version, config hash, last reset cause and watchdog counters "
               "of every reel\n"
               "exit codes: 0 done, 1 refused, 2 usage, 3 no bridge answered, 4 no operator token, 5 DDS failed\n",
               why);
  return kUsage;
}

struct View {
  std::array<cdli_msg_PlatformState, 2> ps{};
  std::array<bool, 2> have_ps{};
  std::array<cdli_msg_ReelStates, 2> rh{};
  std::array<std::array<cdli_msg_ReelEntry, 8>, 2> reels{};
  std::array<std::uint32_t, 2> nreels{};
  cdli_msg_BridgeStats stats{};
  bool have_stats{false};
  cdli_msg_Geometry geometry{};
  bool have_geometry{false};

  void pump(dds::Node& node) {
    std::array<cdli_msg_PlatformState, 4> ps4{};
    const int n = node.take(dds::Topic::kPlatformState, ps4.data(), sizeof(ps4[0]), 4);
    for (int i = 0; i < n; ++i) {
      const cdli_msg_PlatformState& s = ps4[static_cast<std::size_t>(i)];
      if (s.platform > 1U) continue;
      ps[s.platform] = s;
      have_ps[s.platform] = true;
    }
    for (int k = 0; k < 8; ++k) {
      cdli_msg_ReelStates r{};
      if (node.take(dds::Topic::kReelStates, &r, sizeof(r), 1) != 1) break;
      if (r.platform <= 1U) {
        const std::uint32_t m = r.reels._length < 8U ? r.reels._length : 8U;
        for (std::uint32_t i = 0; i < m; ++i) reels[r.platform][i] = r.reels._buffer[i];
        nreels[r.platform] = m;
        rh[r.platform] = r;
        rh[r.platform].reels = {};
      }
      dds_sample_free(&r, &cdli_msg_ReelStates_desc, DDS_FREE_CONTENTS);
    }
    cdli_msg_BridgeStats bs{};
    while (node.take(dds::Topic::kBridgeStats, &bs, sizeof(bs), 1) == 1) {
      stats = bs;
      have_stats = true;
    }
    cdli_msg_Geometry g{};
    if (node.take(dds::Topic::kGeometry, &g, sizeof(g), 1) == 1) {
      geometry = g;
      have_geometry = true;
    }
  }
  [[nodiscard]] bool complete() const { return have_ps[0] && have_ps[1] && nreels[0] == 8U && nreels[1] == 8U; }
};

// The host state is the machine's (one state machine, both platforms carry it): the newest.
const char* machine_state_name(const View& v) {
  const int k = v.have_ps[1] && (!v.have_ps[0] || v.ps[1].stamp_ns > v.ps[0].stamp_ns) ? 1 : 0;
  return v.have_ps[static_cast<std::size_t>(k)]
             ? dashboard::host_state_name(v.ps[static_cast<std::size_t>(k)].host_state)
             : "UNKNOWN";
}

int reels_alive(const View& v, std::size_t p) {
  int n = 0;
  for (std::size_t i = 0; i < v.nreels[p]; ++i) n += v.reels[p][i].age_cycles <= dashboard::kReelLiveCycles ? 1 : 0;
  return n;
}

json reel_counters_json(const cdli_msg_ReelEntry& e) {
  return {{"host_timeouts", e.host_timeouts},
          {"period_misses", e.period_misses},
          {"rx_errors", e.reel_rx_errors},
          {"wdg_withheld", e.wdg_withheld},
          {"reset_cause", dashboard::reset_cause_name(e.reset_cause)},
          {"heartbeat_age_cycles", e.heartbeat_age_cycles}};
}

json view_json(const View& v) {
  json j;
  j["machine_state"] = machine_state_name(v);
  json plats = json::array();
  for (std::size_t p = 0; p < 2; ++p) {
    const cdli_msg_PlatformState& s = v.ps[p];
    const cdli_msg_ReelStates& rh = v.rh[p];
    const json buses = dashboard::bus_counts_json(rh);
    json o{{"platform", p},
           {"reel_summary", dashboard::reel_state_summary(v.reels[p].data(), v.nreels[p])},
           {"reels_alive", reels_alive(v, p)},
           {"stop_phase", s.stop_phase},
           {"p_m", {s.p_m.x, s.p_m.y, s.p_m.z}},
           {"otd_margin_N", s.otd_margin_N},
           {"hazards", s.hazards},
           {"buses", buses}};
    json reels = json::array();
    for (std::size_t i = 0; i < v.nreels[p]; ++i) {
      const cdli_msg_ReelEntry& e = v.reels[p][i];
      reels.push_back({{"node", e.node},
                       {"state", dashboard::reel_state_name(e.state)},
                       {"faults", dashboard::fault_names(e.faults)},
                       {"tension_N", e.tension_N},
                       {"setpoint_N", e.setpoint_N},
                       {"length_m", e.length_m},
                       {"age_cycles", e.age_cycles},
                       {"rx_rejects", e.rx_rejects},
                       {"watchdog", reel_counters_json(e)},
                       {"fw_version", e.fw_version},
                       {"config_hash", e.config_hash}});
    }
    o["reels"] = reels;
    plats.push_back(o);
  }
  j["platforms"] = plats;
  if (v.have_stats) {
    j["bridge"] = {{"cycles", v.stats.cycles},
                   {"misses", v.stats.misses},
                   {"compute_p50_us", v.stats.compute_p50_us},
                   {"compute_p999_us", v.stats.compute_p999_us},
                   {"jitter_p999_us", v.stats.jitter_p999_us},
                   {"can_tx_errors", v.stats.can_tx_errors},
                   {"can_rx_errors", v.stats.can_rx_rejects},
                   {"can_rx_no_epoch", v.stats.can_rx_no_epoch},
                   {"can_rx_foreign", v.stats.can_rx_foreign}};
  }
  return j;
}

void print_table(const View& v) {
  std::printf("machine: %s\n", machine_state_name(v));
  for (std::size_t p = 0; p < 2; ++p) {
    const cdli_msg_PlatformState& s = v.ps[p];
    const cdli_msg_ReelStates& rh = v.rh[p];
    std::printf("%s platform: %s, %d/8 alive  p = (%.3f, %.3f, %.3f) m  OTD margin %.1f N  hazards 0x%04x\n",
                p == 0 ? "left " : "right", dashboard::reel_state_summary(v.reels[p].data(), v.nreels[p]).c_str(),
                reels_alive(v, p), s.p_m.x, s.p_m.y, s.p_m.z, static_cast<double>(s.otd_margin_N), s.hazards);
    for (std::size_t b = 0; b < 2; ++b) {
      std::printf("  bus %c%zu: %u frames, %u errors (not errors: %u before a heartbeat, %u for others)\n",
                  p == 0 ? 'L' : 'R', b, rh.bus_rx_frames[b], rh.bus_rx_errors[b], rh.bus_rx_no_epoch[b],
                  rh.bus_rx_foreign[b]);
    }
    std::printf("  reel  state       tension N  setpoint N  length m  age  host-to  late  rx-err  faults\n");
    for (std::size_t i = 0; i < v.nreels[p]; ++i) {
      const cdli_msg_ReelEntry& e = v.reels[p][i];
      std::printf("  %c%u    %-10s  %9.1f  %10.1f  %8.3f  %3u  %7u  %4u  %6u  %s\n", p == 0 ? 'L' : 'R', e.node,
                  dashboard::reel_state_name(e.state), static_cast<double>(e.tension_N),
                  static_cast<double>(e.setpoint_N), static_cast<double>(e.length_m), e.age_cycles, e.host_timeouts,
                  e.period_misses, e.reel_rx_errors, dashboard::fault_names(e.faults).c_str());
    }
  }
  if (v.have_stats) {
    std::printf("bridge: %llu cycles, %llu deadline misses, compute p50 %.0f us p99.9 %.0f us, jitter p99.9 %.0f us\n",
                static_cast<unsigned long long>(v.stats.cycles), static_cast<unsigned long long>(v.stats.misses),
                static_cast<double>(v.stats.compute_p50_us), static_cast<double>(v.stats.compute_p999_us),
                static_cast<double>(v.stats.jitter_p999_us));
    std::printf("bridge CAN: %u tx errors, %u rx errors (not errors: %u before a heartbeat, %u for others)\n",
                v.stats.can_tx_errors, v.stats.can_rx_rejects, v.stats.can_rx_no_epoch, v.stats.can_rx_foreign);
  }
}

bool collect(dds::Node& node, View& v, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end && g_stop == 0) {
    v.pump(node);
    if (v.complete()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return v.complete();
}

struct Outcome {
  int code{kOk};
  std::string text;
  double value{0.0};
};

// Waits for the bridge's Command reader, writes, and waits for the reply with our nonce.
Outcome send_command(dds::Node& node, cdli_msg_Command& c, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (node.matched(dds::Topic::kCommand) <= 0) {
    if (Clock::now() > end) return {kNoBridge, "no bridge is listening for commands", 0.0};
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // The reply reader must be matched too, or the reliable reply is lost.
  while (node.alive_writers(dds::Topic::kCommandReply) <= 0 && node.matched(dds::Topic::kCommandReply) <= 0) {
    if (Clock::now() > end) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!node.write(dds::Topic::kCommand, &c)) return {kDds, "DDS write failed: " + node.error(), 0.0};
  while (Clock::now() < end) {
    std::array<cdli_msg_CommandReply, 8> rep{};
    const int n = node.take(dds::Topic::kCommandReply, rep.data(), sizeof(rep[0]), 8);
    for (int i = 0; i < n; ++i) {
      const cdli_msg_CommandReply& r = rep[static_cast<std::size_t>(i)];
      if (r.nonce != c.nonce) continue;
      std::string t(r.text, strnlen(r.text, sizeof(r.text)));
      return {r.accepted != 0U ? kOk : kRefused, t, r.value};
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return {kNoBridge, "no reply from the bridge", 0.0};
}

bool parse_node(const std::string& s, std::uint8_t& platform, std::uint8_t& node) {
  if (s.size() != 2U || (s[0] != 'L' && s[0] != 'R' && s[0] != 'l' && s[0] != 'r') || s[1] < '0' || s[1] > '7') {
    return false;
  }
  platform = (s[0] == 'L' || s[0] == 'l') ? 0U : 1U;
  node = static_cast<std::uint8_t>(s[1] - '0');
  return true;
}

int report(bool as_json, const char* op, const Outcome& o, bool with_value) {
  if (as_json) {
    json j{{"op", op}, {"ok", o.code == kOk}, {"exit", o.code}, {"text", o.text}};
    if (with_value) j["value"] = o.value;
    std::printf("%s\n", j.dump().c_str());
  } else if (o.code == kOk) {
    if (with_value) {
      std::printf("%s: %.9g (%s)\n", op, o.value, o.text.c_str());
    } else {
      std::printf("%s: %s\n", op, o.text.c_str());
    }
  } else {
    std::fprintf(stderr, "cdli-ctl %s: %s\n", op, o.text.c_str());
  }
  return o.code;
}

int run(int argc, char** argv) {
  bool as_json = false;
  std::string machine = "default";
  std::uint32_t domain = 0;
  std::string token_path;
  if (const char* home = std::getenv("HOME")) token_path = std::string(home) + "/.config/cdli/operator.token";
  double timeout_s = 5.0;
  std::vector<std::string> args;
  int count = -1;
  bool arm_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "--json") {
      as_json = true;
    } else if (a == "--machine" && v) {
      machine = argv[++i];
    } else if (a == "--domain" && v) {
      char* end = nullptr;
      const unsigned long d = std::strtoul(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || d > 230UL) return usage("--domain must be 0..230");
      domain = static_cast<std::uint32_t>(d);
    } else if (a == "--token" && v) {
      token_path = argv[++i];
    } else if (a == "--timeout-s" && v) {
      timeout_s = std::atof(argv[++i]);
      if (!(timeout_s > 0.0 && timeout_s <= 600.0)) return usage("--timeout-s must be in (0, 600]");
    } else if (a == "--count" && v) {
      char* end = nullptr;
      const long c = std::strtol(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || c < 1 || c > 1000000) return usage("--count must be a positive integer");
      count = static_cast<int>(c);
    } else if (a == "--arm-only") {
      arm_only = true;
    } else if (a == "-h" || a == "--help") {
      return usage("help");
    } else if (!a.empty() && a[0] == '-') {
      return usage(("unknown option " + a).c_str());
    } else {
      args.push_back(a);
    }
  }
  if (args.empty()) return usage("no command");
  const std::string& cmd = args[0];
  const bool arming = cmd == "enable" || cmd == "clear" || (cmd == "params" && args.size() > 1 && args[1] != "get");
  const bool known = cmd == "status" || cmd == "watch" || cmd == "enable" || cmd == "disable" || cmd == "estop" ||
                     cmd == "clear" || cmd == "params" || cmd == "info";
  if (!known) return usage(("unknown command " + cmd).c_str());

  dds::Token token{};
  if (arming) {
    struct stat st {};
    if (token_path.empty() || stat(token_path.c_str(), &st) != 0) {
      std::fprintf(stderr,
                   "cdli-ctl %s: no operator token at %s (the dashboard creates it at first start; give --token "
                   "FILE)\n",
                   cmd.c_str(), token_path.c_str());
      if (as_json) std::printf("{\"op\":\"%s\",\"ok\":false,\"exit\":4,\"text\":\"no operator token\"}\n", cmd.c_str());
      return kNoToken;
    }
    bool created = false;
    const std::string te = dds::load_or_create_token(token_path, token, created);
    if (!te.empty()) {
      std::fprintf(stderr, "cdli-ctl %s: operator token %s: %s\n", cmd.c_str(), token_path.c_str(), te.c_str());
      return kNoToken;
    }
  }

  dds::Node node;
  dds::NodeOptions no;
  no.domain = domain;
  no.machine = machine;
  const std::string err = node.open(no);
  if (!err.empty()) {
    std::fprintf(stderr, "cdli-ctl: DDS: %s\n", err.c_str());
    return kDds;
  }
  for (const dds::Topic t : {dds::Topic::kPlatformState, dds::Topic::kReelStates, dds::Topic::kBridgeStats,
                             dds::Topic::kGeometry, dds::Topic::kCommandReply}) {
    if (node.reader(t) <= 0) {
      std::fprintf(stderr, "cdli-ctl: DDS: %s\n", node.error().c_str());
      return kDds;
    }
  }
  if (node.writer(dds::Topic::kCommand) <= 0) {
    std::fprintf(stderr, "cdli-ctl: DDS: %s\n", node.error().c_str());
    return kDds;
  }
  (void)std::signal(SIGINT, on_signal);
  (void)std::signal(SIGTERM, on_signal);

  if (cmd == "status" || cmd == "info") {
    View v;
    if (!collect(node, v, timeout_s)) {
      std::fprintf(stderr, "cdli-ctl %s: no complete state from the bridge within %.1f s\n", cmd.c_str(), timeout_s);
      return kNoBridge;
    }
    if (cmd == "status") {
      if (as_json) {
        std::printf("%s\n", view_json(v).dump().c_str());
      } else {
        print_table(v);
      }
      return kOk;
    }
    json j = json::array();
    for (std::size_t p = 0; p < 2; ++p) {
      for (std::size_t i = 0; i < v.nreels[p]; ++i) {
        const cdli_msg_ReelEntry& e = v.reels[p][i];
        if (as_json) {
          j.push_back({{"reel", std::string(1, p == 0 ? 'L' : 'R') + std::to_string(e.node)},
                       {"fw_version", e.fw_version},
                       {"config_hash", e.config_hash},
                       {"watchdog", reel_counters_json(e)}});
        } else {
          std::printf(
              "%c%u  firmware %u.%u.%u  config 0x%08x  last reset %-9s  host timeouts %u  late periods %u  rx errors "
              "%u  "
              "IWDG kicks withheld %u\n",
              p == 0 ? 'L' : 'R', e.node, (e.fw_version >> 16U) & 0xFFU, (e.fw_version >> 8U) & 0xFFU,
              e.fw_version & 0xFFU, e.config_hash, dashboard::reset_cause_name(e.reset_cause), e.host_timeouts,
              e.period_misses, e.reel_rx_errors, e.wdg_withheld);
        }
      }
    }
    if (as_json) {
      std::printf("%s\n", json{{"reels", j}, {"machine_config_hash", v.geometry.config_hash}}.dump().c_str());
    } else if (v.have_geometry) {
      std::printf("machine geometry config 0x%08x\n", v.geometry.config_hash);
    }
    return kOk;
  }
  if (cmd == "watch") {
    View v;
    int shown = 0;
    while (g_stop == 0 && (count < 0 || shown < count)) {
      const auto next = Clock::now() + std::chrono::milliseconds(500);
      while (Clock::now() < next && g_stop == 0) {
        v.pump(node);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (as_json) {
        std::printf("%s\n", view_json(v).dump().c_str());
      } else {
        std::printf("\033[H\033[J");  // home and clear: refresh in place
        if (!v.complete()) std::printf("(waiting for the bridge)\n");
        print_table(v);
      }
      std::fflush(stdout);
      ++shown;
    }
    return v.complete() ? kOk : kNoBridge;
  }

  cdli_msg_Command c{};
  c.platform = 255U;
  c.node = 255U;
  c.source = 3U;  // ctl
  bool with_value = false;
  const char* opname = cmd.c_str();
  if (cmd == "estop") {
    c.op = static_cast<std::uint8_t>(dds::CommandOp::kEStop);
  } else if (cmd == "disable") {
    c.op = static_cast<std::uint8_t>(dds::CommandOp::kDisable);
  } else if (cmd == "enable") {
    c.op = static_cast<std::uint8_t>(dds::CommandOp::kArm);
  } else if (cmd == "clear") {
    c.op = static_cast<std::uint8_t>(dds::CommandOp::kClearFaults);
  } else {  // params
    if (args.size() < 3) return usage("params get|set|save NODE NAME [VALUE]");
    const std::string& sub = args[1];
    if (!parse_node(args[2], c.platform, c.node)) return usage("NODE is L0..L7 or R0..R7");
    if (sub == "get" || sub == "set") {
      if (args.size() < 4) return usage("params get|set NODE NAME [VALUE]");
      if (args[3].size() > 30U) return usage("NAME is at most 30 characters");
      (void)std::snprintf(c.name, sizeof(c.name), "%s", args[3].c_str());
      with_value = true;
    }
    if (sub == "get") {
      c.op = static_cast<std::uint8_t>(dds::CommandOp::kParamGet);
    } else if (sub == "set") {
      if (args.size() != 5) return usage("params set NODE NAME VALUE");
      char* end = nullptr;
      c.value = std::strtod(args[4].c_str(), &end);
      if (end == args[4].c_str() || *end != '\0' || !std::isfinite(c.value)) return usage("VALUE must be a number");
      c.op = static_cast<std::uint8_t>(dds::CommandOp::kParamSet);
    } else if (sub == "save") {
      c.op = static_cast<std::uint8_t>(dds::CommandOp::kParamSave);
    } else {
      return usage("params get|set|save");
    }
    opname = sub == "get" ? "params get" : sub == "set" ? "params set" : "params save";
  }
  auto sign_and_send = [&](cdli_msg_Command& m) {
    m.nonce = random_nonce();
    m.expiry_ns = realtime_ns() + 5'000'000'000LL;
    if (dds::needs_authority(static_cast<dds::CommandOp>(m.op))) dds::sign(token, m.nonce, m.expiry_ns, m);
    return send_command(node, m, timeout_s);
  };
  Outcome o = sign_and_send(c);
  if (o.code == kOk && cmd == "enable" && !arm_only) {
    // Activate once both platforms report ARMED (homing takes a few seconds).
    View v;
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s + 20.0);
    bool armed = false;
    while (Clock::now() < end && g_stop == 0 && !armed) {
      v.pump(node);
      armed = v.have_ps[0] && v.have_ps[1] && v.ps[0].host_state == 3U && v.ps[1].host_state == 3U;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!armed) {
      o = {kRefused, "armed command accepted but the platforms did not reach ARMED", 0.0};
    } else {
      cdli_msg_Command a{};
      a.op = static_cast<std::uint8_t>(dds::CommandOp::kActivate);
      a.platform = 255U;
      a.node = 255U;
      a.source = 3U;
      o = sign_and_send(a);
    }
  }
  return report(as_json, opname, o, with_value);
}

}  // namespace

int main(int argc, char** argv) {
  // Errors are values inside; only an allocation failure or a JSON library fault can throw.
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cdli-ctl: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "cdli-ctl: unexpected error\n");
  }
  return kDds;
}
