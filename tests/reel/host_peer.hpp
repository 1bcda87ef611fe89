// SPDX-License-Identifier: Apache-2.0
#pragma once
// A minimal host for reel tests: sends heartbeats, commands, parameter requests and setpoints
// as the bridge and the cli would, and reads the reel's status back, all through the codec.

#include <cstdint>

#include "cdli/can/can_port.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"

namespace cdli::test {

class HostPeer {
 public:
  HostPeer(can::CanPort& port, std::uint8_t node) : port_(port), node_(node) {}

  void heartbeats() {
    send_hb(protocol::Sender::kBridge, kBridgeEpoch, hb_seq_[0]++);
    send_hb(protocol::Sender::kCli, kCliEpoch, hb_seq_[1]++);
  }
  bool command(protocol::Command c, std::int32_t arg = 0) {
    protocol::ReelCommand m{};
    m.sender = static_cast<std::uint8_t>(protocol::Sender::kCli);
    m.command = static_cast<std::uint8_t>(c);
    m.arg = arg;
    m.seq = cmd_seq_++;
    return send(m, node_, kCliEpoch);
  }
  bool param(protocol::ParamOp op, std::uint16_t id, float value) {
    protocol::ParamRequest m{};
    m.sender = static_cast<std::uint8_t>(protocol::Sender::kCli);
    m.op = static_cast<std::uint8_t>(op);
    m.param_id = id;
    m.value = value;
    m.seq = param_seq_++;
    return send(m, node_, kCliEpoch);
  }
  bool setpoint(float tension_N, protocol::SetpointMode mode = protocol::SetpointMode::kTrack) {
    protocol::TensionSetpoints m{};
    m.mode = static_cast<std::uint8_t>(mode);
    m.reel_mask = 0xFFU;
    m.tension_N.fill(tension_N);
    m.seq = sp_seq_++;
    return send(m, 0U, kBridgeEpoch);
  }
  // Drains the port; keeps the newest status of our node (decoded under its heartbeat's epoch).
  void poll() {
    can::Frame f;
    for (int i = 0; i < 256 && port_.receive(f) == can::PortStatus::kOk; ++i) {
      const protocol::Classified c = protocol::classify(f.id);
      if (c.spec == nullptr || c.node != node_) continue;
      std::uint8_t n = 0U;
      if (c.id == protocol::MsgId::NodeHeartbeat) {
        protocol::NodeHeartbeat hb{};
        if (protocol::receive(f, reel_hb_, stats_, hb, n)) {
          (void)status_stream_.announce_epoch(hb.epoch);
          (void)resp_stream_.announce_epoch(hb.epoch);
          heartbeat = hb;
          ++heartbeats_seen;
        }
      } else if (c.id == protocol::MsgId::ReelStatus) {
        protocol::ReelStatus s{};
        if (protocol::receive(f, status_stream_, stats_, s, n)) {
          status = s;
          ++statuses_seen;
        }
      } else if (c.id == protocol::MsgId::ParamResponse) {
        protocol::ParamResponse r{};
        if (protocol::receive(f, resp_stream_, stats_, r, n)) {
          response = r;
          ++responses_seen;
        }
      }
    }
  }

  protocol::NodeHeartbeat heartbeat{};
  protocol::ReelStatus status{};
  protocol::ParamResponse response{};
  std::uint32_t heartbeats_seen{0U};
  std::uint32_t statuses_seen{0U};
  std::uint32_t responses_seen{0U};
  [[nodiscard]] const protocol::RxStats& stats() const { return stats_; }

  static constexpr std::uint16_t kBridgeEpoch = 0xB00BU;
  static constexpr std::uint16_t kCliEpoch = 0xC11CU;

 private:
  template <typename T>
  bool send(const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    if (!protocol::encode(m, node, epoch, f).ok()) return false;
    return port_.send(f) == can::PortStatus::kOk;
  }
  void send_hb(protocol::Sender s, std::uint16_t epoch, std::uint8_t seq) {
    protocol::HostHeartbeat hb{};
    hb.epoch = epoch;
    hb.seq = seq;
    (void)send(hb, static_cast<std::uint8_t>(s), 0U);
  }

  can::CanPort& port_;
  std::uint8_t node_;
  std::uint8_t hb_seq_[2]{};
  std::uint8_t cmd_seq_{0U};
  std::uint8_t param_seq_{0U};
  std::uint8_t sp_seq_{0U};
  protocol::E2eStream reel_hb_{};
  protocol::E2eStream status_stream_{};
  protocol::E2eStream resp_stream_{};
  protocol::RxStats stats_{};
};

}  // namespace cdli::test
