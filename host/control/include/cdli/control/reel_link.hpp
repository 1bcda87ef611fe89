// SPDX-License-Identifier: Apache-2.0
#pragma once
// The host side of one reel bus: the bridge's E2E sender streams (one epoch, a sequence counter
// per stream), its HostHeartbeat, the TensionSetpoints broadcast every cycle, ReelCommands;
// and the receive path for the bus's ReelStatus, NodeHeartbeat, FtWrench and ImuSample frames
// through protocol::receive, every rejection counted, each node's freshness tracked as an age
// in cycles. Allocation-free after construction; never blocks (a full TX queue is counted).
//
// Shipped layout (docs/protocol.md, host/tools/busload): 2 buses per platform, reels 0-3 and
// the F/T node on the first, reels 4-7 and the IMU node on the second. Node indices are the
// platform's (0-7): a reel's setpoint slot and its CAN ID offset.
#include <array>
#include <cstdint>

#include "cdli/can/can_port.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"

namespace cdli::control {

inline constexpr int kReelsPerPlatform = 8;
inline constexpr std::uint32_t kNeverSeen = 0xFFFFFFFFU;  // an age for a node never heard

// The host state as HostHeartbeat carries it (protocol field `state`).
enum class HostState : std::uint8_t { kBoot = 0, kSelfTest, kReady, kArmed, kActive, kSafeStop, kEStop };
[[nodiscard]] const char* to_string(HostState s) noexcept;

struct ReelLinkConfig {
  std::uint8_t platform{0};    // 0 left, 1 right: the FtWrench/ImuSample ID offset, e-stop mask bit
  std::uint8_t first_node{0};  // the reels of this bus: first_node .. first_node + reel_count - 1
  std::uint8_t reel_count{4};
  bool ft_node{true};                          // the F/T node (node 8) is on this bus
  bool imu_node{false};                        // the IMU node (node 9) is on this bus
  std::uint16_t epoch{0x1001};                 // the bridge's epoch (draw anew at each start)
  std::uint32_t heartbeat_period_cycles{100};  // 10 Hz at 1 kHz, and once at once
  std::uint32_t max_rx_per_cycle{64};          // bounds the receive work of one cycle
};

// The newest accepted frames of one node and how old they are (cycles since accepted; 0 = this
// cycle's poll accepted one).
struct ReelFeedback {
  protocol::ReelStatus status{};
  protocol::NodeHeartbeat heartbeat{};
  std::uint32_t status_age{kNeverSeen};
  std::uint32_t heartbeat_age{kNeverSeen};
  std::uint64_t statuses{0};
  std::uint64_t heartbeats{0};
};

struct SensorFeedback {
  protocol::FtWrench ft{};
  protocol::ImuSample imu{};
  protocol::NodeHeartbeat ft_heartbeat{};
  protocol::NodeHeartbeat imu_heartbeat{};
  std::uint32_t ft_age{kNeverSeen};
  std::uint32_t imu_age{kNeverSeen};
  std::uint32_t ft_heartbeat_age{kNeverSeen};
  std::uint32_t imu_heartbeat_age{kNeverSeen};
};

struct LinkCounters {
  std::uint64_t tx_frames{0};
  std::uint64_t tx_failed{0};  // refused by the port (full queue, bus-off) or by the codec
  std::uint64_t rx_frames{0};
  std::uint64_t rx_foreign{0};  // a valid frame this link does not listen to (another node, a host frame)
};

class ReelLink {
 public:
  ReelLink(can::CanPort& port, const ReelLinkConfig& cfg);

  // Start of a cycle: ages every node by one cycle, then drains up to max_rx_per_cycle frames.
  void poll();
  // The HostHeartbeat: sent on the first call and then every heartbeat_period_cycles calls
  // (call once per cycle, before the setpoints); `force` sends it now.
  bool heartbeat(HostState state, bool force = false);
  // The TensionSetpoints broadcast: slots of this bus's reels, reel_mask for them; tension_N is
  // platform-indexed (slot i = node i). Values are clamped to the wire range [0, 3000] N and a
  // non-finite value is sent as 0 with mode kHoldMinimum (the reel then holds tau_min).
  bool setpoints(protocol::SetpointMode mode, const std::array<double, kReelsPerPlatform>& tension_N,
                 std::uint16_t cycle);
  // One ReelCommand to `node` (must be on this bus), as the bridge. arg: the cable length in um
  // for kSetLengthOffset (the firmware sets the current encoder position to that length).
  bool command(std::uint8_t node, protocol::Command c, std::int32_t arg = 0);
  // The EStop broadcast (the bridge's; repeat it at 20 Hz while the stop lasts).
  bool estop(std::uint8_t reason, std::uint8_t platform_mask);

  [[nodiscard]] bool has_node(std::uint8_t node) const {
    return node >= cfg_.first_node && node < cfg_.first_node + cfg_.reel_count;
  }
  [[nodiscard]] const ReelFeedback& reel(std::uint8_t node) const { return reels_[node % kReelsPerPlatform]; }
  [[nodiscard]] const SensorFeedback& sensors() const { return sensors_; }
  [[nodiscard]] const ReelLinkConfig& config() const { return cfg_; }
  // Every receive rejection of this link (all streams), by reason.
  [[nodiscard]] const protocol::RxStats& rx_stats() const { return rx_; }
  [[nodiscard]] const LinkCounters& counters() const { return counters_; }
  [[nodiscard]] std::uint8_t last_setpoint_seq() const { return static_cast<std::uint8_t>(sp_seq_ - 1U); }
  [[nodiscard]] can::CanPort& port() { return port_; }

 private:
  template <typename T>
  bool send(const T& msg, std::uint8_t node);
  void dispatch(const can::Frame& f);

  can::CanPort& port_;
  ReelLinkConfig cfg_;
  std::array<ReelFeedback, kReelsPerPlatform> reels_{};
  SensorFeedback sensors_{};
  // Receive streams: per reel its heartbeat and its status; the sensors' the same.
  std::array<protocol::E2eStream, kReelsPerPlatform> reel_hb_{};
  std::array<protocol::E2eStream, kReelsPerPlatform> reel_status_{};
  protocol::E2eStream ft_hb_{};
  protocol::E2eStream ft_{};
  protocol::E2eStream imu_hb_{};
  protocol::E2eStream imu_{};
  protocol::RxStats rx_{};
  LinkCounters counters_{};
  // Send streams: every (message, node) stream has its own counter.
  std::uint8_t hb_seq_{0};
  std::uint8_t sp_seq_{0};
  std::uint8_t estop_seq_{0};
  std::array<std::uint8_t, kReelsPerPlatform> cmd_seq_{};
  std::uint32_t hb_countdown_{0};
};

}  // namespace cdli::control
