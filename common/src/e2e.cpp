// SPDX-License-Identifier: Apache-2.0
#include "cdli/protocol/e2e.hpp"

namespace cdli::protocol {

SeqVerdict SeqChecker::check(std::uint8_t seq) {
  if (!synced_) {
    synced_ = true;
    last_ = seq;
    run_ = 0U;
    ++counters_.accepted;
    return SeqVerdict::kAcceptFirst;
  }
  const auto delta = static_cast<std::uint8_t>(seq - last_);
  if (delta == 0U) {
    ++counters_.duplicate;
    return SeqVerdict::kDuplicate;
  }
  if (delta <= max_delta_) {
    counters_.lost += static_cast<std::uint32_t>(delta - 1U);
    last_ = seq;
    run_ = 0U;
    ++counters_.accepted;
    return SeqVerdict::kAccept;
  }
  // Outside the window: either an old frame (rejected) or a sender that skipped ahead. Only a
  // run of consecutive frames re-acquires the stream, so one stray old frame never does.
  if ((run_ > 0U) && (static_cast<std::uint8_t>(seq - candidate_) == 1U)) {
    ++run_;
  } else {
    run_ = 1U;
  }
  candidate_ = seq;
  if (run_ >= resync_run_) {
    last_ = seq;
    run_ = 0U;
    ++counters_.resync;
    ++counters_.accepted;
    return SeqVerdict::kResync;
  }
  ++counters_.stale;
  return SeqVerdict::kStale;
}

bool E2eStream::announce_epoch(std::uint16_t epoch) {
  if (known_ && (epoch == epoch_)) {
    return false;
  }
  if (known_) {
    ++seq_.counters_.epoch_changes;
  }
  known_ = true;
  epoch_ = epoch;
  seq_.reset();
  return true;
}

}  // namespace cdli::protocol
