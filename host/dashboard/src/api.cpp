// SPDX-License-Identifier: Apache-2.0
#include "cdli/dashboard/api.hpp"

#include <arpa/inet.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "cdli/protocol/protocol.hpp"

namespace cdli::dashboard {

namespace {

using nlohmann::json;

struct OpName {
  const char* name;
  dds::CommandOp op;
};
// "enable" is the operator's word for arm; "set_mode" activates (the host's only mode switch).
constexpr std::array<OpName, 12> kOps{{{"estop", dds::CommandOp::kEStop},
                                       {"disable", dds::CommandOp::kDisable},
                                       {"arm", dds::CommandOp::kArm},
                                       {"enable", dds::CommandOp::kArm},
                                       {"activate", dds::CommandOp::kActivate},
                                       {"set_mode", dds::CommandOp::kSetMode},
                                       {"clear_faults", dds::CommandOp::kClearFaults},
                                       {"param_get", dds::CommandOp::kParamGet},
                                       {"param_set", dds::CommandOp::kParamSet},
                                       {"param_save", dds::CommandOp::kParamSave},
                                       {"reset", dds::CommandOp::kReset},
                                       {"clear", dds::CommandOp::kClearFaults}}};

ParseResult fail(int http, std::string msg) {
  ParseResult r;
  r.http = http;
  r.error = std::move(msg);
  return r;
}

// 2^53: the largest integer a JavaScript number carries exactly.
constexpr double kMaxSafeInteger = 9007199254740992.0;

bool token_equal(const dds::Token& a, const dds::Token& b) {
  unsigned diff = 0U;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned>(a[i] ^ b[i]);
  return diff == 0U;
}

double age_ms(std::int64_t rx_ns, std::int64_t now_ns) {
  return rx_ns < 0 ? -1.0 : static_cast<double>(now_ns - rx_ns) * 1e-6;
}

bool fresh(std::int64_t rx_ns, std::int64_t now_ns) {
  return rx_ns >= 0 && now_ns - rx_ns < kStaleNs;
}

// JSON has no NaN or infinity: a non-finite value travels as null.
json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

}  // namespace

bool is_loopback(std::string_view address) {
  if (address == "localhost") return true;
  in_addr a4{};
  const std::string s(address);
  if (inet_pton(AF_INET, s.c_str(), &a4) == 1) return (ntohl(a4.s_addr) >> 24U) == 127U;
  in6_addr a6{};
  if (inet_pton(AF_INET6, s.c_str(), &a6) == 1) return IN6_IS_ADDR_LOOPBACK(&a6);
  return false;
}

std::string check_bind(const BindPolicy& p) {
  if (is_loopback(p.address)) return {};
  if (!p.allow_remote) {
    return "refusing to bind to " + p.address +
           ": it is not a loopback address; a dashboard reachable from the network needs --allow-remote (and an "
           "operator token)";
  }
  if (!p.have_token) {
    return "refusing to bind to " + p.address + " with --allow-remote: no operator token (give --token FILE)";
  }
  return {};
}

bool op_from_name(std::string_view name, dds::CommandOp& op) {
  for (const OpName& o : kOps) {
    if (name == o.name) {
      op = o.op;
      return true;
    }
  }
  return false;
}

const char* op_name(dds::CommandOp op) {
  for (const OpName& o : kOps) {
    if (o.op == op) return o.name;
  }
  return "unknown";
}

ParseResult parse_command(std::string_view body, std::string& token_hex) {
  token_hex.clear();
  if (body.size() > kMaxBodyBytes) {
    return fail(413, "request body of " + std::to_string(body.size()) + " bytes is over the limit of " +
                         std::to_string(kMaxBodyBytes));
  }
  json j = json::parse(body.begin(), body.end(), nullptr, false);
  if (j.is_discarded()) return fail(400, "bad JSON: the body does not parse");
  if (!j.is_object()) return fail(400, "bad request: the body must be a JSON object");
  ParseResult r;
  bool have_op = false;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const json& v = it.value();
    if (k == "op") {
      if (!v.is_string()) return fail(400, "field 'op' must be a string");
      if (!op_from_name(v.get<std::string>(), r.req.op)) {
        return fail(400, "unknown command '" + v.get<std::string>() +
                             "' (known: estop, disable, enable, arm, activate, set_mode, clear_faults, reset, "
                             "param_get, param_set, param_save)");
      }
      have_op = true;
    } else if (k == "platform" || k == "node") {
      if (!v.is_number_integer()) return fail(400, "field '" + k + "' must be an integer");
      const std::int64_t x = v.get<std::int64_t>();
      const std::int64_t hi = k == "platform" ? 1 : 7;
      if (x != 255 && (x < 0 || x > hi)) {
        return fail(400,
                    "field '" + k + "' must be 0.." + std::to_string(hi) + " or 255 (all), not " + std::to_string(x));
      }
      (k == "platform" ? r.req.platform : r.req.node) = static_cast<std::uint8_t>(x);
    } else if (k == "name") {
      if (!v.is_string()) return fail(400, "field 'name' must be a string");
      const std::string n = v.get<std::string>();
      if (n.size() > 30U) return fail(400, "field 'name' is longer than 30 characters");
      for (const char c : n) {
        if (c < 0x21 || c > 0x7E) return fail(400, "field 'name' must be printable ASCII without spaces");
      }
      r.req.name = n;
    } else if (k == "value") {
      if (!v.is_number()) return fail(400, "field 'value' must be a number");
      const double x = v.get<double>();
      if (!std::isfinite(x)) return fail(400, "field 'value' must be finite");
      r.req.value = x;
    } else if (k == "token") {
      if (!v.is_string()) return fail(400, "field 'token' must be a string");
      token_hex = v.get<std::string>();
    } else if (k == "nonce") {
      // An integer, also when JSON carries it as a float (JavaScript numbers).
      if (!v.is_number()) return fail(400, "field 'nonce' must be a positive integer");
      const double x = v.get<double>();
      if (!(x >= 1.0) || x > kMaxSafeInteger || std::floor(x) != x) {
        return fail(400, "field 'nonce' must be an integer in 1..2^53");
      }
      r.req.nonce = v.is_number_unsigned() ? v.get<std::uint64_t>() : static_cast<std::uint64_t>(x);
      r.req.has_nonce = true;
    } else if (k == "expires_ms") {
      if (!v.is_number()) return fail(400, "field 'expires_ms' must be a number (Unix time in ms)");
      const double x = v.get<double>();
      if (!std::isfinite(x) || x < 0.0 || x > 9.0e15) return fail(400, "field 'expires_ms' is out of range");
      r.req.expiry_ns = static_cast<std::int64_t>(x) * 1'000'000LL;
    } else {
      return fail(400, "unknown field '" + k + "'");
    }
  }
  if (!have_op) return fail(400, "missing field 'op'");
  const dds::CommandOp op = r.req.op;
  const bool param =
      op == dds::CommandOp::kParamGet || op == dds::CommandOp::kParamSet || op == dds::CommandOp::kParamSave;
  if (param) {
    if (r.req.platform > 1U || r.req.node > 7U) return fail(400, "parameter ops need one 'platform' (0|1) and 'node'");
    if (op != dds::CommandOp::kParamSave && r.req.name.empty()) return fail(400, "parameter ops need a 'name'");
    if (op == dds::CommandOp::kParamSet && !j.contains("value")) return fail(400, "param_set needs a 'value'");
  }
  return r;
}

