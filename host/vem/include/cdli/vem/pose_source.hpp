// SPDX-License-Identifier: Apache-2.0
#pragma once
// The foot poses the VEM queries with, from the bridge's PlatformState samples. The bridge's pose
// is its DKP estimate once it tracks the platform (ACTIVE), and stays so through a controlled stop
// or an e-stop: SAFE_STOP is machine-wide, so the other platform is then still tracked and carries
// the walker. Before the first ACTIVE (BOOT .. ARMED, also after a reset) the platform sits in its
// fixture and the VEM uses its home pose, as the lockstep SIL does.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

namespace cdli::vem {

class PoseSource {
 public:
  explicit PoseSource(const std::array<Eigen::Isometry3d, 2>& home);
  // One PlatformState sample (host_state as control::HostState's values). Returns false, and keeps
  // the platform's last pose, for a platform index out of range or a tracked pose that is not
  // finite or not a rotation.
  bool update(int platform, std::uint8_t host_state, const Eigen::Vector3d& p_m, const Eigen::Quaterniond& q);
  [[nodiscard]] const std::array<Eigen::Isometry3d, 2>& lab_from_PF() const { return lab_from_PF_; }
  [[nodiscard]] bool tracked(int platform) const { return tracked_[static_cast<std::size_t>(platform & 1)]; }

 private:
  std::array<Eigen::Isometry3d, 2> home_;
  std::array<Eigen::Isometry3d, 2> lab_from_PF_;
  std::array<bool, 2> tracked_{};
};

}  // namespace cdli::vem
