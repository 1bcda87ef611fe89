// SPDX-License-Identifier: Apache-2.0
#include "cdli/vem/pose_source.hpp"

#include <cmath>

namespace cdli::vem {

namespace {
// control::HostState (cdli_control is not a dependency of the VEM).
constexpr std::uint8_t kArmed = 3U;
constexpr std::uint8_t kActive = 4U;
constexpr std::uint8_t kEStop = 6U;
}  // namespace

PoseSource::PoseSource(const std::array<Eigen::Isometry3d, 2>& home) : home_(home), lab_from_PF_(home) {}

bool PoseSource::update(int platform, std::uint8_t host_state, const Eigen::Vector3d& p_m,
                        const Eigen::Quaterniond& q) {
  if (platform < 0 || platform > 1) return false;
  const auto k = static_cast<std::size_t>(platform);
  if (host_state == kActive) {
    tracked_[k] = true;
  } else if (host_state <= kArmed || host_state > kEStop) {
    tracked_[k] = false;  // not yet tracked (or a state this build does not know): the fixture
  }
  if (!tracked_[k]) {
    lab_from_PF_[k] = home_[k];
    return true;
  }
  const double qn = q.norm();
  if (!std::isfinite(qn) || qn < 0.5 || !p_m.allFinite()) return false;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = p_m;
  lab_from_PF_[k] = T;
  return true;
}

}  // namespace cdli::vem