ParseResult CommandGate::handle(std::string_view body, std::int64_t now_realtime_ns, std::uint64_t fallback_nonce,
                                cdli_msg_Command& out) {
  std::string token_hex;
  ParseResult r = parse_command(body, token_hex);
  if (!r.ok()) return r;
  const dds::CommandOp op = r.req.op;
  out = cdli_msg_Command{};
  out.op = static_cast<std::uint8_t>(op);
  out.platform = r.req.platform;
  out.node = r.req.node;
  out.source = 2U;  // dashboard
  (void)std::snprintf(out.name, sizeof(out.name), "%s", r.req.name.c_str());
  out.value = r.req.value;
  if (!dds::needs_authority(op)) {
    // E-stop, disable and reads are never refused for want of a login or a fresh nonce.
    out.nonce = r.req.has_nonce ? r.req.nonce : fallback_nonce;
    out.expiry_ns = now_realtime_ns + kMaxTtlNs;
    r.req.nonce = out.nonce;
    return r;
  }
  if (token_hex.empty()) return fail(401, std::string("'") + op_name(op) + "' needs the operator token");
  dds::Token given{};
  if (!dds::from_hex(token_hex, given) || !token_equal(given, token_)) {
    return fail(403, "the operator token is wrong");
  }
  if (!r.req.has_nonce) return fail(400, "an arming command needs a 'nonce'");
  if (r.req.expiry_ns == 0) return fail(400, "an arming command needs 'expires_ms'");
  dds::sign(token_, r.req.nonce, r.req.expiry_ns, out);
  const dds::Verdict v = verifier_.check(out, now_realtime_ns);
  switch (v) {
    case dds::Verdict::kOk:
      return r;
    case dds::Verdict::kExpired:
      return fail(410, "the command expired before it arrived (check the clock)");
    case dds::Verdict::kTooFarAhead:
      return fail(400, "the command's expiry is more than 10 s ahead");
    case dds::Verdict::kReplayed:
      return fail(409, "replayed command: this nonce was used already");
    case dds::Verdict::kRateLimited:
      return fail(429, "too many arming commands within 10 s");
    default:
      return fail(403, dds::to_string(v));
  }
}

