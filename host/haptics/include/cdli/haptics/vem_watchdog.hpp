// SPDX-License-Identifier: Apache-2.0
#pragma once
// "A silent VEM must not drop a standing person." After `timeout_s` (30 ms) without a valid
// contact set, for each foot: freeze the last good set, hold the loaded DOFs in admittance at
// the pose of that moment, raise one SafetyEvent, and go on to a controlled stop (the washout
// belt decelerates to rest, the hold targets stay). Never fade to free space under a loaded
// foot. The fault latches; it clears on reset() only once sets flow again.
#include <cstdint>

#include "cdli/haptics/types.hpp"

namespace cdli::haptics {

enum class SafetyCode : std::uint16_t { kNone = 0, kVemSilent = 1 };

// What the safety manager receives (that manager is another issue's; this is the event).
struct SafetyEvent {
  SafetyCode code{SafetyCode::kNone};
  std::uint8_t foot{0};
  double t_s{0.0};
  double silent_s{0.0};
};

enum class VemState : std::uint8_t { kWaiting = 0, kLive, kFrozen, kStopped };

struct VemWatchdogConfig {
  double timeout_s{0.030};
  double stop_time_s{1.0};  // the controlled stop ramps the motion targets to rest over this
  double loaded_N{30.0};    // a foot this loaded is "standing": its DOFs hold in admittance
};

struct VemDecision {
  VemState state{VemState::kWaiting};
  bool freeze{false};           // use the frozen set, ignore new ones
  bool hold_admittance{false};  // this foot is loaded: force its normal DOFs to admittance
  double motion_scale{1.0};     // 1 -> 0 over the controlled stop (washout, desired velocities)
  bool raise{false};            // an event is due this cycle
  SafetyEvent event{};
};

class VemWatchdog {
 public:
  explicit VemWatchdog(std::uint8_t foot, VemWatchdogConfig cfg = {}) : foot_(foot), cfg_(cfg) {}
  // Every cycle: now_s (monotonic), whether a valid set arrived this cycle, the foot's normal load.
  VemDecision step(double now_s, bool valid_set_arrived, double load_N);
  // Operator reset after the VEM is back; refused (false) while sets are not flowing.
  bool reset(double now_s);
  [[nodiscard]] VemState state() const { return state_; }
  [[nodiscard]] std::uint32_t events() const { return events_; }

 private:
  std::uint8_t foot_;
  VemWatchdogConfig cfg_;
  VemState state_{VemState::kWaiting};
  double last_valid_s_{0.0};
  double frozen_at_s_{0.0};
  bool hold_{false};
  std::uint32_t events_{0};
};

}  // namespace cdli::haptics
