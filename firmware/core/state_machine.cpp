// SPDX-License-Identifier: Apache-2.0
#include "core/state_machine.hpp"

namespace cdli::fw {

Transition transition(State s, Event e, const Guards& g) {
  const Transition refuse{s, false};
  // The e-stop wins from everywhere; re-asserting it in ESTOP is accepted and changes nothing.
  if (e == Event::kEStop) {
    return Transition{State::kEStop, true};
  }
  switch (s) {
    case State::kBoot:
      if (e == Event::kBootDone) return Transition{State::kSelfTest, true};
      if (e == Event::kFault) return Transition{State::kFault, true};
      return refuse;
    case State::kSelfTest:
      if (e == Event::kSelfTestPass) return Transition{State::kIdle, true};
      if ((e == Event::kSelfTestFail) || (e == Event::kFault)) return Transition{State::kFault, true};
      return refuse;
    case State::kIdle:
      if ((e == Event::kArm) && g.arming_allowed) return Transition{State::kPretension, true};
      if (e == Event::kFault) return Transition{State::kFault, true};
      if (e == Event::kDisarm) return Transition{State::kIdle, true};
      return refuse;
    case State::kPretension:
    case State::kActive:
      // A fresh track setpoint makes PRETENSION active (and keeps ACTIVE active).
      if (e == Event::kTrackSetpoint) return Transition{State::kActive, true};
      if (e == Event::kDisarm) return Transition{State::kIdle, true};
      if (e == Event::kSetpointTimeout) return Transition{State::kTimeout, true};
      if (e == Event::kFault) return Transition{State::kFault, true};
      return refuse;
    case State::kTimeout:
      // A fault during the safe action escalates; nothing else leaves TIMEOUT but a clear.
      if (e == Event::kFault) return Transition{State::kFault, true};
      if ((e == Event::kClear) && !g.cause_present) return Transition{State::kIdle, true};
      return refuse;
    case State::kFault:
    case State::kEStop:
      if ((e == Event::kClear) && !g.cause_present) return Transition{State::kIdle, true};
      return refuse;
  }
  return refuse;
}

bool StateMachine::handle(Event e, const Guards& g) {
  const Transition t = transition(state_, e, g);
  if (!t.accepted) {
    ++refused_;
    return false;
  }
  if (t.next != state_) {
    ++transitions_;
  }
  state_ = t.next;
  return true;
}

}  // namespace cdli::fw
