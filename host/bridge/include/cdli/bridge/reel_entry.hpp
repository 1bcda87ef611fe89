// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the bridge publishes about one reel and one bus in ReelStates, from the ReelLink's
// feedback and counters: allocation-free, called from the real-time thread at 40 Hz.
#include <cstdint>

#include "Machine.h"
#include "cdli/control/reel_link.hpp"
#include "cdli/protocol/receive.hpp"

namespace cdli::bridge {

// A bus's receive path by reason. Only `errors` means something is wrong on the bus: a frame
// for another listener (an operator's e-stop or heartbeat, reel telemetry, parameter traffic)
// is normal on a shared bus, and a protected frame before its sender's first heartbeat is
// normal for up to one heartbeat period after either side starts.
struct RxSplit {
  std::uint32_t frames{0};
  std::uint32_t errors{0};    // unknown ID, format, DLC, range, CRC or epoch, duplicate, stale
  std::uint32_t no_epoch{0};  // before the sender's heartbeat
  std::uint32_t foreign{0};   // valid, for someone else
};

[[nodiscard]] inline std::uint32_t sat32(std::uint64_t x) {
  return x > 0xFFFFFFFFULL ? 0xFFFFFFFFU : static_cast<std::uint32_t>(x);
}

[[nodiscard]] inline RxSplit split_rx(const protocol::RxStats& rx, const control::LinkCounters& c) {
  RxSplit s;
  s.frames = sat32(c.rx_frames);
  s.errors = sat32(static_cast<std::uint64_t>(rx.unknown_id) + rx.wrong_format + rx.wrong_dlc + rx.out_of_range +
                   rx.bad_crc + rx.duplicate + rx.stale);
  s.no_epoch = rx.no_epoch;
  s.foreign = sat32(c.rx_foreign);
  return s;
}

// One reel's entry: its status, its heartbeat's watchdog counters and their ages. setpoint_N
// and rx_rejects (all rejections on its bus) are the caller's.
inline void fill_reel_entry(std::uint8_t node, const control::ReelFeedback& fb, cdli_msg_ReelEntry& e) {
  e.node = node;
  e.state = fb.status.state;
  e.faults = fb.status.faults;
  e.tension_N = fb.status.tension_N;
  e.length_m = static_cast<float>(fb.status.length_m);
  e.speed_m_s = fb.status.velocity_mps;
  e.age_cycles = fb.status_age;
  e.fw_version = fb.heartbeat.fw_version;
  e.config_hash = fb.heartbeat.config_hash;
  e.heartbeat_age_cycles = fb.heartbeat_age;
  e.host_timeouts = fb.heartbeat.host_timeouts;
  e.period_misses = fb.heartbeat.period_misses;
  e.reel_rx_errors = fb.heartbeat.rx_errors;
  e.wdg_withheld = fb.heartbeat.wdg_withheld;
  e.reset_cause = fb.heartbeat.reset_cause;
}

}  // namespace cdli::bridge
