// SPDX-License-Identifier: Apache-2.0
#pragma once
// The candump log format of can-utils, both directions:
//   (1436509052.249713) vcan0 123#DEADBEEF         classic frame
//   (1436509052.249713) vcan0 123##1DEADBEEF       CAN FD frame; the hex digit after ## holds
//                                                   the FD flags (1 = BRS, 2 = ESI)
// and a human-readable decode of every field through the message table.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

#include "cdli/can/frame.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::tools {

struct LogLine {
  double timestamp_s{0.0};
  std::string iface;
  can::Frame frame;
};

[[nodiscard]] std::string format_candump(const LogLine& l);
// Parses one line; false with `error` set on anything malformed (never throws).
[[nodiscard]] bool parse_candump(std::string_view line, LogLine& out, std::string& error);

// Stateful decoder for a capture: it learns each sender's epoch from the heartbeats it sees
// so that implicit-epoch CRCs can be verified; before that it says so.
class FrameDecoder {
 public:
  [[nodiscard]] std::string describe(const can::Frame& f);

 private:
  std::map<std::uint32_t, std::uint16_t> epochs_;  // key: stream (heartbeat ID)
};

}  // namespace cdli::tools
