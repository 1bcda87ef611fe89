// SPDX-License-Identifier: Apache-2.0
#include "cdli/control/reel_link.hpp"

#include <cmath>

namespace cdli::control {

using namespace cdli::protocol;

const char* to_string(HostState s) noexcept {
  switch (s) {
    case HostState::kBoot:
      return "BOOT";
    case HostState::kSelfTest:
      return "SELF_TEST";
    case HostState::kReady:
      return "READY";
    case HostState::kArmed:
      return "ARMED";
    case HostState::kActive:
      return "ACTIVE";
    case HostState::kSafeStop:
      return "SAFE_STOP";
    case HostState::kEStop:
      return "ESTOP";
  }
  return "?";
}

namespace {
void age(std::uint32_t& a) {
  if (a != kNeverSeen) ++a;
}
}  // namespace

ReelLink::ReelLink(can::CanPort& port, const ReelLinkConfig& cfg) : port_(port), cfg_(cfg) {
  if (cfg_.first_node >= kReelsPerPlatform) cfg_.first_node = 0;
  if (cfg_.first_node + cfg_.reel_count > kReelsPerPlatform) {
    cfg_.reel_count = static_cast<std::uint8_t>(kReelsPerPlatform - cfg_.first_node);
  }
  if (cfg_.heartbeat_period_cycles == 0) cfg_.heartbeat_period_cycles = 1;
}

template <typename T>
bool ReelLink::send(const T& msg, std::uint8_t node) {
  can::Frame f;
  if (!encode(msg, node, cfg_.epoch, f).ok() || port_.send(f) != can::PortStatus::kOk) {
    ++counters_.tx_failed;
    return false;
  }
  ++counters_.tx_frames;
  return true;
}

bool ReelLink::heartbeat(HostState state, bool force) {
  if (!force && hb_countdown_ > 0) {
    --hb_countdown_;
    return true;
  }
  hb_countdown_ = cfg_.heartbeat_period_cycles - 1U;
  HostHeartbeat hb{};
  hb.epoch = cfg_.epoch;
  hb.state = static_cast<std::uint8_t>(state);
  hb.seq = hb_seq_++;
  return send(hb, static_cast<std::uint8_t>(Sender::kBridge));
}

bool ReelLink::setpoints(SetpointMode mode, const std::array<double, kReelsPerPlatform>& tension_N,
                         std::uint16_t cycle) {
  TensionSetpoints m{};
  m.mode = static_cast<std::uint8_t>(mode);
  m.cycle = cycle;
  std::uint8_t mask = 0;
  for (std::uint8_t n = cfg_.first_node; n < cfg_.first_node + cfg_.reel_count; ++n) {
    mask = static_cast<std::uint8_t>(mask | (1U << n));
    const double t = tension_N[n];
    if (!std::isfinite(t)) {
      // Never a made-up number on the wire: the reel holds its pretension instead.
      m.mode = static_cast<std::uint8_t>(SetpointMode::kHoldMinimum);
      m.tension_N[n] = 0.0F;
      continue;
    }
    m.tension_N[n] = static_cast<float>(t < 0.0 ? 0.0 : (t > 3000.0 ? 3000.0 : t));
  }
  m.reel_mask = mask;
  m.seq = sp_seq_++;
  return send(m, 0U);
}

bool ReelLink::command(std::uint8_t node, Command c, std::int32_t arg) {
  if (!has_node(node)) {
    ++counters_.tx_failed;
    return false;
  }
  ReelCommand m{};
  m.sender = static_cast<std::uint8_t>(Sender::kBridge);
  m.command = static_cast<std::uint8_t>(c);
  m.arg = arg;
  m.seq = cmd_seq_[node]++;
  return send(m, node);
}

bool ReelLink::estop(std::uint8_t reason, std::uint8_t platform_mask) {
  EStop m{};
  m.sender = static_cast<std::uint8_t>(Sender::kBridge);
  m.reason = reason;
  m.platform_mask = platform_mask;
  m.epoch = cfg_.epoch;
  m.seq = estop_seq_++;
  return send(m, 0U);
}

void ReelLink::poll() {
  for (auto& r : reels_) {
    age(r.status_age);
    age(r.heartbeat_age);
  }
  age(sensors_.ft_age);
  age(sensors_.imu_age);
  age(sensors_.ft_heartbeat_age);
  age(sensors_.imu_heartbeat_age);
  for (std::uint32_t i = 0; i < cfg_.max_rx_per_cycle; ++i) {
    can::Frame f;
    if (port_.receive(f) != can::PortStatus::kOk) break;
    ++counters_.rx_frames;
    dispatch(f);
  }
}

void ReelLink::dispatch(const can::Frame& f) {
  const Classified c = classify(f.id);
  if (c.spec == nullptr) {
    rx_.record(CodecStatus::kUnknownId);
    return;
  }
  std::uint8_t node = 0;
  switch (c.id) {
    case MsgId::ReelStatus: {
      if (!has_node(c.node)) break;
      ReelStatus s{};
      if (receive(f, reel_status_[c.node], rx_, s, node)) {
        ReelFeedback& r = reels_[c.node];
        r.status = s;
        r.status_age = 0;
        ++r.statuses;
      }
      return;
    }
    case MsgId::NodeHeartbeat: {
      NodeHeartbeat hb{};
      if (has_node(c.node)) {
        if (receive(f, reel_hb_[c.node], rx_, hb, node)) {
          // The heartbeat announces the epoch of the node's other frames.
          (void)reel_status_[c.node].announce_epoch(hb.epoch);
          ReelFeedback& r = reels_[c.node];
          r.heartbeat = hb;
          r.heartbeat_age = 0;
          ++r.heartbeats;
        }
        return;
      }
      if (cfg_.ft_node && c.node == kFtNode) {
        if (receive(f, ft_hb_, rx_, hb, node)) {
          (void)ft_.announce_epoch(hb.epoch);
          sensors_.ft_heartbeat = hb;
          sensors_.ft_heartbeat_age = 0;
        }
        return;
      }
      if (cfg_.imu_node && c.node == kImuNode) {
        if (receive(f, imu_hb_, rx_, hb, node)) {
          (void)imu_.announce_epoch(hb.epoch);
          sensors_.imu_heartbeat = hb;
          sensors_.imu_heartbeat_age = 0;
        }
        return;
      }
      break;
    }
    case MsgId::FtWrench: {
      if (!cfg_.ft_node || c.node != cfg_.platform) break;
      FtWrench w{};
      if (receive(f, ft_, rx_, w, node)) {
        sensors_.ft = w;
        sensors_.ft_age = 0;
      }
      return;
    }
    case MsgId::ImuSample: {
      if (!cfg_.imu_node || c.node != cfg_.platform) break;
      ImuSample s{};
      if (receive(f, imu_, rx_, s, node)) {
        sensors_.imu = s;
        sensors_.imu_age = 0;
      }
      return;
    }
    default:
      break;
  }
  // A frame for someone else (another node's status, another host's command, telemetry):
  // counted apart from the rejections, never decoded here.
  ++counters_.rx_foreign;
}

}  // namespace cdli::control
