// SPDX-License-Identifier: Apache-2.0
#include "core/scheduler.hpp"
#include "fake_hal.hpp"
#include "fwtest.hpp"

using namespace cdli::fw;
using cdli::fwtest::FakeClock;

namespace {
struct Counter {
  std::uint32_t runs[kTaskCount]{};
  FakeClock* clock{nullptr};
  std::uint32_t cost_us[kTaskCount]{};
  void operator()(TaskId id) {
    ++runs[static_cast<std::size_t>(id)];
    clock->t_us += cost_us[static_cast<std::size_t>(id)];
  }
};
}  // namespace

FWTEST(Scheduler, EachTaskRunsAtItsTablePeriod) {
  FakeClock clk;
  clk.t_us = 0xFFF00000U;  // start shortly before the 32-bit wrap
  Scheduler s(200U, 1.0F);
  Counter c;
  c.clock = &clk;
  // One simulated second in 10 us steps.
  for (std::uint32_t k = 0U; k < 100000U; ++k) {
    (void)s.poll(clk, c);
    clk.t_us += 10U;
  }
  FW_EXPECT_EQ(c.runs[0], 5000U);  // control at 5 kHz
  FW_EXPECT_EQ(c.runs[1], 1000U);  // status at 1 kHz
  FW_EXPECT_EQ(c.runs[2], 100U);   // telemetry at 100 Hz
  FW_EXPECT_EQ(c.runs[3], 10U);    // heartbeat at 10 Hz
  FW_EXPECT_EQ(s.stats(TaskId::kControl).late, 0U);
}

FWTEST(Scheduler, AnOverrunIsCountedAgainstTheBudget) {
  FakeClock clk;
  Scheduler s(200U, 1.0F);
  Counter c;
  c.clock = &clk;
  c.cost_us[0] = 70U;  // budget 60 us
  for (int k = 0; k < 10; ++k) {
    (void)s.poll(clk, c);
    clk.t_us += 200U;
  }
  FW_EXPECT_EQ(s.stats(TaskId::kControl).overruns, 10U);
  FW_EXPECT_EQ(s.stats(TaskId::kControl).max_us, 70U);
  FW_EXPECT_EQ(s.stats(TaskId::kStatus).overruns, 0U);
}

FWTEST(Scheduler, AStallIsCountedLateAndNotCaughtUpInABurst) {
  FakeClock clk;
  Scheduler s(1000U, 1.0F);
  Counter c;
  c.clock = &clk;
  (void)s.poll(clk, c);
  clk.t_us += 5000U;  // a 5 ms stall
  (void)s.poll(clk, c);
  (void)s.poll(clk, c);
  FW_EXPECT_EQ(c.runs[0], 2U);  // not 6
  FW_EXPECT_EQ(s.stats(TaskId::kControl).late, 1U);
  FW_EXPECT_EQ(s.until_next_us(clk.t_us), 1000U);
}
