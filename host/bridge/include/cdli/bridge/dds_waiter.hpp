// SPDX-License-Identifier: Apache-2.0
#pragma once
// The bridge's DDS thread waits here instead of sleeping: a waitset with a read condition on
// every reader whose samples must be taken as soon as they arrive (contact sets, operator
// commands) and a guard condition that stop() raises from another thread. wait_until() returns
// at the first of: a sample on one of those readers, the guard, the caller's deadline (the
// thread's next periodic output). Soft real time: DDS calls lock and may allocate, so never
// from the 1 kHz thread.
#include <dds/dds.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace cdli::bridge {

class DdsWaiter {
 public:
  enum class Wake : std::uint8_t { kData, kStop, kTimeout, kError };
  static constexpr std::size_t kMaxReaders = 8;

  DdsWaiter() = default;
  DdsWaiter(const DdsWaiter&) = delete;
  DdsWaiter& operator=(const DdsWaiter&) = delete;
  ~DdsWaiter();
  // Creates the waitset and the guard (owned by the library, so readers of any participant can
  // be attached). Empty string on success, else the failed call and Cyclone's reason.
  [[nodiscard]] std::string open();
  // A read condition (any sample, view and instance state) on `reader`, attached; `what` names
  // the reader in the error.
  [[nodiscard]] std::string add_reader(dds_entity_t reader, const char* what);
  // Blocks until a sample is pending on an attached reader, stop() was called, or the
  // CLOCK_MONOTONIC deadline passed. kError: the wait failed (error() says why; counted).
  Wake wait_until(std::int64_t deadline_mono_ns);
  // Any thread: wakes the current and every later wait with kStop.
  void stop();
  [[nodiscard]] std::uint64_t data_wakes() const { return data_wakes_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t timeouts() const { return timeouts_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t errors() const { return errors_.load(std::memory_order_relaxed); }
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  dds_entity_t waitset_{0};
  dds_entity_t guard_{0};
  std::array<dds_entity_t, kMaxReaders> conditions_{};
  std::size_t n_conditions_{0};
  std::atomic<bool> stopped_{false};
  std::atomic<std::uint64_t> data_wakes_{0};
  std::atomic<std::uint64_t> timeouts_{0};
  std::atomic<std::uint64_t> errors_{0};
  std::string error_;
};

// The readers of `topic_name` among the entities of `participant` (its subscribers' readers),
// up to out.size(); returns how many were found, or a negative DDS return code.
int find_readers(dds_entity_t participant, const char* topic_name, dds_entity_t* out, std::size_t max);

}  // namespace cdli::bridge