void add_event(Snapshot& s, const cdli_msg_SafetyEvent& e, std::int64_t now_unix_ms) {
  Event ev;
  ev.stamp_ns = e.stamp_ns;
  ev.received_unix_ms = now_unix_ms;
  ev.seq = e.seq;
  ev.source = e.source;
  ev.severity = e.severity;
  ev.platform = e.platform;
  ev.reel = e.reel;
  ev.code = e.code;
  ev.text.assign(e.text, strnlen(e.text, sizeof(e.text)));
  s.events.push_front(std::move(ev));
  while (s.events.size() > kMaxEvents) s.events.pop_back();
}

std::string fault_names(std::uint16_t mask) {
  std::string out;
  for (std::size_t b = 0; b < 16U; ++b) {
    if ((mask & (1U << b)) == 0U) continue;
    if (!out.empty()) out += ",";
    out += protocol::kFaultBitNames[b];
  }
  return out;
}

const char* reel_state_name(std::uint8_t state) {
  static constexpr std::array<const char*, 8> kNames{"BOOT",   "SELF_TEST", "IDLE",  "PRETENSION",
                                                     "ACTIVE", "TIMEOUT",   "FAULT", "ESTOP"};
  return state < kNames.size() ? kNames[state] : "UNKNOWN";
}

const char* host_state_name(std::uint8_t state) {
  static constexpr std::array<const char*, 7> kNames{"BOOT",   "SELF_TEST", "READY", "ARMED",
                                                     "ACTIVE", "SAFE_STOP", "ESTOP"};
  return state < kNames.size() ? kNames[state] : "UNKNOWN";
}

const char* reset_cause_name(std::uint8_t cause) {
  static constexpr std::array<const char*, 6> kNames{"power-on", "pin", "software", "watchdog", "brown-out", "unknown"};
  return cause < kNames.size() ? kNames[cause] : "unknown";
}

nlohmann::json bus_counts_json(const cdli_msg_ReelStates& rh) {
  nlohmann::json buses = nlohmann::json::array();
  for (std::size_t b = 0; b < 2; ++b) {
    buses.push_back({{"frames", rh.bus_rx_frames[b]},
                     {"errors", rh.bus_rx_errors[b]},
                     {"no_epoch", rh.bus_rx_no_epoch[b]},
                     {"foreign", rh.bus_rx_foreign[b]}});
  }
  return buses;
}

std::string reel_state_summary(const cdli_msg_ReelEntry* reels, std::size_t n) {
  if (n == 0U || reels == nullptr) return "no reels";
  std::array<std::size_t, 9> count{};  // 8 states + UNKNOWN
  for (std::size_t i = 0; i < n; ++i) ++count[reels[i].state < 8U ? reels[i].state : 8U];
  std::string out;
  for (std::uint8_t k = 0; k < 9U; ++k) {
    if (count[k] == 0U) continue;
    if (!out.empty()) out += ", ";
    out += std::to_string(count[k]) + " " + reel_state_name(k);
  }
  return out;
}

