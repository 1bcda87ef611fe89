// SPDX-License-Identifier: Apache-2.0
#include "core/scheduler.hpp"

namespace cdli::fw {

Scheduler::Scheduler(std::uint32_t control_period_us, float budget_scale) {
  for (std::size_t i = 0U; i < kTaskCount; ++i) {
    period_us_[i] = (kTaskTable[i].period_us == 0U) ? control_period_us : kTaskTable[i].period_us;
    budget_us_[i] = static_cast<std::uint32_t>(static_cast<float>(kTaskTable[i].budget_us) * budget_scale);
  }
}

bool Scheduler::due(std::size_t i, std::uint32_t now_us) {
  if (!started_) {
    // Everything is due at the first pass; the phases then stay fixed.
    for (std::size_t k = 0U; k < kTaskCount; ++k) {
      next_due_us_[k] = now_us;
    }
    started_ = true;
  }
  // Wrap-safe "now >= next_due": the signed difference of two uint32_t stamps.
  const auto ahead = static_cast<std::int32_t>(now_us - next_due_us_[i]);
  if (ahead < 0) {
    return false;
  }
  const auto behind = static_cast<std::uint32_t>(ahead);
  if (behind >= period_us_[i]) {
    // Missed at least one whole period: count it and re-phase from now, never catch up in a burst.
    ++stats_[i].late;
    next_due_us_[i] = now_us + period_us_[i];
  } else {
    next_due_us_[i] += period_us_[i];
  }
  return true;
}

void Scheduler::finished(std::size_t i, std::uint32_t start_us, std::uint32_t end_us) {
  const auto took = static_cast<std::uint32_t>(end_us - start_us);
  TaskStats& s = stats_[i];
  ++s.runs;
  s.last_us = took;
  if (took > s.max_us) {
    s.max_us = took;
  }
  if (took > budget_us_[i]) {
    ++s.overruns;
  }
}

std::uint32_t Scheduler::total_overruns() const {
  std::uint32_t n = 0U;
  for (const auto& s : stats_) {
    n += s.overruns;
  }
  return n;
}

std::uint32_t Scheduler::until_next_us(std::uint32_t now_us) const {
  std::uint32_t best = 0xFFFFFFFFU;
  for (std::size_t i = 0U; i < kTaskCount; ++i) {
    const auto d = static_cast<std::int32_t>(next_due_us_[i] - now_us);
    const std::uint32_t w = (d <= 0) ? 0U : static_cast<std::uint32_t>(d);
    if (w < best) {
      best = w;
    }
  }
  return started_ ? best : 0U;
}

}  // namespace cdli::fw
