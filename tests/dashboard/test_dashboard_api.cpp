// SPDX-License-Identifier: Apache-2.0
// The dashboard's request handling without HTTP or DDS: the bind policy, every refusal of the
// command parser, the token gate (its signed output is judged by an independent instance of
// the bridge's Verifier, the oracle the bridge itself runs), and the state JSON (a round trip
// through a JSON parser against the values put in; fault names against the protocol's table).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>

#include "cdli/dashboard/api.hpp"
#include "cdli/protocol/protocol.hpp"

using namespace cdli;
using dashboard::CommandGate;
using nlohmann::json;

namespace {

constexpr std::int64_t kNow = 1'700'000'000'000'000'000LL;  // a fixed CLOCK_REALTIME, ns

dds::Token test_token() {
  dds::Token t{};
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = static_cast<std::uint8_t>(i * 7U + 3U);
  return t;
}

std::string hex(const dds::Token& t) {
  return dds::to_hex(t.data(), t.size());
}

std::string arm_body(const std::string& token, std::uint64_t nonce, std::int64_t expires_ms) {
  return json{{"op", "enable"}, {"token", token}, {"nonce", nonce}, {"expires_ms", expires_ms}}.dump();
}

constexpr std::int64_t kNowMs = kNow / 1'000'000LL;

}  // namespace

TEST(DashboardBind, LoopbackAddressesNeedNothingAndOthersNeedTheFlagAndAToken) {
  dashboard::BindPolicy p;
  for (const char* a : {"127.0.0.1", "127.1.2.3", "::1", "localhost"}) {
    p.address = a;
    EXPECT_EQ(dashboard::check_bind(p), "") << a;
  }
  p.address = "0.0.0.0";
  EXPECT_NE(dashboard::check_bind(p).find("--allow-remote"), std::string::npos);
  p.allow_remote = true;
  EXPECT_NE(dashboard::check_bind(p).find("no operator token"), std::string::npos);
  p.have_token = true;
  EXPECT_EQ(dashboard::check_bind(p), "");
  p.allow_remote = false;
  p.address = "192.0.2.7";  // documentation range: never bound, only judged
  EXPECT_FALSE(dashboard::check_bind(p).empty());
  EXPECT_FALSE(dashboard::is_loopback("128.0.0.1"));
  EXPECT_FALSE(dashboard::is_loopback("not an address"));
}

TEST(DashboardParse, BadJsonNonObjectUnknownOpUnknownFieldAndWrongTypesAre400) {
  std::string tok;
  struct Case {
    const char* body;
    int http;
    const char* says;
  };
  const Case cases[] = {
      {"", 400, "bad JSON"},
      {"{\"op\": \"estop\"", 400, "bad JSON"},
      {"[1,2]", 400, "JSON object"},
      {"\"estop\"", 400, "JSON object"},
      {"{}", 400, "missing field 'op'"},
      {"{\"op\": 3}", 400, "'op' must be a string"},
      {"{\"op\": \"self_destruct\"}", 400, "unknown command 'self_destruct'"},
      {"{\"op\": \"estop\", \"extra\": 1}", 400, "unknown field 'extra'"},
      {"{\"op\": \"estop\", \"platform\": 2}", 400, "'platform' must be 0..1 or 255"},
      {"{\"op\": \"estop\", \"platform\": -1}", 400, "'platform'"},
      {"{\"op\": \"estop\", \"node\": 8}", 400, "'node' must be 0..7"},
      {"{\"op\": \"estop\", \"node\": 1.5}", 400, "'node' must be an integer"},
      {"{\"op\": \"param_set\", \"platform\": 0, \"node\": 1, \"name\": \"a\", \"value\": \"x\"}", 400,
       "'value' must be a number"},
      // An overflowing number is not JSON to the parser: refused before any field is looked at.
      {"{\"op\": \"param_set\", \"platform\": 0, \"node\": 1, \"name\": \"a\", \"value\": 1e999}", 400, "bad JSON"},
      {"{\"op\": \"param_get\", \"platform\": 0, \"node\": 1, \"name\": \"has space\"}", 400, "printable"},
      {"{\"op\": \"param_get\", \"platform\": 255, \"node\": 1, \"name\": \"a\"}", 400, "one 'platform'"},
      {"{\"op\": \"param_get\", \"platform\": 0, \"node\": 1}", 400, "need a 'name'"},
      {"{\"op\": \"param_set\", \"platform\": 0, \"node\": 1, \"name\": \"a\"}", 400, "needs a 'value'"},
      {"{\"op\": \"enable\", \"nonce\": 0}", 400, "'nonce' must be an integer in 1..2^53"},
      {"{\"op\": \"enable\", \"nonce\": 2.5}", 400, "'nonce'"},
      {"{\"op\": \"enable\", \"nonce\": 1e300}", 400, "'nonce'"},
      {"{\"op\": \"enable\", \"expires_ms\": -5}", 400, "'expires_ms' is out of range"},
      {"{\"op\": \"enable\", \"token\": 5}", 400, "'token' must be a string"},
  };
  for (const Case& c : cases) {
    const dashboard::ParseResult r = dashboard::parse_command(c.body, tok);
    EXPECT_EQ(r.http, c.http) << c.body;
    EXPECT_NE(r.error.find(c.says), std::string::npos) << c.body << " -> " << r.error;
  }
}