MachineState machine_state(const Snapshot& s) {
  MachineState m;
  for (std::size_t p = 0; p < 2; ++p) {
    if (s.platform_rx_ns[p] >= 0 && s.platform_rx_ns[p] > m.rx_ns) {
      m.index = static_cast<int>(p);
      m.host_state = s.platform[p].host_state;
      m.rx_ns = s.platform_rx_ns[p];
    }
  }
  return m;
}

std::string state_json(const Snapshot& s, std::int64_t now_ns, bool can_estop) {
  json j;
  j["seq"] = s.seq;
  j["can_estop"] = can_estop;
  const MachineState m = machine_state(s);
  j["machine"] = {{"host_state", m.index < 0 ? "UNKNOWN" : host_state_name(m.host_state)},
                  {"live", fresh(m.rx_ns, now_ns)},
                  {"age_ms", age_ms(m.rx_ns, now_ns)}};
  json plats = json::array();
  for (std::size_t p = 0; p < 2; ++p) {
    const cdli_msg_PlatformState& ps = s.platform[p];
    json o;
    o["live"] = fresh(s.platform_rx_ns[p], now_ns);
    o["age_ms"] = age_ms(s.platform_rx_ns[p], now_ns);
    o["stop_phase"] = ps.stop_phase;
    o["p_m"] = {num(ps.p_m.x), num(ps.p_m.y), num(ps.p_m.z)};
    o["q_wxyz"] = {num(ps.q_wxyz[0]), num(ps.q_wxyz[1]), num(ps.q_wxyz[2]), num(ps.q_wxyz[3])};
    o["v_m_s"] = {num(ps.v_m_s.x), num(ps.v_m_s.y), num(ps.v_m_s.z)};
    json ha = json::array();
    json hr = json::array();
    json cls = json::array();
    for (int i = 0; i < 6; ++i) {
      ha.push_back(num(ps.h_a[i]));
      hr.push_back(num(ps.h_r[i]));
      static constexpr std::array<const char*, 3> kClass{"null", "impedance", "admittance"};
      cls.push_back(ps.dof_class[i] < 3U ? kClass[ps.dof_class[i]] : "?");
    }
    o["h_a"] = ha;
    o["h_r"] = hr;
    o["dof_class"] = cls;
    o["otd_margin_N"] = num(ps.otd_margin_N);
    o["otd_status"] = ps.otd_status;
    o["hazards"] = ps.hazards;
    const cdli_msg_ReelStates& rh = s.reels_head[p];
    o["reels_live"] = fresh(s.reels_rx_ns[p], now_ns);
    o["reels_age_ms"] = age_ms(s.reels_rx_ns[p], now_ns);
    o["tau_min_N"] = num(rh.tau_min_N);
    o["tau_max_N"] = num(rh.tau_max_N);
    o["buses"] = bus_counts_json(rh);
    const std::size_t n_reels = s.reel_count[p] < 8U ? s.reel_count[p] : 8U;
    o["reel_summary"] = reel_state_summary(s.reels[p].data(), n_reels);
    json reels = json::array();
    int alive = 0;
    for (std::size_t i = 0; i < n_reels; ++i) {
      const cdli_msg_ReelEntry& e = s.reels[p][i];
      json r;
      r["node"] = e.node;
      r["state"] = reel_state_name(e.state);
      r["faults"] = e.faults;
      r["fault_names"] = fault_names(e.faults);
      r["tension_N"] = num(e.tension_N);
      r["setpoint_N"] = num(e.setpoint_N);
      r["length_m"] = num(e.length_m);
      r["speed_m_s"] = num(e.speed_m_s);
      r["age_cycles"] = e.age_cycles;
      r["rx_rejects"] = e.rx_rejects;
      r["fw_version"] = e.fw_version;
      r["config_hash"] = e.config_hash;
      const bool live = e.age_cycles <= kReelLiveCycles && fresh(s.reels_rx_ns[p], now_ns);
      r["live"] = live;
      alive += live ? 1 : 0;
      // The reel's own watchdog counters (its heartbeat), with their freshness.
      r["heartbeat_age_cycles"] = e.heartbeat_age_cycles;
      r["heartbeat_live"] = e.heartbeat_age_cycles <= kHeartbeatLiveCycles && fresh(s.reels_rx_ns[p], now_ns);
      r["host_timeouts"] = e.host_timeouts;
      r["period_misses"] = e.period_misses;
      r["reel_rx_errors"] = e.reel_rx_errors;
      r["wdg_withheld"] = e.wdg_withheld;
      r["reset_cause"] = reset_cause_name(e.reset_cause);
      reels.push_back(r);
    }
    o["reels"] = reels;
    o["reels_alive"] = alive;
    plats.push_back(o);
  }
  j["platforms"] = plats;
  const cdli_msg_BridgeStats& b = s.stats;
  j["bridge"] = {{"live", fresh(s.stats_rx_ns, now_ns) && s.bridge_alive_writers > 0},
                 {"alive_writers", s.bridge_alive_writers},
                 {"age_ms", age_ms(s.stats_rx_ns, now_ns)},
                 {"cycles", b.cycles},
                 {"misses", b.misses},
                 {"skipped", b.skipped},
                 {"period_p50_us", num(b.period_p50_us)},
                 {"period_p999_us", num(b.period_p999_us)},
                 {"jitter_p999_us", num(b.jitter_p999_us)},
                 {"compute_p50_us", num(b.compute_p50_us)},
                 {"compute_p99_us", num(b.compute_p99_us)},
                 {"compute_p999_us", num(b.compute_p999_us)},
                 {"compute_max_us", num(b.compute_max_us)},
                 {"can_tx_errors", b.can_tx_errors},
                 {"can_rx_errors", b.can_rx_rejects},
                 {"can_rx_no_epoch", b.can_rx_no_epoch},
                 {"can_rx_foreign", b.can_rx_foreign},
                 {"dds_queue_drops", b.dds_queue_drops},
                 {"rt_fifo", b.rt_fifo != 0U},
                 {"rt_memory_locked", b.rt_memory_locked != 0U}};
  j["vem"] = {{"live", fresh(s.vem_rx_ns, now_ns)}, {"age_ms", age_ms(s.vem_rx_ns, now_ns)}};
  json ev = json::array();
  std::size_t n = 0;
  for (const Event& e : s.events) {
    if (++n > 50U) break;  // the page shows the newest 50; the rest stays in the dashboard
    ev.push_back({{"seq", e.seq},
                  {"t_ms", e.received_unix_ms},
                  {"source", e.source},
                  {"severity", e.severity},
                  {"platform", e.platform},
                  {"reel", e.reel},
                  {"code", e.code},
                  {"text", e.text}});
  }
  j["events"] = ev;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string geometry_json(const Snapshot& s) {
  json j;
  j["valid"] = s.have_geometry;
  if (!s.have_geometry) return j.dump();
  const cdli_msg_Geometry& g = s.geometry;
  j["frame_m"] = {g.frame_m[0], g.frame_m[1], g.frame_m[2]};
  json plats = json::array();
  for (std::size_t p = 0; p < 2; ++p) {
    json anchors = json::array();
    json attach = json::array();
    for (std::size_t i = 0; i < 8; ++i) {
      anchors.push_back({g.anchor_m[p][i][0], g.anchor_m[p][i][1], g.anchor_m[p][i][2]});
      attach.push_back({g.attach_PF_m[p][i][0], g.attach_PF_m[p][i][1], g.attach_PF_m[p][i][2]});
    }
    plats.push_back({{"anchor_m", anchors},
                     {"attach_PF_m", attach},
                     {"ws_lo_m", {g.ws_lo_m[p][0], g.ws_lo_m[p][1], g.ws_lo_m[p][2]}},
                     {"ws_hi_m", {g.ws_hi_m[p][0], g.ws_hi_m[p][1], g.ws_hi_m[p][2]}}});
  }
  j["platforms"] = plats;
  j["tilt_deg"] = g.tilt_deg;
  j["tau_min_N"] = g.tau_min_N;
  j["tau_max_N"] = g.tau_max_N;
  j["config_hash"] = g.config_hash;
  return j.dump();
}

}  // namespace cdli::dashboard
