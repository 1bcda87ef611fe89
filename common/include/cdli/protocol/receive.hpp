// SPDX-License-Identifier: Apache-2.0
#pragma once
// The receive path every node uses: decode + E2E rules + a count of every rejection, so a
// malformed, corrupted, stale or unexpected frame is dropped, counted and never acted on.

#include <cstdint>

#include "cdli/can/frame.hpp"
#include "cdli/protocol/e2e.hpp"
#include "cdli/protocol/protocol.hpp"

namespace cdli::protocol {

struct RxStats {
  std::uint32_t accepted{0U};
  std::uint32_t unknown_id{0U};    // no message has this ID, or not the one expected here
  std::uint32_t wrong_format{0U};  // classic vs FD
  std::uint32_t wrong_dlc{0U};
  std::uint32_t out_of_range{0U};  // a field outside its physical range
  std::uint32_t bad_crc{0U};       // corrupted, wrong data ID, or another epoch
  std::uint32_t no_epoch{0U};      // implicit-epoch frame before its sender's heartbeat
  std::uint32_t duplicate{0U};
  std::uint32_t stale{0U};  // behind, or too far ahead (out of order)

  [[nodiscard]] std::uint32_t rejected() const {
    return unknown_id + wrong_format + wrong_dlc + out_of_range + bad_crc + no_epoch + duplicate + stale;
  }
  void record(CodecStatus s);
  void record(SeqVerdict v);
};

// Decodes `f` as T under `stream`'s rules. Explicit-epoch messages (heartbeats, e-stop) announce
// their epoch to the stream; implicit-epoch ones need it announced first. Returns true when the
// frame is accepted and `out`/`node` are valid; every other outcome is counted in `stats`.
template <typename T>
[[nodiscard]] bool receive(const can::Frame& f, E2eStream& stream, RxStats& stats, T& out, std::uint8_t& node) {
  const MessageSpec& m = spec(T::kId);
  if ((m.e2e == E2e::kImplicitEpoch) && !stream.epoch_known()) {
    // Still reject what is malformed as such, so the counters say what arrived.
    if (classify(f.id).id != T::kId) {
      stats.record(CodecStatus::kUnknownId);
    } else {
      ++stats.no_epoch;
    }
    return false;
  }
  T tmp{};
  const CodecResult r = decode(f, stream.epoch(), tmp, node);
  if (!r.ok()) {
    stats.record(r.status);
    return false;
  }
  if (m.e2e == E2e::kExplicitEpoch) {
    (void)stream.announce_epoch(static_cast<std::uint16_t>(peek_raw(m, f, find_role(m, FieldRole::kEpoch))));
  }
  if (m.e2e != E2e::kNone) {
    const SeqVerdict v = stream.check(static_cast<std::uint8_t>(peek_raw(m, f, find_role(m, FieldRole::kSeq))));
    stats.record(v);
    if (!accepted(v)) {
      return false;
    }
  } else {
    ++stats.accepted;
  }
  out = tmp;
  return true;
}

}  // namespace cdli::protocol
