// SPDX-License-Identifier: Apache-2.0
#pragma once
// Worst-case CAN FD bus load of a platform's periodic schedule, from the message table.

#include <cstdint>
#include <string>
#include <vector>

#include "cdli/protocol/protocol.hpp"

namespace cdli::tools {

struct BitRates {
  double nominal_bps{1.0e6};  // arbitration phase (REFERENCE-MACHINE.md)
  double data_bps{5.0e6};     // data phase with BRS
};

// Bits of one frame with an 11-bit ID and worst-case bit stuffing, split by phase.
struct FrameBits {
  std::uint32_t nominal{0U};  // sent at the arbitration rate
  std::uint32_t data{0U};     // sent at the data rate (0 for classic frames and FD without BRS)
};

[[nodiscard]] FrameBits worst_case_bits(std::uint8_t len, bool fd, bool brs);
[[nodiscard]] double frame_time_s(const FrameBits& b, const BitRates& r);

// How a platform's 8 reels and its F/T and IMU nodes are spread over CAN buses.
struct BusLayout {
  const char* name;
  std::uint8_t reel_buses;  // 1 (8 reels) or 2 (4 reels each)
  bool sensor_bus;          // F/T and IMU on a bus of their own
  [[nodiscard]] std::uint8_t reels_per_bus() const { return static_cast<std::uint8_t>(8U / reel_buses); }
};

// Candidates in order of preference: fewest buses first.
inline constexpr BusLayout kLayouts[] = {
    {"1x8", 1U, false},
    {"1x8+sensor-bus", 1U, true},
    {"2x4", 2U, false},
    {"2x4+sensor-bus", 2U, true},
};

inline constexpr double kMaxBusLoad = 0.60;
inline constexpr std::uint8_t kHostSenders = 3U;  // bridge, dashboard, cli

struct TrafficLine {
  protocol::MsgId msg;
  double frames_per_s;
  FrameBits bits;
  double load;  // fraction of the bus
};

struct BusLoad {
  std::string bus;  // "reels 0-3", "sensors", ...
  std::uint8_t reels{0U};
  bool ft{false};   // the F/T node is on this bus
  bool imu{false};  // the IMU node is on this bus
  [[nodiscard]] std::uint8_t sensors() const { return static_cast<std::uint8_t>((ft ? 1U : 0U) + (imu ? 1U : 0U)); }
  std::vector<TrafficLine> lines;
  double load{0.0};
};

[[nodiscard]] std::vector<BusLoad> bus_loads(const BusLayout& layout, const BitRates& rates = {});
[[nodiscard]] double max_load(const std::vector<BusLoad>& loads);
// The first layout (in preference order) whose every bus is within kMaxBusLoad.
[[nodiscard]] const BusLayout* choose_layout(const BitRates& rates = {});
// The printed table (Markdown), every layout, and the choice.
[[nodiscard]] std::string busload_report(const BitRates& rates = {}, bool detail = true);

}  // namespace cdli::tools

namespace cdli::tools {
// The shipped schedule: two buses of four reels per platform, the F/T node on the first and
// the IMU node on the second (see `cdli-can busload`; one 8-reel bus exceeds 60 %).
inline constexpr const BusLayout& kShippedLayout = kLayouts[2];
}  // namespace cdli::tools
