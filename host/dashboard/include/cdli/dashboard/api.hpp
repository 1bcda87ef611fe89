// SPDX-License-Identifier: Apache-2.0
#pragma once
// The dashboard's request handling and state rendering, free of HTTP and DDS so that the unit
// tests drive it directly: the bind policy, the command request parser (every field checked,
// the operator token compared in constant time, expiry and replay judged by the same Verifier
// the bridge uses), and the JSON the page receives.
#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "Machine.h"
#include "cdli/dds/authority.hpp"
#include "cdli/dds/node.hpp"

namespace cdli::dashboard {

inline constexpr std::size_t kMaxBodyBytes = 4096;
// How far ahead of now a page may set a command's expiry (the bridge refuses more than 10 s).
inline constexpr std::int64_t kMaxTtlNs = 10'000'000'000LL;

// --- exposure -----------------------------------------------------------------------------
struct BindPolicy {
  std::string address{"127.0.0.1"};
  bool allow_remote{false};  // --allow-remote
  bool have_token{false};    // an operator token was loaded or created
};
// Empty when the dashboard may bind; else the message it refuses to start with.
[[nodiscard]] std::string check_bind(const BindPolicy& p);
[[nodiscard]] bool is_loopback(std::string_view address);

// --- commands -----------------------------------------------------------------------------
struct CommandRequest {
  dds::CommandOp op{dds::CommandOp::kEStop};
  std::uint8_t platform{255};
  std::uint8_t node{255};
  std::string name;
  double value{0.0};
  std::uint64_t nonce{0};
  std::int64_t expiry_ns{0};
  bool has_nonce{false};
};

struct ParseResult {
  int http{200};  // 200 ok, else the 4xx to answer with
  std::string error;
  CommandRequest req{};
  [[nodiscard]] bool ok() const { return http == 200; }
};

// The operations the page and cdli-ctl may name, and their bridge op.
[[nodiscard]] bool op_from_name(std::string_view name, dds::CommandOp& op);
[[nodiscard]] const char* op_name(dds::CommandOp op);

// Parses and checks one POST /api/command body:
//   {"op": "estop"|"disable"|"arm"|"enable"|"activate"|"set_mode"|"clear_faults"|"reset"|
//          "param_get"|"param_set"|"param_save",
//    "platform": 0|1|255, "node": 0..7|255, "name": "control.kp", "value": 1.5,
//    "token": "<64 hex>", "nonce": 1..2^53, "expires_ms": <unix ms>}
// Unknown fields, wrong types, out-of-range values and a body over kMaxBodyBytes are refused.
// Arming ops need the token (401 when absent, 403 when wrong), a nonce and an expiry; the
// verifier then judges expiry (410), too far ahead (400) and replay (409) like the bridge does.
class CommandGate {
 public:
  explicit CommandGate(const dds::Token& token) : token_(token), verifier_(token, kMaxTtlNs) {}
  // On success `out` is the signed command to publish (source 2: dashboard).
  [[nodiscard]] ParseResult handle(std::string_view body, std::int64_t now_realtime_ns, std::uint64_t fallback_nonce,
                                   cdli_msg_Command& out);
  [[nodiscard]] const dds::Token& token() const { return token_; }

 private:
  dds::Token token_;
  dds::Verifier verifier_;
};

// Parsing only (no token, no verifier): used by CommandGate and by the tests.
[[nodiscard]] ParseResult parse_command(std::string_view body, std::string& token_hex);

// --- state --------------------------------------------------------------------------------
struct Event {
  std::int64_t stamp_ns{0};
  std::int64_t received_unix_ms{0};
  std::uint32_t seq{0};
  std::uint8_t source{0};
  std::uint8_t severity{0};
  std::uint8_t platform{255};
  std::uint8_t reel{255};
  std::uint16_t code{0};
  std::string text;
};

// Everything the page shows, as the dashboard last received it; `*_age_ms` < 0: never.
struct Snapshot {
  std::array<cdli_msg_PlatformState, 2> platform{};
  std::array<std::int64_t, 2> platform_rx_ns{-1, -1};
  std::array<cdli_msg_ReelStates, 2> reels_head{};
  std::array<std::array<cdli_msg_ReelEntry, 8>, 2> reels{};
  std::array<std::uint32_t, 2> reel_count{};
  std::array<std::int64_t, 2> reels_rx_ns{-1, -1};
  cdli_msg_BridgeStats stats{};
  std::int64_t stats_rx_ns{-1};
  cdli_msg_Geometry geometry{};
  bool have_geometry{false};
  std::int64_t vem_rx_ns{-1};
  int bridge_alive_writers{0};  // liveliness of the bridge's PlatformState writer
  std::deque<Event> events;     // newest first, bounded
  std::uint64_t seq{0};         // bumped on every received sample
};
inline constexpr std::size_t kMaxEvents = 200;
// A source is live when its newest sample is younger than this (the page's stale rule too).
inline constexpr std::int64_t kStaleNs = 500'000'000LL;

void add_event(Snapshot& s, const cdli_msg_SafetyEvent& e, std::int64_t now_unix_ms);
// The JSON pushed to the page (20-30 Hz): `now_ns` is the dashboard's CLOCK_MONOTONIC.
[[nodiscard]] std::string state_json(const Snapshot& s, std::int64_t now_ns, bool can_estop);
[[nodiscard]] std::string geometry_json(const Snapshot& s);
// The names of the fault bits set in `mask`, comma separated ("" when none).
[[nodiscard]] std::string fault_names(std::uint16_t mask);
[[nodiscard]] const char* reel_state_name(std::uint8_t state);
[[nodiscard]] const char* host_state_name(std::uint8_t state);
// hal::ResetCause as the heartbeat carries it: "power-on", "pin", "software", "watchdog",
// "brown-out", "unknown".
[[nodiscard]] const char* reset_cause_name(std::uint8_t cause);
// The reels' states counted, in protocol order: "8 ACTIVE", "6 ACTIVE, 1 TIMEOUT, 1 FAULT";
// "no reels" when n is 0.
[[nodiscard]] std::string reel_state_summary(const cdli_msg_ReelEntry* reels, std::size_t n);
// A platform's two buses as the bridge counts their received frames: frames, errors,
// before-heartbeat and for-others (the page's and cdli-ctl's "buses").
[[nodiscard]] nlohmann::json bus_counts_json(const cdli_msg_ReelStates& rh);
// A reel's status is live when at most this many bridge cycles old; its heartbeat (10 Hz, the
// watchdog counters) when at most this many.
inline constexpr std::uint32_t kReelLiveCycles = 10U;
inline constexpr std::uint32_t kHeartbeatLiveCycles = 250U;
// The host's safety state is the machine's (one state machine for both platforms, one walker on
// both): the newest platform sample's, with its age. `index` is the platform it came from, -1
// when none arrived yet.
struct MachineState {
  int index{-1};
  std::uint8_t host_state{0};
  std::int64_t rx_ns{-1};
};
[[nodiscard]] MachineState machine_state(const Snapshot& s);

}  // namespace cdli::dashboard
