// SPDX-License-Identifier: Apache-2.0
#pragma once
// The SIL's host end of one CAN bus (4 reels and one sensor node): heartbeats, the boot
// sequence (home each reel at the known pose while its brake holds, arm, track), the setpoint
// broadcast each cycle, and the receive side through the real codecs with counted rejections,
// per-reel freshness and the sensor frames (F/T on a platform's first bus, IMU on its second).
// Allocation-free after construction; every call is bounded.

#include <array>
#include <cstdint>

#include "cdli/can/can_port.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"
#include "cdli/protocol/receive.hpp"

namespace cdli::sil {

inline constexpr int kReelsPerBus = 4;

struct ReelView {
  protocol::ReelStatus status{};
  bool seen{false};
  std::uint32_t age_cycles{1000000U};  // host cycles since the last accepted status
};

class BusHost {
 public:
  // `first_node`: the node index of slot 0 on this bus (0 or 4); `home_length_m`: the cable
  // length of each of its reels at the homing pose (IKP), sent as the length offset.
  // Boot sequence, in host cycles (1 ms): heartbeat first (the reels accept nothing from an
  // unknown epoch), home while every brake holds the platform at the fixture pose, then arm and
  // track at once (a long PRETENSION at tau_min would dip below it on the loop's undershoot).
  static constexpr std::uint32_t kHomeCycle = 20U;
  static constexpr std::uint32_t kArmCycle = 25U;
  static constexpr std::uint32_t kTrackCycle = 26U;

  BusHost(can::CanPort& port, int first_node, const std::array<double, kReelsPerBus>& home_length_m,
          std::uint16_t epoch);

  // Reads every pending frame (bounded), then ages the per-reel views by one cycle.
  void receive();
  // One host cycle of sending: heartbeat at 10 Hz, the boot sequence, then the setpoints.
  // `tension_N[i]` is slot first_node + i; `stop` sends the controlled-stop mode (hold tau_min).
  void send(const std::array<float, kReelsPerBus>& tension_N, bool stop);

  [[nodiscard]] const ReelView& reel(int i) const { return reels_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] bool ft_fresh() const { return ft_seen_; }
  [[nodiscard]] const protocol::FtWrench& ft() const { return ft_; }
  [[nodiscard]] const protocol::ImuSample& imu() const { return imu_; }
  [[nodiscard]] const protocol::RxStats& rx_stats() const { return rx_; }
  [[nodiscard]] std::uint32_t cycle() const { return cycle_; }
  // True once every reel of the bus reported ACTIVE at least once.
  [[nodiscard]] bool all_active_once() const { return all_active_once_; }

 private:
  template <typename T>
  void send_msg(const T& m, std::uint8_t node, std::uint16_t epoch);
  void command(int slot, protocol::Command c, std::int32_t arg);

  can::CanPort& port_;
  int first_node_;
  std::array<double, kReelsPerBus> home_length_m_;
  std::uint16_t epoch_;
  std::uint32_t cycle_{0U};
  std::uint8_t hb_seq_{0U};
  std::uint8_t sp_seq_{0U};
  std::uint8_t cmd_seq_{0U};
  std::array<ReelView, kReelsPerBus> reels_{};
  std::array<protocol::E2eStream, 10> node_hb_{};  // reels 0..7, F/T 8, IMU 9
  std::array<protocol::E2eStream, 10> node_data_{};
  protocol::RxStats rx_{};
  protocol::FtWrench ft_{};
  protocol::ImuSample imu_{};
  bool ft_seen_{false};
  bool all_active_once_{false};
};

// A platform's sensor node (the F/T node 8 or the IMU node 9) on its bus: its heartbeat at 10 Hz
// and a sample every cycle, encoded with the real codecs.
class SensorNode {
 public:
  SensorNode(can::CanPort& port, std::uint8_t node, std::uint8_t platform, std::uint16_t epoch)
      : port_(port), node_(node), platform_(platform), epoch_(epoch) {}
  void send_ft(const std::array<double, 6>& wrench_sensor);
  void send_imu(const std::array<double, 3>& accel_mps2, const std::array<double, 3>& gyro_radps);

 private:
  void heartbeat();
  can::CanPort& port_;
  std::uint8_t node_;
  std::uint8_t platform_;
  std::uint16_t epoch_;
  std::uint32_t cycle_{0U};
  std::uint8_t seq_{0U};
  std::uint8_t hb_seq_{0U};
};

}  // namespace cdli::sil
