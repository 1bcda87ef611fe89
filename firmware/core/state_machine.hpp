// SPDX-License-Identifier: Apache-2.0
#pragma once
// The reel's state machine. BOOT -> SELF_TEST -> IDLE -> PRETENSION -> ACTIVE, plus the latched
// states TIMEOUT, FAULT and ESTOP. A latched state is left only by an explicit clear while its
// cause is gone, and always to IDLE; re-arming then needs a fresh setpoint.

#include <cstdint>

#include "cdli/protocol/protocol.hpp"

namespace cdli::fw {

using State = protocol::ReelState;

enum class Event : std::uint8_t {
  kBootDone = 0U,  // init finished
  kSelfTestPass,
  kSelfTestFail,
  kArm,              // command: IDLE -> PRETENSION (hold tau_min)
  kTrackSetpoint,    // a fresh setpoint in track mode
  kDisarm,           // command: back to IDLE (brake)
  kSetpointTimeout,  // setpoint watchdog expired
  kFault,            // the safety monitor latched a fault
  kEStop,            // hardwired input or CAN broadcast
  kClear,            // command: clear faults
  kCount
};

inline constexpr std::uint8_t kStateCount = 8U;
inline constexpr std::uint8_t kEventCount = static_cast<std::uint8_t>(Event::kCount);

[[nodiscard]] constexpr bool is_latched(State s) {
  return (s == State::kTimeout) || (s == State::kFault) || (s == State::kEStop);
}

// Drives current into the motor (the reel is armed).
[[nodiscard]] constexpr bool is_energised(State s) {
  return (s == State::kPretension) || (s == State::kActive);
}

struct Guards {
  bool cause_present{false};  // for kClear: a fault bit, the e-stop input or the timeout persists
  bool arming_allowed{true};  // for kArm: config valid, self-test passed, no active fault
};

struct Transition {
  State next;
  bool accepted;  // false: the event is refused in this state (counted by the caller)
};

// The transition function: pure, so a test can check every state x event pair.
[[nodiscard]] Transition transition(State s, Event e, const Guards& g);

class StateMachine {
 public:
  [[nodiscard]] State state() const { return state_; }
  // Applies the event; returns whether it was accepted.
  bool handle(Event e, const Guards& g);
  [[nodiscard]] std::uint32_t refused() const { return refused_; }
  [[nodiscard]] std::uint32_t transitions() const { return transitions_; }

 private:
  State state_{State::kBoot};
  std::uint32_t refused_{0U};
  std::uint32_t transitions_{0U};
};

}  // namespace cdli::fw
