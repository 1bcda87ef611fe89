// SPDX-License-Identifier: Apache-2.0
#pragma once
// The injectable faults of the lockstep SIL (issue 7 section 5) and their command-line form:
//   KIND@T_S[,key=value...]
// keys: reel=0..15 (platform = reel / 8, node = reel % 8), bus=0..3 (platform = bus / 2),
// platform=0|1, rate=0..1 (per-frame probability), delay_ms, dur_s (0: until the end),
// force_N (wrench spike / push). Examples:
//   cable-cut@5,reel=11      adc-stuck@3,reel=2     adc-rail-high@3,reel=2   encoder-loss@3,reel=4
//   reel-silent@3,reel=6     can-drop@2,bus=1,rate=0.3,dur_s=1   can-corrupt@2,bus=0,rate=0.1
//   can-delay@2,bus=0,delay_ms=3   vem-silent@4,dur_s=2   wrench-spike@4,platform=0,force_N=3000
//   push-out@4,platform=1,force_N=400,dur_s=1

#include <cstdint>
#include <string>
#include <string_view>

namespace cdli::sil {

enum class FaultKind : std::uint8_t {
  kCableCut = 0U,
  kAdcStuck,
  kAdcRailLow,
  kAdcRailHigh,
  kEncoderLoss,
  kReelSilent,
  kCanDrop,
  kCanCorrupt,
  kCanDelay,
  kVemSilent,
  kWrenchSpike,
  kPushOut,
  kCount
};

[[nodiscard]] const char* to_string(FaultKind k);

struct FaultSpec {
  FaultKind kind{FaultKind::kCableCut};
  double t_s{0.0};
  int reel{-1};      // 0..15, reel-level faults
  int bus{-1};       // 0..3, CAN faults
  int platform{-1};  // 0|1, wrench spike and push
  double rate{0.0};
  double delay_ms{0.0};
  double dur_s{0.0};  // 0: stays until the end of the run
  double force_N{0.0};
};

// Parses one --fault argument. Returns an empty string on success, else a message naming the
// offending part, e.g. "--fault cable-cut@5,reel=16: reel must be 0..15".
[[nodiscard]] std::string parse_fault(std::string_view text, FaultSpec& out);

// True for the faults that target one reel.
[[nodiscard]] constexpr bool is_reel_fault(FaultKind k) {
  return (k == FaultKind::kCableCut) || (k == FaultKind::kAdcStuck) || (k == FaultKind::kAdcRailLow) ||
         (k == FaultKind::kAdcRailHigh) || (k == FaultKind::kEncoderLoss) || (k == FaultKind::kReelSilent);
}
[[nodiscard]] constexpr bool is_can_fault(FaultKind k) {
  return (k == FaultKind::kCanDrop) || (k == FaultKind::kCanCorrupt) || (k == FaultKind::kCanDelay);
}

}  // namespace cdli::sil
