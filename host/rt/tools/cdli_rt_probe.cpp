// SPDX-License-Identifier: Apache-2.0
// cdli-rt-probe: the machine's floor for the bridge's timing. Runs the bridge's periodic loop
// (PeriodicTimer + CycleStats, no work) for a while and prints the period, jitter and the +-5 %
// miss rate, so that `make bench` can put the bridge's figures beside the bare loop's and
// cyclictest's from the same run.
//   cdli-rt-probe [--seconds S] [--period-us P] [--fifo PRIO] [--cpu N] [--json]
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cdli/rt/periodic.hpp"

int main(int argc, char** argv) {
  double seconds = 10.0;
  long period_us = 1000;
  cdli::rt::RtRequest req;
  req.fifo_priority = 0;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_v = i + 1 < argc;
    if (a == "--seconds" && has_v) {
      seconds = std::atof(argv[++i]);
    } else if (a == "--period-us" && has_v) {
      period_us = std::atol(argv[++i]);
    } else if (a == "--fifo" && has_v) {
      req.fifo_priority = std::atoi(argv[++i]);
    } else if (a == "--cpu" && has_v) {
      req.cpu = std::atoi(argv[++i]);
    } else if (a == "--json") {
      json = true;
    } else {
      std::fprintf(stderr, "usage: cdli-rt-probe [--seconds S] [--period-us P] [--fifo PRIO] [--cpu N] [--json]\n");
      return 2;
    }
  }
  if (!(seconds > 0.0 && seconds < 3600.0) || period_us < 100 || period_us > 1000000) {
    std::fprintf(stderr, "cdli-rt-probe: --seconds in (0, 3600), --period-us in [100, 1e6]\n");
    return 2;
  }
  const cdli::rt::RtReport rep = cdli::rt::setup_current_thread(req);
  if (!rep.notes.empty()) std::fprintf(stderr, "%s", rep.notes.c_str());
  const std::int64_t period_ns = period_us * 1000L;
  cdli::rt::PeriodicTimer timer(period_ns);
  cdli::rt::CycleStats stats(period_ns);
  timer.start(cdli::rt::mono_ns());
  const auto n = static_cast<long>(seconds * 1e6 / static_cast<double>(period_us));
  for (long k = 0; k < n; ++k) {
    const std::int64_t woke = timer.wait();
    stats.record(woke, cdli::rt::mono_ns(), timer.skipped());
  }
  const cdli::rt::CycleSummary s = stats.summary();
  if (json) {
    std::printf(
        "{\"cycles\":%llu,\"misses\":%llu,\"miss_rate\":%.6f,\"skipped\":%llu,\"period_p50_us\":%.0f,"
        "\"period_p999_us\":%.0f,\"period_max_us\":%.1f,\"jitter_p999_us\":%.0f,\"fifo\":%s,\"memory_locked\":%s}\n",
        static_cast<unsigned long long>(s.cycles), static_cast<unsigned long long>(s.misses), s.miss_rate(),
        static_cast<unsigned long long>(s.skipped), s.period_p50_us, s.period_p999_us, s.period_max_us,
        s.jitter_p999_us, rep.fifo ? "true" : "false", rep.memory_locked ? "true" : "false");
  } else {
    std::printf(
        "bare %ld us loop, %s: %llu cycles, %.3f %% outside +-5 %%, %llu skipped, period p50 %.0f us, "
        "p99.9 %.0f us, max %.1f us, jitter p99.9 %.0f us\n",
        period_us, rep.fifo ? "SCHED_FIFO" : "SCHED_OTHER", static_cast<unsigned long long>(s.cycles),
        100.0 * s.miss_rate(), static_cast<unsigned long long>(s.skipped), s.period_p50_us, s.period_p999_us,
        s.period_max_us, s.jitter_p999_us);
  }
  return 0;
}