TEST(DashboardParse, OversizedBodyIs413EvenWhenItIsValidJson) {
  std::string tok;
  const std::string pad(dashboard::kMaxBodyBytes, ' ');
  const std::string body = "{\"op\": \"estop\"}" + pad;  // valid JSON, one limit too long
  ASSERT_GT(body.size(), dashboard::kMaxBodyBytes);
  EXPECT_EQ(dashboard::parse_command(body, tok).http, 413);
  const std::string at_limit = body.substr(0, dashboard::kMaxBodyBytes);
  EXPECT_EQ(dashboard::parse_command(at_limit, tok).http, 200);
}

TEST(DashboardParse, EveryOperatorWordMapsToItsBridgeOp) {
  std::string tok;
  const std::pair<const char*, dds::CommandOp> m[] = {{"estop", dds::CommandOp::kEStop},
                                                      {"disable", dds::CommandOp::kDisable},
                                                      {"enable", dds::CommandOp::kArm},
                                                      {"arm", dds::CommandOp::kArm},
                                                      {"activate", dds::CommandOp::kActivate},
                                                      {"set_mode", dds::CommandOp::kSetMode},
                                                      {"clear_faults", dds::CommandOp::kClearFaults},
                                                      {"reset", dds::CommandOp::kReset}};
  for (const auto& [name, op] : m) {
    const dashboard::ParseResult r = dashboard::parse_command(json{{"op", name}}.dump(), tok);
    ASSERT_TRUE(r.ok()) << name << ": " << r.error;
    EXPECT_EQ(r.req.op, op) << name;
  }
}

TEST(DashboardGate, EStopAndDisableNeedNoTokenAndAreNeverRefusedForAReusedNonce) {
  CommandGate gate(test_token());
  cdli_msg_Command out{};
  for (int i = 0; i < 3; ++i) {  // the same body three times: e-stop must always pass
    const dashboard::ParseResult r = gate.handle("{\"op\":\"estop\",\"nonce\":7}", kNow, 99, out);
    ASSERT_TRUE(r.ok()) << r.error;
    EXPECT_EQ(out.op, static_cast<std::uint8_t>(dds::CommandOp::kEStop));
    EXPECT_EQ(out.nonce, 7U);
  }
  const dashboard::ParseResult d = gate.handle("{\"op\":\"disable\"}", kNow, 99, out);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(out.nonce, 99U);  // the dashboard's own nonce, for the reply
  // The bridge's verifier needs no signature for them either.
  dds::Verifier bridge(test_token());
  EXPECT_EQ(bridge.check(out, kNow), dds::Verdict::kNoAuthorityNeeded);
}

TEST(DashboardGate, ArmingWithoutTokenIs401WrongTokenIs403AndNothingIsSigned) {
  CommandGate gate(test_token());
  cdli_msg_Command out{};
  dashboard::ParseResult r =
      gate.handle("{\"op\":\"enable\",\"nonce\":5,\"expires_ms\":" + std::to_string(kNowMs + 3000) + "}", kNow, 1, out);
  EXPECT_EQ(r.http, 401);
  dds::Token other = test_token();
  other[0] ^= 1U;
  r = gate.handle(arm_body(hex(other), 5, kNowMs + 3000), kNow, 1, out);
  EXPECT_EQ(r.http, 403);
  r = gate.handle(arm_body("abc", 5, kNowMs + 3000), kNow, 1, out);
  EXPECT_EQ(r.http, 403) << "a malformed token is a wrong token";
  const std::array<std::uint8_t, 32> zero{};
  EXPECT_EQ(std::memcmp(out.hmac, zero.data(), zero.size()), 0) << "no signature leaves a refused request";
  // The refused nonce 5 is still fresh: a good request with it is accepted.
  r = gate.handle(arm_body(hex(test_token()), 5, kNowMs + 3000), kNow, 1, out);
  EXPECT_TRUE(r.ok()) << r.error;
}

