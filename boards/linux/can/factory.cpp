// SPDX-License-Identifier: Apache-2.0
// open_port(): the one place that turns a spec string into a backend, so every tool
// and board accepts the same spellings and prints the same help when one is wrong.

#include <cstdint>
#include <string>
#include <string_view>

#include "can/can_backends.hpp"

namespace cdli::can {
namespace {

constexpr std::string_view kValidForms =
    "expected one of: socketcan:<ifname> (e.g. socketcan:vcan0), "
    "udp:<group>:<port> (e.g. udp:239.255.0.1:47000), "
    "mem:<name> (e.g. mem:bus0)";

OpenResult spec_error(std::string_view spec, std::string_view why) {
  OpenResult r;
  r.error = "invalid CAN port spec \"";
  r.error.append(spec);
  r.error += "\": ";
  r.error.append(why);
  r.error += "; ";
  r.error.append(kValidForms);
  return r;
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0U, prefix.size()) == prefix;
}

// Strict decimal 1..65535: no sign, no spaces, no hex, no leading zero (which some tools read
// as octal: "04700" is 2496 to them), so a typo cannot pick another port.
bool parse_port(std::string_view text, std::uint16_t& out) {
  if (text.empty() || (text.size() > 5U) || (text[0] == '0')) {
    return false;
  }
  std::uint32_t value = 0U;
  for (const char c : text) {
    if ((c < '0') || (c > '9')) {
      return false;
    }
    value = (value * 10U) + static_cast<std::uint32_t>(c - '0');
  }
  if ((value == 0U) || (value > 65535U)) {
    return false;
  }
  out = static_cast<std::uint16_t>(value);
  return true;
}

}  // namespace

OpenResult open_port(std::string_view spec) {
  constexpr std::string_view kSocketCan = "socketcan:";
  constexpr std::string_view kUdp = "udp:";
  constexpr std::string_view kMem = "mem:";

  if (starts_with(spec, kSocketCan)) {
    const std::string_view ifname = spec.substr(kSocketCan.size());
    if (ifname.empty()) {
      return spec_error(spec, "missing interface name after \"socketcan:\"");
    }
    return open_socketcan(ifname);
  }
  if (starts_with(spec, kUdp)) {
    const std::string_view rest = spec.substr(kUdp.size());
    // The port is after the last ':' so the group part can never swallow it.
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string_view::npos) {
      return spec_error(spec, "missing \":<port>\" after the multicast group");
    }
    const std::string_view group = rest.substr(0U, colon);
    const std::string_view port_text = rest.substr(colon + 1U);
    if (group.empty()) {
      return spec_error(spec, "missing multicast group after \"udp:\"");
    }
    std::uint16_t port = 0U;
    if (!parse_port(port_text, port)) {
      std::string why = "port \"";
      why.append(port_text);
      why += "\" is not a decimal number in 1..65535 without leading zeros";
      return spec_error(spec, why);
    }
    return open_udp_bus(group, port);
  }
  if (starts_with(spec, kMem)) {
    const std::string_view name = spec.substr(kMem.size());
    if (name.empty()) {
      return spec_error(spec, "missing bus name after \"mem:\"");
    }
    return open_mem_bus(name);
  }
  return spec_error(spec, "unknown backend");
}

}  // namespace cdli::can
