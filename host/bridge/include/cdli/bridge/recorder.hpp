// SPDX-License-Identifier: Apache-2.0
#pragma once
// The bridge's flight recorder: the last N cycles of what the host saw and commanded, one row per
// cycle, so that a live stop can be read afterwards beside cdli-sim's plant recorder. Every row is
// preallocated when the bridge opens; the real-time thread only writes floats into the ring, and
// the file is written after the threads stop.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "cdli/control/machine_controller.hpp"
#include "cdli/control/reel_link.hpp"

namespace cdli::bridge {

class CycleRecorder {
 public:
  // Columns per row: the cycle's, then per platform, then per reel of that platform.
  static constexpr std::size_t kCycleCols = 3;  // t_s (CLOCK_MONOTONIC), dt_ms, host state
  static constexpr std::size_t kPlatformCols =
      35;  // hazards, flags, stop, pose 6, twist 6, accel 6, imu age + gyro 3, fz_a, h_o 6, load, margin, mode
  static constexpr std::size_t kReelCols = 6;  // setpoint, tension, length, speed, status age, valid
  static constexpr std::size_t kCols = kCycleCols + 2 * (kPlatformCols + 8 * kReelCols);

  // after_stop: rows still recorded once stop() was called; then the ring is frozen, so that the
  // file holds what led to the first stop rather than the quiet end of a run.
  explicit CycleRecorder(std::size_t rows, std::size_t after_stop = 2000U);
  // Real-time thread: one row. links: left 0, left 1, right 0, right 1.
  void record(double t_s, double dt_s, const control::MachineController& ctl, const control::MachineOutputs& out,
              const std::array<const control::ReelLink*, 4>& links) noexcept;
  // The first stop (SAFE_STOP or ESTOP): from here on only `after_stop` more rows. Idempotent.
  void stop() noexcept { stopping_ = true; }
  [[nodiscard]] bool frozen() const { return stopping_ && after_left_ == 0U; }
  [[nodiscard]] std::size_t rows() const { return count_; }
  [[nodiscard]] std::size_t capacity() const { return rows_; }
  // Row i, oldest first (i < rows()).
  [[nodiscard]] const float* row(std::size_t i) const;
  [[nodiscard]] static std::vector<std::string> column_names();
  // After the real-time thread has stopped. Empty on success, else why.
  [[nodiscard]] std::string write_csv(const std::string& path) const;

 private:
  std::size_t rows_;
  std::vector<float> data_;       // rows_ * kCols, sized once
  std::vector<double> stamps_s_;  // each row's t_s (CLOCK_MONOTONIC, s)
  std::size_t next_{0};
  std::size_t count_{0};
  std::size_t after_left_;
  bool stopping_{false};
};

}  // namespace cdli::bridge
