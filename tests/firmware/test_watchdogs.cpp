// SPDX-License-Identifier: Apache-2.0
#include "core/watchdogs.hpp"
#include "fwtest.hpp"

using cdli::fw::KickGate;
using cdli::fw::PeriodMonitor;
using cdli::fw::SetpointWatchdog;

FWTEST(SetpointWatchdog, OneTickBeforeTheTimeoutHoldsOneTickAfterExpires) {
  SetpointWatchdog w(5000U);
  w.start(1000U);
  w.feed(1000U);
  FW_EXPECT(!w.expired(1000U + 5000U));  // exactly the timeout: still alive
  FW_EXPECT(!w.expired(1000U + 4999U));
  FW_EXPECT(w.expired(1000U + 5001U));
}

FWTEST(SetpointWatchdog, SurvivesThe32BitMicrosecondWrap) {
  SetpointWatchdog w(5000U);
  const std::uint32_t t0 = 0xFFFFF000U;  // 4096 us before the wrap
  w.start(t0);
  w.feed(t0);
  FW_EXPECT(!w.expired(t0 + 4000U));  // wrapped: 0x00000FA0 - still within
  FW_EXPECT(w.expired(t0 + 6000U));
  FW_EXPECT_EQ(w.age_us(t0 + 6000U), 6000U);
}

// Started (on arming) later in the tick than the tick's own time stamp: age 0, not expired.
FWTEST(SetpointWatchdog, StartStampedAfterTheTickTimeIsNotAnExpiry) {
  SetpointWatchdog w(5000U);
  w.start(2000U);
  FW_EXPECT(!w.expired(1990U));
  FW_EXPECT(!w.expired(7000U));
  FW_EXPECT(w.expired(7001U));
}

FWTEST(SetpointWatchdog, NotRunningNeverExpires) {
  SetpointWatchdog w(5000U);
  FW_EXPECT(!w.expired(1000000U));
  w.start(0U);
  w.stop();
  FW_EXPECT(!w.expired(1000000U));
}

FWTEST(PeriodMonitor, McuWindow4p9PercentJitterDoesNotTrip5p1Does) {
  // The MCU rule (+-5 %, 3 consecutive misses trip) on a 1000 us period, so that 4.9 % and
  // 5.1 % are whole microseconds.
  PeriodMonitor ok(1000U, 0.05F, 3U, 3000U);
  PeriodMonitor bad(1000U, 0.05F, 3U, 3000U);
  std::uint32_t t_ok = 0U;
  std::uint32_t t_bad = 0U;
  (void)ok.on_tick(t_ok);
  (void)bad.on_tick(t_bad);
  for (int i = 0; i < 100; ++i) {
    // Alternate long and short periods: +-4.9 % and +-5.1 %.
    t_ok += (i % 2 == 0) ? 1049U : 951U;
    t_bad += (i % 2 == 0) ? 1051U : 949U;
    (void)ok.on_tick(t_ok);
    (void)bad.on_tick(t_bad);
  }
  FW_EXPECT(!ok.tripped());
  FW_EXPECT_EQ(ok.misses(), 0U);
  FW_EXPECT(bad.tripped());
  FW_EXPECT_EQ(bad.misses(), 100U);
}

FWTEST(PeriodMonitor, IsolatedMissesAreCountedButOnlyARunTrips) {
  PeriodMonitor m(1000U, 0.05F, 3U, 2500U);
  std::uint32_t t = 0U;
  (void)m.on_tick(t);
  for (int i = 0; i < 30; ++i) {
    t += (i % 3 == 0) ? 1100U : 1000U;  // one miss in three, never consecutive... except pairs
    (void)m.on_tick(t);
  }
  FW_EXPECT_EQ(m.misses(), 10U);
  FW_EXPECT(!m.tripped());
  t += 1100U;
  (void)m.on_tick(t);
  t += 1100U;
  (void)m.on_tick(t);
  t += 1100U;
  (void)m.on_tick(t);
  FW_EXPECT(m.tripped());
}

FWTEST(PeriodMonitor, LinuxWindowAThreeMillisecondStallIsAMissAndARunOfThemTrips) {
  // The Linux board's facts (boards/linux/board_facts.hpp): 1 kHz, +-50 %, 10 consecutive
  // misses, a single period over 25 ms trips at once. The scheduler jitter measured here stays
  // inside the window; a 3 ms stall is outside it.
  PeriodMonitor m(1000U, 0.5F, 10U, 25000U);
  std::uint32_t t = 0U;
  (void)m.on_tick(t);
  for (int i = 0; i < 50; ++i) {
    t += (i % 2 == 0) ? 1400U : 600U;  // +-40 %: inside the Linux window
    (void)m.on_tick(t);
  }
  FW_EXPECT(!m.tripped());
  FW_EXPECT_EQ(m.misses(), 0U);
  t += 3000U;
  (void)m.on_tick(t);
  FW_EXPECT_EQ(m.misses(), 1U);  // the stall is seen...
  FW_EXPECT(!m.tripped());       // ...but one stall alone is the floor of this kernel
  for (int i = 0; i < 9; ++i) {
    t += 3000U;
    (void)m.on_tick(t);
  }
  FW_EXPECT(m.tripped());  // ten in a row: the loop is not keeping time
  FW_EXPECT_EQ(m.max_period_us(), 3000U);
}

FWTEST(PeriodMonitor, OneStallLongerThanTheStallLimitTripsAtOnce) {
  PeriodMonitor m(1000U, 0.5F, 10U, 25000U);
  (void)m.on_tick(0U);
  (void)m.on_tick(30000U);
  FW_EXPECT(m.tripped());
}

FWTEST(PeriodMonitor, PeriodAcrossThe32BitWrapIsMeasuredRight) {
  PeriodMonitor m(1000U, 0.05F, 3U, 2500U);
  (void)m.on_tick(0xFFFFFE00U);
  FW_EXPECT_EQ(m.on_tick(0xFFFFFE00U + 1000U), 1000U);
  FW_EXPECT_EQ(m.misses(), 0U);
}

FWTEST(KickGate, KicksOnlyWhenControlRxAndSafetyAllRan) {
  KickGate g;
  g.ran(KickGate::kControl);
  g.ran(KickGate::kSafety);
  FW_EXPECT(!g.take());
  g.ran(KickGate::kCanRx);
  FW_EXPECT(g.take());
  FW_EXPECT(!g.take());  // consumed: each kick needs a fresh round
  FW_EXPECT_EQ(g.withheld(), 2U);
}
