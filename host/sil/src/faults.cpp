// SPDX-License-Identifier: Apache-2.0
#include "cdli/sil/faults.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <string>

namespace cdli::sil {

namespace {
constexpr std::array<const char*, static_cast<std::size_t>(FaultKind::kCount)> kNames = {
    "cable-cut", "adc-stuck",   "adc-rail-low", "adc-rail-high", "encoder-loss", "reel-silent",
    "can-drop",  "can-corrupt", "can-delay",    "vem-silent",    "wrench-spike", "push-out",
};

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  const std::string tmp(s);
  char* end = nullptr;
  out = std::strtod(tmp.c_str(), &end);
  return (end == tmp.c_str() + tmp.size()) && std::isfinite(out);
}
bool parse_int(std::string_view s, int& out) {
  const auto* b = s.data();
  const auto* e = s.data() + s.size();
  const auto r = std::from_chars(b, e, out);
  return !s.empty() && (r.ec == std::errc{}) && (r.ptr == e);
}
}  // namespace

const char* to_string(FaultKind k) {
  const auto i = static_cast<std::size_t>(k);
  return (i < kNames.size()) ? kNames[i] : "unknown";
}

std::string parse_fault(std::string_view text, FaultSpec& out) {
  const std::string where = "--fault " + std::string(text) + ": ";
  const auto at = text.find('@');
  if (at == std::string_view::npos) {
    return where + "expected KIND@T_S[,key=value...]";
  }
  const std::string_view kind = text.substr(0, at);
  FaultSpec f{};
  bool found = false;
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kind == kNames[i]) {
      f.kind = static_cast<FaultKind>(i);
      found = true;
    }
  }
  if (!found) {
    std::string list;
    for (const char* n : kNames) list += std::string(list.empty() ? "" : ", ") + n;
    return where + "unknown kind '" + std::string(kind) + "' (one of " + list + ")";
  }
  std::string_view rest = text.substr(at + 1);
  const auto comma = rest.find(',');
  const std::string_view t = rest.substr(0, comma);
  if (!parse_double(t, f.t_s) || (f.t_s < 0.0)) {
    return where + "time '" + std::string(t) + "' is not a number >= 0 (seconds)";
  }
  rest = (comma == std::string_view::npos) ? std::string_view{} : rest.substr(comma + 1);
  while (!rest.empty()) {
    const auto c = rest.find(',');
    const std::string_view kv = rest.substr(0, c);
    rest = (c == std::string_view::npos) ? std::string_view{} : rest.substr(c + 1);
    const auto eq = kv.find('=');
    if (eq == std::string_view::npos) {
      return where + "'" + std::string(kv) + "' is not key=value";
    }
    const std::string_view key = kv.substr(0, eq);
    const std::string_view val = kv.substr(eq + 1);
    bool ok = true;
    if (key == "reel") {
      ok = parse_int(val, f.reel) && (f.reel >= 0) && (f.reel < 16);
      if (!ok) return where + "reel must be 0..15";
    } else if (key == "bus") {
      ok = parse_int(val, f.bus) && (f.bus >= 0) && (f.bus < 4);
      if (!ok) return where + "bus must be 0..3";
    } else if (key == "platform") {
      ok = parse_int(val, f.platform) && (f.platform >= 0) && (f.platform < 2);
      if (!ok) return where + "platform must be 0 or 1";
    } else if (key == "rate") {
      ok = parse_double(val, f.rate) && (f.rate >= 0.0) && (f.rate <= 1.0);
      if (!ok) return where + "rate must be a probability in [0, 1]";
    } else if (key == "delay_ms") {
      ok = parse_double(val, f.delay_ms) && (f.delay_ms >= 0.0) && (f.delay_ms <= 50.0);
      if (!ok) return where + "delay_ms must be in [0, 50]";
    } else if (key == "dur_s") {
      ok = parse_double(val, f.dur_s) && (f.dur_s >= 0.0);
      if (!ok) return where + "dur_s must be a number >= 0";
    } else if (key == "force_N") {
      ok = parse_double(val, f.force_N);
      if (!ok) return where + "force_N must be a number";
    } else {
      return where + "unknown key '" + std::string(key) + "' (reel, bus, platform, rate, delay_ms, dur_s, force_N)";
    }
  }
  if (is_reel_fault(f.kind) && (f.reel < 0)) {
    return where + "needs reel=0..15";
  }
  if (is_can_fault(f.kind) && (f.bus < 0)) {
    return where + "needs bus=0..3";
  }
  if ((f.kind == FaultKind::kCanDrop || f.kind == FaultKind::kCanCorrupt) && (f.rate <= 0.0)) {
    return where + "needs rate=(0, 1]";
  }
  if ((f.kind == FaultKind::kCanDelay) && (f.delay_ms <= 0.0)) {
    return where + "needs delay_ms=(0, 50]";
  }
  if ((f.kind == FaultKind::kWrenchSpike || f.kind == FaultKind::kPushOut) && (f.platform < 0)) {
    return where + "needs platform=0|1";
  }
  if (f.kind == FaultKind::kWrenchSpike && f.force_N == 0.0) f.force_N = 3000.0;
  if (f.kind == FaultKind::kWrenchSpike && f.dur_s == 0.0) f.dur_s = 0.05;
  if (f.kind == FaultKind::kPushOut && f.force_N == 0.0) f.force_N = 300.0;
  if (f.kind == FaultKind::kPushOut && f.dur_s == 0.0) f.dur_s = 1.0;
  out = f;
  return {};
}

}  // namespace cdli::sil
