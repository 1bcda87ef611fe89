// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one table of periodic work of a reel, and a cooperative scheduler that runs it: every
// run is timed against its budget, an overrun is counted, a late task is counted and never
// run twice to catch up.

#include <cstddef>
#include <cstdint>

namespace cdli::fw {

enum class TaskId : std::uint8_t { kControl = 0U, kStatus, kTelemetry, kHeartbeat, kHousekeeping };

struct TaskSpec {
  TaskId id;
  const char* name;
  std::uint32_t period_us;  // 0: the board's control period
  std::uint32_t budget_us;  // on the MCU; boards scale it (BoardFacts)
};

// Table order is priority order when several tasks are due in the same pass.
// Budgets from the Cortex-M4 instruction counts (docs/firmware-target.md, `make bench`): a plain
// fast tick is ~1 400 instructions (8 us at 170 MHz), one with a setpoint frame to decode
// ~5 800, a status pass ~8 300, a telemetry pass up to ~29 000 (the codec's double precision
// is software on the M4F).
inline constexpr TaskSpec kTaskTable[] = {
    {TaskId::kControl, "control+safety", 0U, 60U},          // >= 5 kHz: signal path, CAN rx, safety, PID
    {TaskId::kStatus, "status", 1000U, 70U},                // ReelStatus at 1 kHz
    {TaskId::kTelemetry, "telemetry", 10000U, 250U},        // ReelTelemetry at 100 Hz
    {TaskId::kHeartbeat, "heartbeat", 100000U, 150U},       // NodeHeartbeat at 10 Hz
    {TaskId::kHousekeeping, "housekeeping", 10000U, 200U},  // parameter saves, self-test requests
};
inline constexpr std::size_t kTaskCount = sizeof(kTaskTable) / sizeof(kTaskTable[0]);

struct TaskStats {
  std::uint32_t runs{0U};
  std::uint32_t overruns{0U};  // a run longer than its budget
  std::uint32_t late{0U};      // started more than one period after it was due (skipped runs)
  std::uint32_t last_us{0U};
  std::uint32_t max_us{0U};
};

class Scheduler {
 public:
  Scheduler(std::uint32_t control_period_us, float budget_scale);

  // Runs every due task once, in table order; `run(id)` does the work. `now` is read before
  // and after each task. Returns how many tasks ran.
  template <typename Clock, typename Run>
  std::uint8_t poll(Clock& clock, Run&& run) {
    std::uint8_t ran = 0U;
    for (std::size_t i = 0U; i < kTaskCount; ++i) {
      const std::uint32_t start = clock.now_us();
      if (!due(i, start)) {
        continue;
      }
      run(kTaskTable[i].id);
      finished(i, start, clock.now_us());
      ++ran;
    }
    return ran;
  }

  [[nodiscard]] const TaskStats& stats(TaskId id) const { return stats_[static_cast<std::size_t>(id)]; }
  [[nodiscard]] std::uint32_t period_us(TaskId id) const { return period_us_[static_cast<std::size_t>(id)]; }
  [[nodiscard]] std::uint32_t total_overruns() const;
  // Time until the next task is due (for a board that sleeps between passes).
  [[nodiscard]] std::uint32_t until_next_us(std::uint32_t now_us) const;

 private:
  [[nodiscard]] bool due(std::size_t i, std::uint32_t now_us);
  void finished(std::size_t i, std::uint32_t start_us, std::uint32_t end_us);

  std::uint32_t period_us_[kTaskCount]{};
  std::uint32_t budget_us_[kTaskCount]{};
  std::uint32_t next_due_us_[kTaskCount]{};
  bool started_{false};
  TaskStats stats_[kTaskCount]{};
};

}  // namespace cdli::fw
