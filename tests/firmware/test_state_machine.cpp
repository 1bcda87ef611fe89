// SPDX-License-Identifier: Apache-2.0
// Every state x event pair against a table written here from the rules (not read
// from the implementation).
#include "core/state_machine.hpp"
#include "fwtest.hpp"

using cdli::fw::Event;
using cdli::fw::Guards;
using cdli::fw::State;
using cdli::fw::transition;

namespace {

constexpr State B = State::kBoot;
constexpr State S = State::kSelfTest;
constexpr State I = State::kIdle;
constexpr State P = State::kPretension;
constexpr State A = State::kActive;
constexpr State T = State::kTimeout;
constexpr State F = State::kFault;
constexpr State E = State::kEStop;

struct Expect {
  State next;
  bool accepted;
};
constexpr Expect ok(State s) {
  return Expect{s, true};
}
constexpr Expect no(State s) {
  return Expect{s, false};
}

// Columns: BootDone, SelfTestPass, SelfTestFail, Arm, TrackSetpoint, Disarm, SetpointTimeout,
// Fault, EStop, Clear. Guards: cause gone, arming allowed.
// Rules: the e-stop wins everywhere; a fault latches FAULT from every unlatched state and from
// TIMEOUT; arming only from IDLE; a fresh track setpoint makes PRETENSION ACTIVE; disarm returns
// to IDLE from IDLE, PRETENSION and ACTIVE; the timeout supervises PRETENSION and ACTIVE only;
// a latched state is left only by a clear, to IDLE; everything else is refused.
constexpr Expect kTable[8][10] = {
    /* BOOT       */ {ok(S), no(B), no(B), no(B), no(B), no(B), no(B), ok(F), ok(E), no(B)},
    /* SELF_TEST  */ {no(S), ok(I), ok(F), no(S), no(S), no(S), no(S), ok(F), ok(E), no(S)},
    /* IDLE       */ {no(I), no(I), no(I), ok(P), no(I), ok(I), no(I), ok(F), ok(E), no(I)},
    /* PRETENSION */ {no(P), no(P), no(P), no(P), ok(A), ok(I), ok(T), ok(F), ok(E), no(P)},
    /* ACTIVE     */ {no(A), no(A), no(A), no(A), ok(A), ok(I), ok(T), ok(F), ok(E), no(A)},
    /* TIMEOUT    */ {no(T), no(T), no(T), no(T), no(T), no(T), no(T), ok(F), ok(E), ok(I)},
    /* FAULT      */ {no(F), no(F), no(F), no(F), no(F), no(F), no(F), no(F), ok(E), ok(I)},
    /* ESTOP      */ {no(E), no(E), no(E), no(E), no(E), no(E), no(E), no(E), ok(E), ok(I)},
};

}  // namespace

FWTEST(StateMachine, EveryStateEventPairMatchesTheRuleTable) {
  const Guards g{false, true};
  for (std::uint8_t s = 0U; s < cdli::fw::kStateCount; ++s) {
    for (std::uint8_t e = 0U; e < cdli::fw::kEventCount; ++e) {
      const auto t = transition(static_cast<State>(s), static_cast<Event>(e), g);
      const Expect x = kTable[s][e];
      FW_EXPECT_EQ(static_cast<int>(t.next), static_cast<int>(x.next));
      FW_EXPECT_EQ(t.accepted, x.accepted);
    }
  }
}

FWTEST(StateMachine, ClearIsRefusedWhileTheCausePersists) {
  const Guards cause{true, true};
  for (const State s : {T, F, E}) {
    const auto t = transition(s, Event::kClear, cause);
    FW_EXPECT(!t.accepted);
    FW_EXPECT_EQ(static_cast<int>(t.next), static_cast<int>(s));
  }
}

FWTEST(StateMachine, ArmIsRefusedWhenArmingIsNotAllowed) {
  const Guards blocked{false, false};
  const auto t = transition(I, Event::kArm, blocked);
  FW_EXPECT(!t.accepted);
  FW_EXPECT_EQ(static_cast<int>(t.next), static_cast<int>(I));
}

FWTEST(StateMachine, LatchedStatesStayLatchedUnderAnyEventButClear) {
  const Guards g{false, true};
  for (const State s : {T, F, E}) {
    for (std::uint8_t e = 0U; e < cdli::fw::kEventCount; ++e) {
      const auto ev = static_cast<Event>(e);
      if (ev == Event::kClear || ev == Event::kEStop || (s == T && ev == Event::kFault)) continue;
      const auto t = transition(s, ev, g);
      FW_EXPECT_EQ(static_cast<int>(t.next), static_cast<int>(s));
    }
  }
}

FWTEST(StateMachine, ObjectCountsRefusedEventsAndTransitions) {
  cdli::fw::StateMachine m;
  const Guards g{false, true};
  FW_EXPECT(m.handle(Event::kBootDone, g));
  FW_EXPECT(m.handle(Event::kSelfTestPass, g));
  FW_EXPECT(!m.handle(Event::kTrackSetpoint, g));  // not armed
  FW_EXPECT(m.handle(Event::kArm, g));
  FW_EXPECT(m.handle(Event::kTrackSetpoint, g));
  FW_EXPECT_EQ(static_cast<int>(m.state()), static_cast<int>(A));
  FW_EXPECT_EQ(m.refused(), 1U);
  FW_EXPECT_EQ(m.transitions(), 4U);
}
