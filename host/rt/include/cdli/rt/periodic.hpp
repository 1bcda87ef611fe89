// SPDX-License-Identifier: Apache-2.0
#pragma once
// The host's periodic real-time thread: set-up (mlockall, SCHED_FIFO, CPU affinity, each optional
// and reported), an absolute-deadline timer on CLOCK_MONOTONIC, and the timing statistics the
// bridge publishes every cycle (period, jitter histogram, compute time, deadline misses by the
// +-5 % rule of ARCHITECTURE.md). Nothing here allocates after construction or blocks other
// than the sleep to the next deadline.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>

namespace cdli::rt {

[[nodiscard]] std::int64_t mono_ns() noexcept;

// What the real-time set-up asked for and what it got. Without privileges (no CAP_SYS_NICE, an
// RLIMIT_MEMLOCK too small, a container) every step degrades to the default scheduler and is
// reported, never fatal: the 5 % statistics then show the cost (docs/rt.md).
struct RtRequest {
  bool lock_memory{true};
  int fifo_priority{80};  // 0: stay SCHED_OTHER
  int cpu{-1};            // -1: no affinity
};
struct RtReport {
  bool memory_locked{false};
  bool fifo{false};
  bool pinned{false};
  std::string notes;  // one line per step that fell back, with the errno text
};
// Call from the thread that will run the loop, before its first cycle.
RtReport setup_current_thread(const RtRequest& req);

// Absolute deadlines: the n-th wake-up is start + n * period, so errors do not accumulate. After
// an overrun longer than a period the missed deadlines are skipped (counted), never replayed as
// a burst of back-to-back cycles.
class PeriodicTimer {
 public:
  explicit PeriodicTimer(std::int64_t period_ns) noexcept;
  void start(std::int64_t now_ns) noexcept;
  // Sleeps to the next deadline; returns the wake-up time. Interrupted sleeps are resumed.
  std::int64_t wait() noexcept;
  // The deadline bookkeeping without sleeping, for tests and for a simulated clock: given the
  // time the cycle finished, the next deadline and how many were skipped.
  std::int64_t advance(std::int64_t now_ns) noexcept;
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return next_ns_; }
  [[nodiscard]] std::uint64_t skipped() const noexcept { return skipped_; }
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_{0};
  std::uint64_t skipped_{0};
};

// A fixed histogram of durations in microseconds: 1 us bins up to kBins-1 us, the last bin holds
// everything beyond. Percentiles are read from the bins (exact to the bin width).
class Histogram {
 public:
  static constexpr int kBins = 4096;
  void add(double us) noexcept;
  void reset() noexcept;
  [[nodiscard]] std::uint64_t count() const noexcept { return n_; }
  [[nodiscard]] double max_us() const noexcept { return max_us_; }
  [[nodiscard]] double mean_us() const noexcept { return n_ == 0U ? 0.0 : sum_us_ / static_cast<double>(n_); }
  // The smallest bin upper edge below which at least q of the samples fall (q in [0, 1]), capped
  // at the max (so also the max when it falls in the overflow bin).
  [[nodiscard]] double percentile_us(double q) const noexcept;
  [[nodiscard]] std::uint64_t bin(int i) const noexcept { return bins_[static_cast<std::size_t>(i)]; }

 private:
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t n_{0};
  double sum_us_{0.0};
  double max_us_{0.0};
};

struct CycleSummary {
  std::uint64_t cycles{0};
  std::uint64_t misses{0};   // periods outside nominal +-window
  std::uint64_t skipped{0};  // deadlines lost to overruns
  double period_p50_us{0.0}, period_p999_us{0.0}, period_max_us{0.0};
  double jitter_p999_us{0.0};  // |period - nominal|
  double compute_p50_us{0.0}, compute_p99_us{0.0}, compute_p999_us{0.0}, compute_max_us{0.0};
  [[nodiscard]] double miss_rate() const noexcept {
    return cycles <= 1U ? 0.0 : static_cast<double>(misses) / static_cast<double>(cycles - 1U);
  }
};

// Per-cycle statistics, owned by the real-time thread. `summary()` is for that thread; other
// threads read `published()`, a copy the real-time thread refreshes every `publish_every`
// cycles through a seqlock (the writer never waits; a reader retries).
class CycleStats {
 public:
  CycleStats(std::int64_t nominal_ns, double window = 0.05, std::uint32_t publish_every = 100U) noexcept;
  // wake_ns: when this cycle started; done_ns: when its compute finished.
  void record(std::int64_t wake_ns, std::int64_t done_ns, std::uint64_t skipped_total) noexcept;
  [[nodiscard]] CycleSummary summary() const noexcept;
  [[nodiscard]] const Histogram& period() const noexcept { return period_; }
  [[nodiscard]] const Histogram& jitter() const noexcept { return jitter_; }
  [[nodiscard]] const Histogram& compute() const noexcept { return compute_; }
  // Any thread; false if no consistent copy could be read within a few tries.
  bool published(CycleSummary& out) const noexcept;

 private:
  std::int64_t nominal_ns_;
  double window_;
  std::uint32_t publish_every_;
  std::int64_t last_wake_ns_{-1};
  std::uint64_t cycles_{0};
  std::uint64_t misses_{0};
  std::uint64_t skipped_{0};
  Histogram period_{};
  Histogram jitter_{};
  Histogram compute_{};
  mutable std::atomic<std::uint32_t> seq_{0U};
  CycleSummary shared_{};
};

// A latency distribution owned by one thread (record() and publish() there), read by any other
// through the same seqlock as CycleStats: the writer never waits, a reader retries.
struct LatencySummary {
  std::uint64_t count{0};
  double p50_us{0.0}, p99_us{0.0}, p999_us{0.0}, max_us{0.0}, mean_us{0.0};
};
class LatencyStats {
 public:
  void record(double us) noexcept { hist_.add(us); }
  // Refreshes the copy other threads read (a few us: three percentile scans of the bins).
  void publish() noexcept;
  [[nodiscard]] LatencySummary summary() const noexcept;
  [[nodiscard]] const Histogram& histogram() const noexcept { return hist_; }
  // Any thread; false if no copy was published yet or none could be read within a few tries.
  bool published(LatencySummary& out) const noexcept;

 private:
  Histogram hist_{};
  mutable std::atomic<std::uint32_t> seq_{0U};
  LatencySummary shared_{};
};

}  // namespace cdli::rt