TEST(DashboardGate, SignedArmingCommandVerifiesAtTheBridgeAndTamperingBreaksIt) {
  CommandGate gate(test_token());
  cdli_msg_Command out{};
  const dashboard::ParseResult r = gate.handle(json{{"op", "clear_faults"},
                                                    {"platform", 1},
                                                    {"token", hex(test_token())},
                                                    {"nonce", 123456789},
                                                    {"expires_ms", kNowMs + 4000}}
                                                   .dump(),
                                               kNow, 1, out);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(out.op, static_cast<std::uint8_t>(dds::CommandOp::kClearFaults));
  EXPECT_EQ(out.platform, 1U);
  EXPECT_EQ(out.source, 2U);
  EXPECT_EQ(out.nonce, 123456789U);
  EXPECT_EQ(out.expiry_ns, (kNowMs + 4000) * 1'000'000LL);
  dds::Verifier bridge(test_token());
  cdli_msg_Command tampered = out;
  tampered.platform = 0;
  EXPECT_EQ(bridge.check(tampered, kNow), dds::Verdict::kBadMac);
  EXPECT_EQ(bridge.check(out, kNow), dds::Verdict::kOk);
  EXPECT_EQ(bridge.check(out, kNow), dds::Verdict::kReplayed) << "the bridge, too, refuses the replay";
}

