// SPDX-License-Identifier: Apache-2.0
#include "cdli/haptics/vem_watchdog.hpp"

#include <algorithm>

namespace cdli::haptics {

VemDecision VemWatchdog::step(double now_s, bool valid_set_arrived, double load_N) {
  VemDecision d;
  if (valid_set_arrived) last_valid_s_ = now_s;
  switch (state_) {
    case VemState::kWaiting:
      if (valid_set_arrived) state_ = VemState::kLive;
      break;
    case VemState::kLive:
      if (now_s - last_valid_s_ > cfg_.timeout_s) {
        state_ = VemState::kFrozen;
        frozen_at_s_ = now_s;
        // Decided once: a foot loaded when the VEM fell silent stays held until the reset, even
        // if its load then drops (the person may shift weight; the platform must not move away).
        hold_ = load_N > cfg_.loaded_N;
        d.raise = true;
        d.event = SafetyEvent{SafetyCode::kVemSilent, foot_, now_s, now_s - last_valid_s_};
        ++events_;
      }
      break;
    case VemState::kFrozen:
      if (now_s - frozen_at_s_ >= cfg_.stop_time_s) state_ = VemState::kStopped;
      break;
    case VemState::kStopped:
      break;
  }
  d.state = state_;
  const bool faulted = state_ == VemState::kFrozen || state_ == VemState::kStopped;
  d.freeze = faulted;
  // A foot that becomes loaded while frozen is held too: never free space under a loaded foot.
  if (faulted && load_N > cfg_.loaded_N) hold_ = true;
  d.hold_admittance = faulted && hold_;
  d.motion_scale = faulted ? std::clamp(1.0 - (now_s - frozen_at_s_) / cfg_.stop_time_s, 0.0, 1.0) : 1.0;
  return d;
}

bool VemWatchdog::reset(double now_s) {
  if (now_s - last_valid_s_ > cfg_.timeout_s) return false;
  state_ = VemState::kLive;
  hold_ = false;
  return true;
}

}  // namespace cdli::haptics
