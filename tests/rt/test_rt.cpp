// SPDX-License-Identifier: Apache-2.0
// Real-time support: histogram percentiles against a sorted-sample oracle, the +-5 % miss rule on
// synthetic periods, absolute deadlines that skip (never burst) after an overrun, a torn-free
// seqlock snapshot, and an SPSC queue that loses nothing it did not count.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <random>
#include <thread>
#include <vector>

#include "cdli/rt/periodic.hpp"
#include "cdli/rt/spsc_queue.hpp"

using namespace cdli::rt;

TEST(Histogram, PercentilesMatchSortedSamplesToTheBinWidth) {
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> d(4.0, 1.0);  // a long tail, some beyond the last bin
  Histogram h;
  std::vector<double> xs;
  for (int i = 0; i < 200000; ++i) {
    const double x = d(rng);
    xs.push_back(x);
    h.add(x);
  }
  std::sort(xs.begin(), xs.end());
  for (const double q : {0.0, 0.1, 0.5, 0.9, 0.99, 0.999}) {
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(xs.size())));
    const double oracle = xs[k == 0U ? 0U : k - 1U];
    const double got = h.percentile_us(q);
    if (oracle < Histogram::kBins - 1) {
      EXPECT_GE(got, oracle) << q;
      EXPECT_LE(got, std::floor(oracle) + 1.0) << q;
    }
  }
  EXPECT_DOUBLE_EQ(h.max_us(), xs.back());
  EXPECT_DOUBLE_EQ(h.percentile_us(1.0), xs.back());  // a bin edge never exceeds the max
}

TEST(Histogram, NegativeOrNonFiniteGoesToZeroNotOutOfBounds) {
  Histogram h;
  h.add(-5.0);
  h.add(std::nan(""));
  h.add(1e300);
  EXPECT_EQ(h.count(), 3U);
  EXPECT_EQ(h.bin(0), 2U);
  EXPECT_EQ(h.bin(Histogram::kBins - 1), 1U);
}

// GIVEN a timer started at 0 with a 1 ms period WHEN a cycle finishes 3.5 periods late THEN the
// next deadline is the first one still in the future and 3 are counted as skipped.
TEST(PeriodicTimer, OverrunSkipsWholePeriodsInsteadOfBursting) {
  PeriodicTimer t(1000000);
  t.start(0);
  EXPECT_EQ(t.next_deadline_ns(), 1000000);
  EXPECT_EQ(t.advance(1000100), 1000000);  // on time
  EXPECT_EQ(t.next_deadline_ns(), 2000000);
  EXPECT_EQ(t.skipped(), 0U);
  (void)t.advance(5500000);  // the cycle due at 2 ms ran until 5.5 ms
  EXPECT_EQ(t.next_deadline_ns(), 6000000);
  EXPECT_EQ(t.skipped(), 3U);  // 3, 4 and 5 ms are lost
  (void)t.advance(6000000);    // woken exactly at the 6 ms deadline: on time, nothing lost
  EXPECT_EQ(t.next_deadline_ns(), 7000000);
  EXPECT_EQ(t.skipped(), 3U);
  (void)t.advance(8000000);  // the 7 ms wake-up came at 8 ms: 8 ms itself is lost
  EXPECT_EQ(t.next_deadline_ns(), 9000000);
  EXPECT_EQ(t.skipped(), 4U);
}

// clock_nanosleep with TIMER_ABSTIME never wakes early; the deadlines stay on the absolute grid.
TEST(PeriodicTimer, RealSleepsNeverWakeBeforeTheirDeadline) {
  PeriodicTimer t(1000000);
  const std::int64_t t0 = mono_ns();
  t.start(t0);
  for (int i = 0; i < 50; ++i) {
    const std::int64_t due = t.next_deadline_ns();
    const std::int64_t woke = t.wait();
    EXPECT_GE(woke, due);
    EXPECT_EQ((t.next_deadline_ns() - t0) % 1000000, 0);
  }
}

