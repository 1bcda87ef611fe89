// SPDX-License-Identifier: Apache-2.0
#include "busload.hpp"

#include <algorithm>
#include <cstdio>

namespace cdli::tools {

using protocol::kMessages;
using protocol::MessageSpec;
using protocol::RatePer;

FrameBits worst_case_bits(std::uint8_t len, bool fd, bool brs) {
  FrameBits b{};
  if (!fd) {
    // SOF, 11-bit ID, RTR, IDE, r0, DLC(4), data, CRC(15): 34 + 8n bits under dynamic stuffing;
    // then CRC delimiter, ACK, ACK delimiter, EOF(7), IFS(3) = 13 bits unstuffed.
    const std::uint32_t stuffed = 34U + 8U * len;
    b.nominal = stuffed + ((stuffed - 1U) / 4U) + 13U;
    return b;
  }
  // CAN FD, ISO 11898-1:2015, base format.
  // Arbitration: SOF, ID(11), RRS, IDE, FDF, res, BRS = 17 bits at the nominal rate.
  // Data phase: ESI, DLC(4), data = 5 + 8n bits, dynamically stuffed from SOF on; then the
  // stuff count (4) and the CRC (17 for n <= 16, 21 otherwise) with fixed stuff bits: one before
  // the stuff count and one after every 4 bits of count + CRC (6 for CRC-17, 7 for CRC-21).
  // Tail: CRC delimiter, ACK, ACK delimiter, EOF(7), IFS(3) = 13 bits at the nominal rate.
  // Worst-case dynamic stuffing over SOF..data is floor((22 + 8n - 1) / 4); the share the
  // arbitration field can hold (floor(16 / 4) = 4) is charged at the slow rate.
  const std::uint32_t arb = 17U;
  const std::uint32_t data_field = 5U + 8U * len;
  const std::uint32_t stuff_total = (arb + data_field - 1U) / 4U;
  const std::uint32_t stuff_arb = (arb - 1U) / 4U;
  const std::uint32_t crc_len = (len <= 16U) ? 17U : 21U;
  const std::uint32_t fixed_stuff = (crc_len == 17U) ? 6U : 7U;
  const std::uint32_t data_phase = data_field + (stuff_total - stuff_arb) + 4U + crc_len + fixed_stuff;
  const std::uint32_t nominal = arb + stuff_arb + 13U;
  if (brs) {
    b.nominal = nominal;
    b.data = data_phase;
  } else {
    b.nominal = nominal + data_phase;
  }
  return b;
}

double frame_time_s(const FrameBits& b, const BitRates& r) {
  return (static_cast<double>(b.nominal) / r.nominal_bps) + (static_cast<double>(b.data) / r.data_bps);
}

namespace {

void add_traffic(BusLoad& bus, const BitRates& rates, std::uint8_t host_senders, bool reel_traffic) {
  for (std::size_t i = 0U; i < protocol::kMessageCount; ++i) {
    const MessageSpec& m = kMessages[i];
    const auto id = static_cast<protocol::MsgId>(i);
    double instances = 0.0;
    switch (m.rate_per) {
      case RatePer::kPerBus:
        instances = reel_traffic ? 1.0 : 0.0;
        break;
      case RatePer::kPerReel:
        instances = static_cast<double>(bus.reels);
        break;
      case RatePer::kPerFtNode:
        instances = bus.ft ? 1.0 : 0.0;
        break;
      case RatePer::kPerImuNode:
        instances = bus.imu ? 1.0 : 0.0;
        break;
      case RatePer::kPerHost:
        instances = static_cast<double>(host_senders);
        break;
    }
    // Heartbeats come from every node on the bus, sensors included.
    if (id == protocol::MsgId::NodeHeartbeat) {
      instances = static_cast<double>(bus.reels + bus.sensors());
    }
    // A sensor-only bus carries no reel commands, parameters or setpoints, but it does carry
    // the e-stop and host heartbeats (the sensors restart their epochs too).
    if (instances <= 0.0) {
      continue;
    }
    TrafficLine t{};
    t.msg = id;
    t.frames_per_s = instances * m.rate_hz;
    t.bits = worst_case_bits(m.dlc, m.fd, m.fd);
    t.load = t.frames_per_s * frame_time_s(t.bits, rates);
    bus.load += t.load;
    bus.lines.push_back(t);
  }
}

}  // namespace

std::vector<BusLoad> bus_loads(const BusLayout& layout, const BitRates& rates) {
  std::vector<BusLoad> out;
  const std::uint8_t per = layout.reels_per_bus();
  for (std::uint8_t b = 0U; b < layout.reel_buses; ++b) {
    BusLoad bus{};
    char name[32];
    (void)std::snprintf(name, sizeof(name), "reels %u-%u", static_cast<unsigned>(b * per),
                        static_cast<unsigned>(b * per + per - 1U));
    bus.bus = name;
    bus.reels = per;
    if (!layout.sensor_bus) {
      // One bus: both sensors on it. Two buses: the F/T on the first, the IMU on the second.
      bus.ft = (b == 0U);
      bus.imu = (layout.reel_buses == 1U) || (b == 1U);
    }
    add_traffic(bus, rates, kHostSenders, true);
    out.push_back(std::move(bus));
  }
  if (layout.sensor_bus) {
    BusLoad bus{};
    bus.bus = "sensors";
    bus.ft = true;
    bus.imu = true;
    add_traffic(bus, rates, kHostSenders, false);
    out.push_back(std::move(bus));
  }
  return out;
}

double max_load(const std::vector<BusLoad>& loads) {
  double m = 0.0;
  for (const auto& b : loads) {
    m = std::max(m, b.load);
  }
  return m;
}

const BusLayout* choose_layout(const BitRates& rates) {
  for (const auto& l : kLayouts) {
    if (max_load(bus_loads(l, rates)) <= kMaxBusLoad) {
      return &l;
    }
  }
  return nullptr;
}

std::string busload_report(const BitRates& rates, bool detail) {
  std::string s;
  char line[256];
  (void)std::snprintf(line, sizeof(line),
                      "Worst-case load per bus of one platform, CAN FD %.0f kbit/s arbitration / %.0f kbit/s data, "
                      "11-bit IDs, worst-case bit stuffing; budget %.0f %%.\n\n",
                      rates.nominal_bps / 1e3, rates.data_bps / 1e3, kMaxBusLoad * 100.0);
  s += line;
  const BusLayout* chosen = choose_layout(rates);
  s += "| layout | bus | reels | sensors | load | within budget |\n|---|---|---|---|---|---|\n";
  for (const auto& l : kLayouts) {
    for (const auto& b : bus_loads(l, rates)) {
      (void)std::snprintf(line, sizeof(line), "| %s%s | %s | %u | %u | %.1f %% | %s |\n", l.name,
                          (&l == chosen) ? " (chosen)" : "", b.bus.c_str(), static_cast<unsigned>(b.reels),
                          static_cast<unsigned>(b.sensors()), b.load * 100.0, (b.load <= kMaxBusLoad) ? "yes" : "NO");
      s += line;
    }
  }
  if (chosen == nullptr) {
    s += "\nNo layout meets the budget.\n";
    return s;
  }
  (void)std::snprintf(line, sizeof(line), "\nChosen: %s (the first layout, fewest buses first, within budget).\n",
                      chosen->name);
  s += line;
  if (detail) {
    for (const auto& b : bus_loads(*chosen, rates)) {
      (void)std::snprintf(
          line, sizeof(line),
          "\n%s, bus \"%s\":\n\n| message | DLC | frames/s | bits (nominal + data) | us/frame | load |\n"
          "|---|---|---|---|---|---|\n",
          chosen->name, b.bus.c_str());
      s += line;
      for (const auto& t : b.lines) {
        const MessageSpec& m = protocol::spec(t.msg);
        (void)std::snprintf(line, sizeof(line), "| %s | %u%s | %.0f | %u + %u | %.1f | %.2f %% |\n", m.name,
                            static_cast<unsigned>(m.dlc), m.fd ? " FD" : "", t.frames_per_s,
                            static_cast<unsigned>(t.bits.nominal), static_cast<unsigned>(t.bits.data),
                            frame_time_s(t.bits, rates) * 1e6, t.load * 100.0);
        s += line;
      }
      (void)std::snprintf(line, sizeof(line), "| **total** | | | | | **%.1f %%** |\n", b.load * 100.0);
      s += line;
    }
  }
  return s;
}

}  // namespace cdli::tools