TEST(DashboardGate, ReplayedIs409ExpiredIs410TooFarAheadIs400MissingNonceOrExpiryIs400) {
  CommandGate gate(test_token());
  cdli_msg_Command out{};
  const std::string t = hex(test_token());
  ASSERT_TRUE(gate.handle(arm_body(t, 42, kNowMs + 2000), kNow, 1, out).ok());
  EXPECT_EQ(gate.handle(arm_body(t, 42, kNowMs + 2000), kNow, 1, out).http, 409);
  EXPECT_EQ(gate.handle(arm_body(t, 43, kNowMs - 1), kNow, 1, out).http, 410);
  EXPECT_EQ(gate.handle(arm_body(t, 44, kNowMs), kNow, 1, out).http, 410) << "expiring now is expired";
  EXPECT_EQ(gate.handle(arm_body(t, 45, kNowMs + 10'001), kNow, 1, out).http, 400);
  EXPECT_TRUE(gate.handle(arm_body(t, 46, kNowMs + 10'000), kNow, 1, out).ok()) << "exactly 10 s ahead is allowed";
  EXPECT_EQ(gate.handle(json{{"op", "enable"}, {"token", t}, {"expires_ms", kNowMs + 1000}}.dump(), kNow, 1, out).http,
            400);
  EXPECT_EQ(gate.handle(json{{"op", "enable"}, {"token", t}, {"nonce", 47}}.dump(), kNow, 1, out).http, 400);
  // After its expiry a nonce may come back (the bridge forgets it too).
  EXPECT_TRUE(gate.handle(arm_body(t, 42, kNowMs + 5000), kNow + 2'500'000'000LL, 1, out).ok());
}

TEST(DashboardGate, FloodOfArmingCommandsIsRateLimitedWith429) {
  CommandGate gate(test_token());
  cdli_msg_Command out{};
  const std::string t = hex(test_token());
  int ok = 0;
  int limited = 0;
  for (std::uint64_t n = 1; n <= 300; ++n) {
    const int h = gate.handle(arm_body(t, n, kNowMs + 9000), kNow, 1, out).http;
    ok += h == 200 ? 1 : 0;
    limited += h == 429 ? 1 : 0;
  }
  EXPECT_EQ(ok, 256);  // the verifier remembers 256 nonces within their expiry
  EXPECT_EQ(limited, 44);
}

TEST(DashboardState, JsonRoundTripCarriesTheValuesPutIn) {
  dashboard::Snapshot s;
  const std::int64_t now = 10'000'000'000LL;
  s.platform[1].platform = 1;
  s.platform[1].host_state = 4;  // ACTIVE
  s.platform[1].p_m = {0.25, -0.5, 1.0};
  s.platform[1].otd_margin_N = 70.5F;
  s.platform[1].dof_class[2] = 2;
  s.platform[1].dof_class[3] = 1;
  s.platform[1].h_a[2] = -650.0;
  s.platform_rx_ns[1] = now - 20'000'000LL;   // 20 ms old: live
  s.platform_rx_ns[0] = now - 600'000'000LL;  // 600 ms old: stale
  s.reels_head[1].tau_min_N = 30.0F;
  s.reels_head[1].tau_max_N = 1000.0F;
  s.reel_count[1] = 8;
  for (std::uint8_t i = 0; i < 8; ++i) {
    cdli_msg_ReelEntry& e = s.reels[1][i];
    e.node = i;
    e.state = 4;
    e.tension_N = 100.0F + static_cast<float>(i);
    e.setpoint_N = 101.0F;
    e.length_m = 1.5F;
    e.age_cycles = i == 3 ? 50U : 1U;
  }
  s.reels[1][5].state = 6;
  s.reels[1][5].faults = static_cast<std::uint16_t>(protocol::kFaultCableCut | protocol::kFaultEStop);
  s.reels_rx_ns[1] = now - 10'000'000LL;
  s.platform[0].otd_margin_N = std::nanf("");
  s.stats.cycles = 12345;
  s.stats.compute_p999_us = 210.0F;
  s.stats_rx_ns = now - 50'000'000LL;
  s.bridge_alive_writers = 1;
  const json j = json::parse(dashboard::state_json(s, now, true));
  EXPECT_TRUE(j["can_estop"].get<bool>());
  const json& p1 = j["platforms"][1];
  EXPECT_EQ(j["machine"]["host_state"], "ACTIVE") << "the newest platform sample's: the live one";
  EXPECT_TRUE(j["machine"]["live"].get<bool>());
  EXPECT_FALSE(p1.contains("host_state")) << "the host state is the machine's, never labelled per platform";
  EXPECT_TRUE(p1["live"].get<bool>());
  EXPECT_FALSE(j["platforms"][0]["live"].get<bool>());
  EXPECT_NEAR(p1["age_ms"].get<double>(), 20.0, 1e-9);
  EXPECT_DOUBLE_EQ(p1["p_m"][1].get<double>(), -0.5);
  EXPECT_DOUBLE_EQ(p1["otd_margin_N"].get<double>(), 70.5);
  EXPECT_EQ(p1["dof_class"][2], "admittance");
  EXPECT_EQ(p1["dof_class"][3], "impedance");
  EXPECT_EQ(p1["dof_class"][0], "null");
  EXPECT_DOUBLE_EQ(p1["h_a"][2].get<double>(), -650.0);
  EXPECT_TRUE(j["platforms"][0]["otd_margin_N"].is_null()) << "NaN travels as null, JSON has no NaN";
  ASSERT_EQ(p1["reels"].size(), 8U);
  EXPECT_EQ(j["platforms"][0]["reels"].size(), 0U);
  EXPECT_DOUBLE_EQ(p1["reels"][7]["tension_N"].get<double>(), 107.0);
  EXPECT_EQ(p1["reels"][5]["state"], "FAULT");
  EXPECT_EQ(p1["reels"][5]["fault_names"], "cable-cut,e-stop");
  EXPECT_FALSE(p1["reels"][3]["live"].get<bool>()) << "50 cycles without a status: not live";
  EXPECT_TRUE(p1["reels"][2]["live"].get<bool>());
  EXPECT_EQ(j["bridge"]["cycles"].get<std::uint64_t>(), 12345U);
  EXPECT_TRUE(j["bridge"]["live"].get<bool>());
  EXPECT_FALSE(j["vem"]["live"].get<bool>());
  EXPECT_DOUBLE_EQ(j["vem"]["age_ms"].get<double>(), -1.0);
}

TEST(DashboardState, ReelWatchdogCountersBusSplitAndPlatformSummaryReachTheJson) {
  dashboard::Snapshot s;
  const std::int64_t now = 9'000'000'000LL;
  s.reel_count[0] = 8;
  s.reels_rx_ns[0] = now - 10'000'000LL;
  for (std::uint8_t i = 0; i < 8; ++i) {
    cdli_msg_ReelEntry& e = s.reels[0][i];
    e.node = i;
    e.state = 4;  // ACTIVE
    e.age_cycles = 1;
    e.heartbeat_age_cycles = 40;
  }
  s.reels[0][2].state = 5;              // TIMEOUT
  s.reels[0][6].state = 6;              // FAULT
  s.reels[0][6].age_cycles = 11;        // one cycle past the live rule
  s.reels[0][3].host_timeouts = 65535;  // saturated
  s.reels[0][3].period_misses = 12;
  s.reels[0][3].reel_rx_errors = 4;
  s.reels[0][3].wdg_withheld = 255;
  s.reels[0][3].reset_cause = 3;
  s.reels[0][4].reset_cause = 200;  // not a cause the HAL knows
  s.reels[0][5].heartbeat_age_cycles = dashboard::kHeartbeatLiveCycles + 1U;
  s.reels_head[0].bus_rx_frames[1] = 123456;
  s.reels_head[0].bus_rx_errors[1] = 2;
  s.reels_head[0].bus_rx_no_epoch[1] = 330;
  s.reels_head[0].bus_rx_foreign[1] = 9000;
  s.stats.can_rx_rejects = 2;
  s.stats.can_rx_no_epoch = 330;
  s.stats.can_rx_foreign = 9000;
  // Two platform samples: the machine's state is the newer one's.
  s.platform[0].host_state = 5;  // SAFE_STOP, newer
  s.platform_rx_ns[0] = now - 5'000'000LL;
  s.platform[1].host_state = 4;
  s.platform_rx_ns[1] = now - 15'000'000LL;
  const json j = json::parse(dashboard::state_json(s, now, false));
  EXPECT_EQ(j["machine"]["host_state"], "SAFE_STOP");
  const json& p0 = j["platforms"][0];
  EXPECT_EQ(p0["reel_summary"], "6 ACTIVE, 1 TIMEOUT, 1 FAULT");
  EXPECT_EQ(p0["reels_alive"].get<int>(), 7);
  const json& r3 = p0["reels"][3];
  EXPECT_EQ(r3["host_timeouts"].get<int>(), 65535);
  EXPECT_EQ(r3["period_misses"].get<int>(), 12);
  EXPECT_EQ(r3["reel_rx_errors"].get<int>(), 4);
  EXPECT_EQ(r3["wdg_withheld"].get<int>(), 255);
  EXPECT_EQ(r3["reset_cause"], "watchdog");
  EXPECT_TRUE(r3["heartbeat_live"].get<bool>());
  EXPECT_EQ(p0["reels"][4]["reset_cause"], "unknown");
  EXPECT_FALSE(p0["reels"][5]["heartbeat_live"].get<bool>()) << "counters older than 2.5 heartbeats are shown as old";
  EXPECT_EQ(p0["reels"][0]["host_timeouts"].get<int>(), 0);
  EXPECT_EQ(p0["buses"][1]["frames"].get<std::uint32_t>(), 123456U);
  EXPECT_EQ(p0["buses"][1]["errors"].get<std::uint32_t>(), 2U);
  EXPECT_EQ(p0["buses"][1]["no_epoch"].get<std::uint32_t>(), 330U);
  EXPECT_EQ(p0["buses"][1]["foreign"].get<std::uint32_t>(), 9000U);
  EXPECT_EQ(p0["buses"][0]["errors"].get<std::uint32_t>(), 0U);
  EXPECT_EQ(j["bridge"]["can_rx_errors"].get<std::uint32_t>(), 2U);
  EXPECT_EQ(j["bridge"]["can_rx_no_epoch"].get<std::uint32_t>(), 330U);
  EXPECT_EQ(j["bridge"]["can_rx_foreign"].get<std::uint32_t>(), 9000U);
  EXPECT_EQ(j["platforms"][1]["reel_summary"], "no reels");
}

TEST(DashboardState, MachineStateIsUnknownBeforeAnyPlatformSample) {
  dashboard::Snapshot s;
  const json j = json::parse(dashboard::state_json(s, 1'000'000'000LL, false));
  EXPECT_EQ(j["machine"]["host_state"], "UNKNOWN");
  EXPECT_FALSE(j["machine"]["live"].get<bool>());
  EXPECT_DOUBLE_EQ(j["machine"]["age_ms"].get<double>(), -1.0);
  // Every reset cause by name, against the HAL's order (0 power-on .. 5 unknown).
  const char* names[] = {"power-on", "pin", "software", "watchdog", "brown-out", "unknown"};
  for (std::uint8_t c = 0; c < 6; ++c) EXPECT_STREQ(dashboard::reset_cause_name(c), names[c]);
}

TEST(DashboardState, BridgeIsNotLiveWhenItsStatsAreOlderThan500MsOrItsWriterIsGone) {
  dashboard::Snapshot s;
  const std::int64_t now = 5'000'000'000LL;
  s.stats_rx_ns = now - dashboard::kStaleNs;  // exactly 500 ms: stale
  s.bridge_alive_writers = 1;
  EXPECT_FALSE(json::parse(dashboard::state_json(s, now, false))["bridge"]["live"].get<bool>());
  s.stats_rx_ns = now - dashboard::kStaleNs + 1;
  EXPECT_TRUE(json::parse(dashboard::state_json(s, now, false))["bridge"]["live"].get<bool>());
  s.bridge_alive_writers = 0;  // liveliness lost, however fresh the last sample
  EXPECT_FALSE(json::parse(dashboard::state_json(s, now, false))["bridge"]["live"].get<bool>());
}

TEST(DashboardState, FaultNamesMatchTheProtocolTableBitByBit) {
  EXPECT_EQ(dashboard::fault_names(0), "");
  for (std::uint16_t b = 0; b < 16; ++b) {
    EXPECT_EQ(dashboard::fault_names(static_cast<std::uint16_t>(1U << b)), protocol::kFaultBitNames[b]);
  }
  EXPECT_EQ(dashboard::fault_names(0xFFFF).size(), [] {
    std::size_t n = 15;  // commas
    for (const char* s : protocol::kFaultBitNames) n += std::strlen(s);
    return n;
  }());
  EXPECT_STREQ(dashboard::reel_state_name(7), "ESTOP");
  EXPECT_STREQ(dashboard::reel_state_name(200), "UNKNOWN");
  EXPECT_STREQ(dashboard::host_state_name(6), "ESTOP");
}

TEST(DashboardState, EventLogIsNewestFirstBoundedAndEscapesText) {
  dashboard::Snapshot s;
  for (std::uint32_t i = 0; i < dashboard::kMaxEvents + 30U; ++i) {
    cdli_msg_SafetyEvent e{};
    e.seq = i;
    e.severity = 2;
    (void)std::snprintf(e.text, sizeof(e.text), "event %u \"quoted\" <b>", i);
    dashboard::add_event(s, e, 1000 + i);
  }
  ASSERT_EQ(s.events.size(), dashboard::kMaxEvents);
  EXPECT_EQ(s.events.front().seq, dashboard::kMaxEvents + 29U);
  EXPECT_EQ(s.events.back().seq, 30U);
  const json j = json::parse(dashboard::state_json(s, 0, false));
  ASSERT_EQ(j["events"].size(), 50U);
  EXPECT_EQ(j["events"][0]["seq"].get<std::uint32_t>(), dashboard::kMaxEvents + 29U);
  EXPECT_EQ(j["events"][0]["text"], "event 229 \"quoted\" <b>");
  // A text that fills the bounded string without a terminator is cut at its bound, not read past.
  cdli_msg_SafetyEvent full{};
  std::memset(full.text, 'x', sizeof(full.text));
  dashboard::add_event(s, full, 0);
  EXPECT_EQ(s.events.front().text.size(), sizeof(full.text));
}

TEST(DashboardState, GeometryJsonCarriesAnchorsAndWorkspace) {
  dashboard::Snapshot s;
  EXPECT_FALSE(json::parse(dashboard::geometry_json(s))["valid"].get<bool>());
  s.have_geometry = true;
  s.geometry.anchor_m[1][7][2] = 2.75;
  s.geometry.ws_hi_m[0][0] = 0.4;
  s.geometry.frame_m[1] = 3.0;
  const json g = json::parse(dashboard::geometry_json(s));
  EXPECT_TRUE(g["valid"].get<bool>());
  EXPECT_DOUBLE_EQ(g["platforms"][1]["anchor_m"][7][2].get<double>(), 2.75);
  EXPECT_DOUBLE_EQ(g["platforms"][0]["ws_hi_m"][0].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(g["frame_m"][1].get<double>(), 3.0);
}
