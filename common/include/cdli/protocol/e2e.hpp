// SPDX-License-Identifier: Apache-2.0
#pragma once
// End-to-end protection of safety-relevant frames (see docs/protocol.md, "E2E"):
//  - every protected frame carries an 8-bit sequence counter and a CRC-16/CCITT-FALSE over
//    its data ID (CAN ID | sender << 11), its sender's epoch and its payload;
//  - each sender has its own counter and data ID;
//  - the epoch is a 16-bit value a sender draws anew at each start. Heartbeats and the e-stop
//    carry it; every other frame is protected with it implicitly, so a frame from a previous
//    incarnation fails the CRC and is never accepted, and a restarted sender is accepted as
//    soon as its first heartbeat announces the new epoch.

#include <cstdint>

namespace cdli::protocol {

enum class SeqVerdict : std::uint8_t {
  kAcceptFirst,  // first frame of an epoch: synchronises
  kAccept,       // within the window after the last accepted one (gaps are counted as lost)
  kResync,       // a run of in-order frames outside the window: the stream is re-acquired
  kDuplicate,    // same sequence as the last accepted one: rejected
  kStale,        // behind, or too far ahead of, the last accepted one: rejected
};

[[nodiscard]] constexpr bool accepted(SeqVerdict v) {
  return (v == SeqVerdict::kAcceptFirst) || (v == SeqVerdict::kAccept) || (v == SeqVerdict::kResync);
}

struct SeqCounters {
  std::uint32_t accepted{0U};
  std::uint32_t duplicate{0U};
  std::uint32_t stale{0U};
  std::uint32_t lost{0U};  // sequence numbers skipped inside the window
  std::uint32_t resync{0U};
  std::uint32_t epoch_changes{0U};
};

// Sequence rules for one (data ID, sender) stream.
class SeqChecker {
 public:
  // max_delta: largest accepted step (1 = no loss tolerated). resync_run: consecutive in-order
  // frames outside the window after which the stream is re-acquired (a sender that lost many
  // frames must not be locked out until its counter wraps).
  constexpr SeqChecker() : SeqChecker(8U, 3U) {}
  constexpr explicit SeqChecker(std::uint8_t max_delta, std::uint8_t resync_run = 3U)
      : max_delta_{max_delta}, resync_run_{resync_run} {}

  [[nodiscard]] SeqVerdict check(std::uint8_t seq);
  void reset() {
    synced_ = false;
    run_ = 0U;
  }
  [[nodiscard]] const SeqCounters& counters() const { return counters_; }
  [[nodiscard]] bool synced() const { return synced_; }
  [[nodiscard]] std::uint8_t last() const { return last_; }

 private:
  friend class E2eStream;
  std::uint8_t max_delta_;
  std::uint8_t resync_run_;
  bool synced_{false};
  std::uint8_t last_{0U};
  std::uint8_t candidate_{0U};
  std::uint8_t run_{0U};
  SeqCounters counters_{};
};

// Receiver state of one stream: the sender's current epoch plus its sequence rules.
class E2eStream {
 public:
  constexpr E2eStream() : E2eStream(8U, 3U) {}
  constexpr E2eStream(std::uint8_t max_delta, std::uint8_t resync_run) : seq_{max_delta, resync_run} {}

  // A heartbeat (or another explicit-epoch frame) announced `epoch`; a change restarts the
  // sequence rules. Returns true when the epoch changed.
  bool announce_epoch(std::uint16_t epoch);
  [[nodiscard]] bool epoch_known() const { return known_; }
  [[nodiscard]] std::uint16_t epoch() const { return epoch_; }
  [[nodiscard]] SeqVerdict check(std::uint8_t seq) { return seq_.check(seq); }
  [[nodiscard]] const SeqCounters& counters() const { return seq_.counters(); }

 private:
  SeqChecker seq_;
  std::uint16_t epoch_{0U};
  bool known_{false};
};

// Sender side: one per (message, sender).
class E2eSender {
 public:
  constexpr explicit E2eSender(std::uint16_t epoch = 0U) : epoch_{epoch} {}
  [[nodiscard]] std::uint8_t next_seq() { return seq_++; }
  [[nodiscard]] std::uint16_t epoch() const { return epoch_; }

 private:
  std::uint16_t epoch_;
  std::uint8_t seq_{0U};
};

}  // namespace cdli::protocol
