// SPDX-License-Identifier: Apache-2.0
#include "cdli/rt/periodic.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>

namespace cdli::rt {

namespace {
constexpr std::int64_t kNsPerS = 1000000000LL;

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}
}  // namespace

std::int64_t mono_ns() noexcept {
  timespec ts{};
  (void)clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}

RtReport setup_current_thread(const RtRequest& req) {
  RtReport r;
  if (req.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.memory_locked = true;
    } else {
      r.notes += std::string("mlockall: ") + std::strerror(errno) + " (pages may fault in the loop)\n";
    }
  }
  if (req.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = req.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      r.fifo = true;
    } else {
      r.notes += std::string("SCHED_FIFO ") + std::to_string(req.fifo_priority) + ": " + std::strerror(rc) +
                 " (running under SCHED_OTHER)\n";
    }
  }
  if (req.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(req.cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (rc == 0) {
      r.pinned = true;
    } else {
      r.notes += std::string("affinity to CPU ") + std::to_string(req.cpu) + ": " + std::strerror(rc) + "\n";
    }
  }
  return r;
}

PeriodicTimer::PeriodicTimer(std::int64_t period_ns) noexcept : period_ns_(period_ns > 0 ? period_ns : 1) {}

void PeriodicTimer::start(std::int64_t now_ns) noexcept {
  next_ns_ = now_ns + period_ns_;
  skipped_ = 0U;
}

std::int64_t PeriodicTimer::advance(std::int64_t now_ns) noexcept {
  const std::int64_t due = next_ns_;
  next_ns_ += period_ns_;
  if (now_ns >= next_ns_) {
    // Finished after the following deadline too: skip whole periods instead of a catch-up burst.
    const std::int64_t late = (now_ns - next_ns_) / period_ns_ + 1;
    next_ns_ += late * period_ns_;
    skipped_ += static_cast<std::uint64_t>(late);
  }
  return due;
}

std::int64_t PeriodicTimer::wait() noexcept {
  const timespec ts = to_timespec(next_ns_);
  // Bounded: EINTR is the only retry, and a signal storm is not a real-time condition we serve.
  for (int i = 0; i < 100; ++i) {
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (rc != EINTR) break;
  }
  const std::int64_t now = mono_ns();
  (void)advance(now);
  return now;
}

void Histogram::add(double us) noexcept {
  if (!std::isfinite(us) || us < 0.0) us = 0.0;
  const double b = std::floor(us);
  const int i = b >= static_cast<double>(kBins - 1) ? kBins - 1 : static_cast<int>(b);
  ++bins_[static_cast<std::size_t>(i)];
  ++n_;
  sum_us_ += us;
  if (us > max_us_) max_us_ = us;
}

void Histogram::reset() noexcept {
  bins_.fill(0U);
  n_ = 0U;
  sum_us_ = 0.0;
  max_us_ = 0.0;
}

double Histogram::percentile_us(double q) const noexcept {
  if (n_ == 0U) return 0.0;
  if (q < 0.0) q = 0.0;
  if (q > 1.0) q = 1.0;
  const double need = q * static_cast<double>(n_);
  std::uint64_t acc = 0U;
  for (int i = 0; i < kBins - 1; ++i) {
    acc += bins_[static_cast<std::size_t>(i)];
    if (static_cast<double>(acc) >= need && acc > 0U) {
      const double edge = static_cast<double>(i + 1);
      return edge < max_us_ ? edge : max_us_;
    }
  }
  return max_us_;
}

CycleStats::CycleStats(std::int64_t nominal_ns, double window, std::uint32_t publish_every) noexcept
    : nominal_ns_(nominal_ns), window_(window), publish_every_(publish_every == 0U ? 1U : publish_every) {}

void CycleStats::record(std::int64_t wake_ns, std::int64_t done_ns, std::uint64_t skipped_total) noexcept {
  ++cycles_;
  skipped_ = skipped_total;
  if (last_wake_ns_ >= 0) {
    const std::int64_t period = wake_ns - last_wake_ns_;
    const double dev = std::fabs(static_cast<double>(period - nominal_ns_));
    if (dev > window_ * static_cast<double>(nominal_ns_)) ++misses_;
    period_.add(static_cast<double>(period) * 1e-3);
    jitter_.add(dev * 1e-3);
  }
  last_wake_ns_ = wake_ns;
  compute_.add(static_cast<double>(done_ns - wake_ns) * 1e-3);
  if (cycles_ % publish_every_ == 0U) {
    const CycleSummary s = summary();
    const std::uint32_t q = seq_.load(std::memory_order_relaxed);
    seq_.store(q + 1U, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    shared_ = s;
    seq_.store(q + 2U, std::memory_order_release);
  }
}

CycleSummary CycleStats::summary() const noexcept {
  CycleSummary s;
  s.cycles = cycles_;
  s.misses = misses_;
  s.skipped = skipped_;
  s.period_p50_us = period_.percentile_us(0.5);
  s.period_p999_us = period_.percentile_us(0.999);
  s.period_max_us = period_.max_us();
  s.jitter_p999_us = jitter_.percentile_us(0.999);
  s.compute_p50_us = compute_.percentile_us(0.5);
  s.compute_p99_us = compute_.percentile_us(0.99);
  s.compute_p999_us = compute_.percentile_us(0.999);
  s.compute_max_us = compute_.max_us();
  return s;
}

bool CycleStats::published(CycleSummary& out) const noexcept {
  for (int i = 0; i < 16; ++i) {
    const std::uint32_t a = seq_.load(std::memory_order_acquire);
    if ((a & 1U) != 0U) continue;
    const CycleSummary copy = shared_;
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == a) {
      out = copy;
      return a != 0U;
    }
  }
  return false;
}

LatencySummary LatencyStats::summary() const noexcept {
  LatencySummary s;
  s.count = hist_.count();
  s.p50_us = hist_.percentile_us(0.5);
  s.p99_us = hist_.percentile_us(0.99);
  s.p999_us = hist_.percentile_us(0.999);
  s.max_us = hist_.max_us();
  s.mean_us = hist_.mean_us();
  return s;
}

void LatencyStats::publish() noexcept {
  const LatencySummary s = summary();
  const std::uint32_t q = seq_.load(std::memory_order_relaxed);
  seq_.store(q + 1U, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  shared_ = s;
  seq_.store(q + 2U, std::memory_order_release);
}

bool LatencyStats::published(LatencySummary& out) const noexcept {
  for (int i = 0; i < 16; ++i) {
    const std::uint32_t a = seq_.load(std::memory_order_acquire);
    if ((a & 1U) != 0U) continue;
    const LatencySummary copy = shared_;
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == a) {
      out = copy;
      return a != 0U;
    }
  }
  return false;
}

}  // namespace cdli::rt