TEST(CycleStats, FivePercentRuleOnSyntheticPeriods) {
  CycleStats s(1000000, 0.05, 1U);
  std::int64_t t = 0;
  const std::int64_t periods_ns[] = {1000000, 1040000, 960000, 1060000, 940000, 1050000, 1000000};
  s.record(t, t + 20000, 0U);
  for (const std::int64_t p : periods_ns) {
    t += p;
    s.record(t, t + 30000, 0U);
  }
  const CycleSummary c = s.summary();
  EXPECT_EQ(c.cycles, 8U);
  EXPECT_EQ(c.misses, 2U);  // 1.06 and 0.94 ms; 1.05 is on the edge and allowed
  EXPECT_NEAR(c.miss_rate(), 2.0 / 7.0, 1e-12);
  EXPECT_DOUBLE_EQ(c.period_max_us, 1060.0);
  EXPECT_DOUBLE_EQ(c.jitter_p999_us, 60.0);  // the 60 us bin edge, capped at the max
  EXPECT_DOUBLE_EQ(c.compute_p50_us, 30.0);
}

// Every recorded cycle is a miss, so a consistent snapshot has misses == cycles - 1; a torn read
// would mix two publications.
TEST(CycleStats, PublishedSnapshotsAreNeverTorn) {
  CycleStats s(1000000, 0.05, 1U);
  std::atomic<bool> done{false};
  std::thread writer([&] {
    std::int64_t t = 0;
    for (int i = 0; i < 20000; ++i) {
      t += 2000000;
      s.record(t, t + 1000, 0U);
    }
    done = true;
  });
  int reads = 0;
  while (!done.load()) {
    CycleSummary c;
    if (s.published(c)) {
      ++reads;
      ASSERT_EQ(c.misses + 1U, c.cycles);
    }
  }
  writer.join();
  CycleSummary last;
  ASSERT_TRUE(s.published(last));
  EXPECT_EQ(last.cycles, 20000U);
  std::printf("[ rt ] %d consistent snapshots read during the run\n", reads);
}

TEST(SpscQueue, TwoThreadsLoseNothingThatIsNotCounted) {
  static SpscQueue<std::uint64_t, 256> q;
  constexpr std::uint64_t kN = 1000000U;
  std::atomic<bool> done{false};
  std::uint64_t accepted = 0U;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      if (q.push(i)) ++accepted;
    }
    done = true;
  });
  std::uint64_t received = 0U;
  std::uint64_t last = 0U;
  bool first = true;
  bool ordered = true;
  std::uint64_t v = 0U;
  while (!done.load() || q.size() > 0U) {
    if (q.pop(v)) {
      if (!first && v <= last) ordered = false;
      last = v;
      first = false;
      ++received;
    }
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(received, accepted);
  EXPECT_EQ(accepted + q.drops(), kN);
}

TEST(SpscQueue, FullQueueIsACountedDropAndEmptyPopIsFalse) {
  SpscQueue<int, 4> q;
  int out = 0;
  EXPECT_FALSE(q.pop(out));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.push(i));
  EXPECT_FALSE(q.push(99));
  EXPECT_EQ(q.drops(), 1U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.pop(out));
    EXPECT_EQ(out, i);
  }
}

// Without memory locking (mlockall under ASan would fault in the whole shadow map): either the
// thread really runs SCHED_FIFO pinned to CPU 0, or the report says why not.
TEST(RtSetup, ReportsWhatItGotOrWhyNot) {
  std::thread th([] {
    RtRequest req;
    req.lock_memory = false;
    req.fifo_priority = 10;
    req.cpu = 0;
    const RtReport r = setup_current_thread(req);
    int policy = 0;
    sched_param sp{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &sp), 0);
    if (r.fifo) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(sp.sched_priority, 10);
    } else {
      EXPECT_NE(r.notes.find("SCHED_FIFO"), std::string::npos);
    }
    if (r.pinned) {
      EXPECT_EQ(sched_getcpu(), 0);
    } else {
      EXPECT_NE(r.notes.find("affinity"), std::string::npos);
    }
    RtRequest bad;
    bad.lock_memory = false;
    bad.fifo_priority = 0;
    bad.cpu = 4095;  // no such CPU
    const RtReport rb = setup_current_thread(bad);
    EXPECT_FALSE(rb.pinned);
    EXPECT_NE(rb.notes.find("affinity to CPU 4095"), std::string::npos);
  });
  th.join();
}
