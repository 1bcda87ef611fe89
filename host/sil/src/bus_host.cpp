// SPDX-License-Identifier: Apache-2.0
#include "cdli/sil/bus_host.hpp"

#include <cmath>

namespace cdli::sil {

using protocol::Command;
using protocol::MsgId;

namespace {
constexpr std::uint32_t kHeartbeatCycles = 100U;
constexpr std::uint8_t kBridge = static_cast<std::uint8_t>(protocol::Sender::kBridge);
}  // namespace

BusHost::BusHost(can::CanPort& port, int first_node, const std::array<double, kReelsPerBus>& home_length_m,
                 std::uint16_t epoch)
    : port_(port), first_node_(first_node), home_length_m_(home_length_m), epoch_(epoch) {}

template <typename T>
void BusHost::send_msg(const T& m, std::uint8_t node, std::uint16_t epoch) {
  can::Frame f;
  if (protocol::encode(m, node, epoch, f).ok()) {
    (void)port_.send(f);
  }
}

void BusHost::command(int slot, Command c, std::int32_t arg) {
  protocol::ReelCommand m{};
  m.sender = kBridge;
  m.command = static_cast<std::uint8_t>(c);
  m.arg = arg;
  m.seq = cmd_seq_++;
  send_msg(m, static_cast<std::uint8_t>(first_node_ + slot), epoch_);
}

void BusHost::receive() {
  can::Frame f;
  for (int i = 0; i < 256 && port_.receive(f) == can::PortStatus::kOk; ++i) {
    const protocol::Classified c = protocol::classify(f.id);
    if ((c.spec == nullptr) || (c.node >= node_hb_.size())) {
      ++rx_.unknown_id;
      continue;
    }
    std::uint8_t n = 0U;
    switch (c.id) {
      case MsgId::NodeHeartbeat: {
        protocol::NodeHeartbeat hb{};
        if (protocol::receive(f, node_hb_[c.node], rx_, hb, n)) {
          (void)node_data_[c.node].announce_epoch(hb.epoch);
        }
        break;
      }
      case MsgId::ReelStatus: {
        protocol::ReelStatus s{};
        const int slot = static_cast<int>(c.node) - first_node_;
        if ((slot < 0) || (slot >= kReelsPerBus)) {
          ++rx_.unknown_id;
          break;
        }
        if (protocol::receive(f, node_data_[c.node], rx_, s, n)) {
          auto& v = reels_[static_cast<std::size_t>(slot)];
          v.status = s;
          v.seen = true;
          v.age_cycles = 0U;
        }
        break;
      }
      case MsgId::FtWrench: {
        protocol::FtWrench w{};
        if (protocol::receive(f, node_data_[protocol::kFtNode], rx_, w, n)) {
          ft_ = w;
          ft_seen_ = true;
        }
        break;
      }
      case MsgId::ImuSample: {
        protocol::ImuSample s{};
        if (protocol::receive(f, node_data_[protocol::kImuNode], rx_, s, n)) {
          imu_ = s;
        }
        break;
      }
      default:
        break;  // telemetry, self-test results, parameter answers: not used by the SIL host
    }
  }
  bool all = true;
  for (auto& v : reels_) {
    if (v.age_cycles < 1000000U) ++v.age_cycles;
    all = all && v.seen && (v.status.state == static_cast<std::uint8_t>(protocol::ReelState::kActive));
  }
  all_active_once_ = all_active_once_ || all;
}

void BusHost::send(const std::array<float, kReelsPerBus>& tension_N, bool stop) {
  if ((cycle_ % kHeartbeatCycles) == 0U) {
    protocol::HostHeartbeat hb{};
    hb.epoch = epoch_;
    hb.state = 4U;
    hb.seq = hb_seq_++;
    send_msg(hb, kBridge, 0U);
  }
  for (int i = 0; i < kReelsPerBus; ++i) {
    if (cycle_ == kHomeCycle) {
      command(i, Command::kSetLengthOffset,
              static_cast<std::int32_t>(std::lround(home_length_m_[static_cast<std::size_t>(i)] * 1.0e6)));
    }
    if (cycle_ == kArmCycle) {
      command(i, Command::kArm, 0);
    }
  }
  if (cycle_ >= kArmCycle) {
    protocol::TensionSetpoints sp{};
    const bool track = (cycle_ >= kTrackCycle) && !stop;
    sp.mode = static_cast<std::uint8_t>(stop    ? protocol::SetpointMode::kControlledStop
                                        : track ? protocol::SetpointMode::kTrack
                                                : protocol::SetpointMode::kHoldMinimum);
    sp.reel_mask = static_cast<std::uint8_t>(0x0FU << static_cast<unsigned>(first_node_));
    sp.cycle = static_cast<std::uint16_t>(cycle_ & 0xFFFFU);
    sp.tension_N.fill(0.0F);
    for (int i = 0; i < kReelsPerBus; ++i) {
      const int slot = first_node_ + i;
      sp.tension_N[static_cast<std::size_t>(slot)] = tension_N[static_cast<std::size_t>(i)];
    }
    sp.seq = sp_seq_++;
    send_msg(sp, 0U, epoch_);
  }
  ++cycle_;
}

void SensorNode::heartbeat() {
  if ((cycle_ % kHeartbeatCycles) == 0U) {
    protocol::NodeHeartbeat hb{};
    hb.fw_version = 0x000100U;
    hb.epoch = epoch_;
    hb.state = 4U;
    hb.uptime_s = static_cast<std::uint16_t>(cycle_ / 1000U);
    hb.seq = hb_seq_++;
    can::Frame f;
    if (protocol::encode(hb, node_, 0U, f).ok()) (void)port_.send(f);
  }
  ++cycle_;
}

namespace {
float clampf(double v, double lim) {
  return static_cast<float>(std::fmax(-lim, std::fmin(lim, v)));
}
}  // namespace

void SensorNode::send_ft(const std::array<double, 6>& w) {
  heartbeat();
  protocol::FtWrench m{};
  bool sat = false;
  for (std::size_t i = 0; i < 3; ++i) {
    m.force_N_PF[i] = clampf(w[i], 2999.0);
    m.moment_Nm_PF[i] = clampf(w[3 + i], 319.0);
    sat = sat || (std::fabs(w[i]) > 2999.0) || (std::fabs(w[3 + i]) > 319.0);
  }
  m.status = sat ? 1U : 0U;
  m.seq = seq_++;
  can::Frame f;
  if (protocol::encode(m, platform_, epoch_, f).ok()) (void)port_.send(f);
}

void SensorNode::send_imu(const std::array<double, 3>& a, const std::array<double, 3>& g) {
  heartbeat();
  protocol::ImuSample m{};
  for (std::size_t i = 0; i < 3; ++i) {
    m.accel_mps2[i] = clampf(a[i], 159.0);
    m.gyro_radps[i] = clampf(g[i], 39.0);
  }
  m.seq = seq_++;
  can::Frame f;
  if (protocol::encode(m, platform_, epoch_, f).ok()) (void)port_.send(f);
}

}  // namespace cdli::sil
