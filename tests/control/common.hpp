// SPDX-License-Identifier: Apache-2.0
#pragma once
// Helpers of the control tests: the shipped machine, an independent wrench matrix written from
// the geometry (not the library's IKP), and fake reels that speak the protocol by hand.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "can/can_backends.hpp"
#include "cdli/control/platform_controller.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::control::testing {

inline bool quick() {
  const char* q = std::getenv("CDLI_CONTROL_QUICK");
  return q != nullptr && std::atoi(q) != 0;
}

inline const mech::Machine& machine() {
  static const mech::Machine m = [] {
    mech::Machine out;
    const std::string err = mech::load_machine_file(mech::default_config_path(), out);
    if (!err.empty()) ADD_FAILURE() << err;
    return out;
  }();
  return m;
}

// W about the centre of mass from first principles: column i = [u_i; (Q (b_i - r_cm)) x u_i],
// u_i the unit vector from the attachment to the anchor.
inline mech::WrenchMatrix oracle_W_cm(const mech::PlatformModel& pm, const mech::Pose& pose) {
  mech::WrenchMatrix W;
  for (int i = 0; i < mech::kCables; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const mech::Vec3 b_G = pose.p + pose.Q * pm.attach_PF[k];
    const mech::Vec3 u = (pm.anchor[k] - b_G).normalized();
    W.col(i).head<3>() = u;
    W.col(i).tail<3>() = (pose.Q * (pm.attach_PF[k] - pm.com_PF)).cross(u);
  }
  return W;
}

inline mech::Lengths oracle_lengths(const mech::PlatformModel& pm, const mech::Pose& pose) {
  mech::Lengths rho;
  for (int i = 0; i < mech::kCables; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rho(i) = (pm.anchor[k] - pose.p - pose.Q * pm.attach_PF[k]).norm();
  }
  return rho;
}

// The IMU at rest or moving with linear acceleration a (no rotation): its specific force in its
// own axes.
inline mech::Vec3 imu_reading(const mech::PlatformModel& pm, const mech::Mat3& Q, const mech::Vec3& a_G) {
  const mech::Vec3 f_G = a_G + mech::Vec3(0.0, 0.0, mech::kGravity_m_s2);
  return (Q * pm.imu_rot_PF).transpose() * f_G;
}

inline PlatformInputs inputs_at(const mech::PlatformModel& pm, const mech::Pose& pose, double now_s, double dt_s) {
  PlatformInputs in;
  const mech::Lengths rho = oracle_lengths(pm, pose);
  for (int i = 0; i < mech::kCables; ++i) {
    ReelInput& r = in.reels[static_cast<std::size_t>(i)];
    // What the encoder reads: the unstretched cable at 100 N, k = EA / x.
    r.tension_N = 100.0;
    r.length_m = rho(i) / (1.0 + r.tension_N / machine().reel.cable_EA_N);
    r.state = protocol::ReelState::kActive;
    r.valid = true;
  }
  in.ft_valid = true;
  in.imu_valid = true;
  in.imu.specific_force_imu_m_s2 = imu_reading(pm, pose.Q, mech::Vec3::Zero());
  in.imu.t_s = now_s;
  in.now_s = now_s;
  in.dt_s = dt_s;
  return in;
}

// A rigid floor under the sole: four corner contacts (foot frame), penetration `depth_m`.
inline haptics::ContactSet floor_set(std::uint8_t foot, std::uint32_t seq, double now_s, double depth_m) {
  haptics::ContactSet s;
  s.seq = seq;
  s.stamp_ns = static_cast<std::int64_t>(now_s * 1e9);
  s.foot = foot;
  s.object_id = 1;
  s.material = haptics::Material{};
  s.count = 4;
  const double xs[4] = {-0.13, 0.13, 0.13, -0.13};
  const double ys[4] = {-0.05, -0.05, 0.05, 0.05};
  for (int i = 0; i < 4; ++i) {
    haptics::ContactPoint& p = s.points[static_cast<std::size_t>(i)];
    p.q_PF = haptics::Vec3(xs[i], ys[i], 0.0);
    p.n_PF = haptics::Vec3::UnitZ();
    p.t_PF = haptics::Vec3::UnitX();
    p.penetration_m = depth_m;
  }
  return s;
}

// Reels without firmware: each sends its heartbeat and statuses encoded by hand with the codec.
class FakeReels {
 public:
  FakeReels(const std::string& bus, std::uint8_t first_node, std::uint8_t count, std::uint16_t epoch0)
      : port_(can::open_port(bus).port), first_(first_node), count_(count), epoch0_(epoch0) {}
  [[nodiscard]] std::uint16_t epoch(std::uint8_t node) const { return static_cast<std::uint16_t>(epoch0_ + node); }
  void heartbeats(protocol::ReelState s = protocol::ReelState::kIdle) {
    for (std::uint8_t n = first_; n < first_ + count_; ++n) {
      protocol::NodeHeartbeat hb{};
      hb.fw_version = 0x000100U;
      hb.epoch = epoch(n);
      hb.state = static_cast<std::uint8_t>(s);
      hb.seq = hb_seq_[n]++;
      send(hb, n, 0U);
    }
  }
  void status(std::uint8_t n, double length_m, float tension_N, protocol::ReelState s, std::uint16_t faults = 0) {
    protocol::ReelStatus st{};
    st.tension_N = tension_N;
    st.length_m = length_m;
    st.velocity_mps = 0.0F;
    st.state = static_cast<std::uint8_t>(s);
    st.faults = faults;
    st.seq = st_seq_[n]++;
    send(st, n, epoch(n));
  }
  template <typename T>
  bool send(const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    if (!protocol::encode(m, node, epoch, f).ok()) return false;
    last_ = f;
    return port_->send(f) == can::PortStatus::kOk;
  }
  [[nodiscard]] can::CanPort& port() { return *port_; }
  can::Frame last_{};

 private:
  std::unique_ptr<can::CanPort> port_;
  std::uint8_t first_;
  std::uint8_t count_;
  std::uint16_t epoch0_;
  std::array<std::uint8_t, 16> hb_seq_{};
  std::array<std::uint8_t, 16> st_seq_{};
};

}  // namespace cdli::control::testing
