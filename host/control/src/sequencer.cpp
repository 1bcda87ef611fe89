// SPDX-License-Identifier: Apache-2.0
#include "cdli/control/sequencer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace cdli::control {

using protocol::Command;
using protocol::ReelState;

const char* to_string(SeqPhase p) noexcept {
  switch (p) {
    case SeqPhase::kOff:
      return "off";
    case SeqPhase::kWaitNodes:
      return "wait-nodes";
    case SeqPhase::kNodesReady:
      return "nodes-ready";
    case SeqPhase::kClearing:
      return "clearing";
    case SeqPhase::kArming:
      return "arming";
    case SeqPhase::kHoming:
      return "homing";
    case SeqPhase::kArmed:
      return "armed";
    case SeqPhase::kTracking:
      return "tracking";
    case SeqPhase::kActive:
      return "active";
    case SeqPhase::kFailed:
      return "failed";
  }
  return "?";
}

namespace {
bool latched(std::uint8_t s) {
  return s == static_cast<std::uint8_t>(ReelState::kTimeout) || s == static_cast<std::uint8_t>(ReelState::kFault) ||
         s == static_cast<std::uint8_t>(ReelState::kEStop);
}
bool is(std::uint8_t s, ReelState r) {
  return s == static_cast<std::uint8_t>(r);
}
}  // namespace

Sequencer::Sequencer(std::array<ReelLink*, 2> links, const std::array<double, kReelsPerPlatform>& home_length_m,
                     const SequencerConfig& cfg)
    : links_(links), home_m_(home_length_m), cfg_(cfg) {}

ReelLink* Sequencer::link_of(std::uint8_t node) const {
  for (ReelLink* l : links_) {
    if (l != nullptr && l->has_node(node)) return l;
  }
  return nullptr;
}

const ReelFeedback* Sequencer::fresh(std::uint8_t node) const {
  const ReelLink* l = link_of(node);
  if (l == nullptr) return nullptr;
  const ReelFeedback& r = l->reel(node);
  return (r.status_age <= cfg_.fresh_cycles) ? &r : nullptr;
}

void Sequencer::enter(SeqPhase p) {
  phase_ = p;
  cycles_ = 0;
  sent_.fill(false);
  last_sent_.fill(0);
}

void Sequencer::start(SeqPhase until) {
  until_ = until;
  failure_[0] = '\0';
  enter(SeqPhase::kWaitNodes);
}

void Sequencer::resume(SeqPhase until) {
  if (phase_ == SeqPhase::kOff || phase_ == SeqPhase::kFailed) return;
  if (static_cast<int>(until) > static_cast<int>(until_)) until_ = until;
}

void Sequencer::abort() {
  enter(SeqPhase::kOff);
}

void Sequencer::fail(const char* what, int node) {
  (void)std::snprintf(failure_.data(), failure_.size(), "%s: reel %d %s", to_string(phase_), node, what);
  enter(SeqPhase::kFailed);
}

void Sequencer::command_pending(Command c, std::uint8_t node, std::int32_t arg) {
  // Once at once, then again every retry_cycles while the reel has not acted on it.
  if (sent_[node] && cycles_ - last_sent_[node] < cfg_.retry_cycles) return;
  ReelLink* l = link_of(node);
  if (l == nullptr) return;
  (void)l->command(node, c, arg);
  sent_[node] = true;
  last_sent_[node] = cycles_;
  ++commands_;
}

SeqRequest Sequencer::step() {
  SeqRequest req{};
  ++cycles_;
  const auto next = [this](SeqPhase p) {
    // Milestones hold until the caller asks for more.
    if (static_cast<int>(p) <= static_cast<int>(until_)) enter(p);
  };
  switch (phase_) {
    case SeqPhase::kOff:
    case SeqPhase::kFailed:
      return req;
    case SeqPhase::kWaitNodes: {
      int waiting = -1;
      const char* what = "sent no heartbeat";
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelLink* l = link_of(n);
        if (l == nullptr) {
          waiting = n;
          what = "is on no link";
          break;
        }
        const ReelFeedback& r = l->reel(n);
        if (r.heartbeats == 0) {
          waiting = n;
          break;
        }
        if (cfg_.expected_fw_version != 0 && r.heartbeat.fw_version != cfg_.expected_fw_version) {
          waiting = n;
          what = "has an unexpected firmware version";
          break;
        }
        if (fresh(n) == nullptr) {
          waiting = n;
          what = "sends no status";
          break;
        }
        const std::uint8_t s = r.status.state;
        if (!(is(s, ReelState::kIdle) || latched(s) || is(s, ReelState::kPretension) || is(s, ReelState::kActive))) {
          waiting = n;
          what = "did not finish its boot";
          break;
        }
      }
      if (waiting < 0) {
        phase_ = SeqPhase::kNodesReady;
        cycles_ = 0;
        next(SeqPhase::kClearing);
      } else if (cycles_ > cfg_.wait_nodes_cycles) {
        fail(what, waiting);
      }
      return req;
    }
    case SeqPhase::kNodesReady:
      next(SeqPhase::kClearing);
      return req;
    case SeqPhase::kClearing: {
      int waiting = -1;
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelFeedback* r = fresh(n);
        if (r == nullptr) {
          if (waiting < 0) waiting = n;
          continue;
        }
        const std::uint8_t s = r->status.state;
        if (latched(s)) {
          command_pending(Command::kClearFaults, n, 0);
          if (waiting < 0) waiting = n;
        } else if (!is(s, ReelState::kIdle)) {
          // Armed from an earlier run: disarm first, the sequence starts from IDLE.
          command_pending(Command::kDisarm, n, 0);
          if (waiting < 0) waiting = n;
        }
      }
      if (waiting < 0) {
        next(SeqPhase::kArming);
      } else if (cycles_ > cfg_.clear_cycles) {
        fail("did not reach IDLE (a fault persists)", waiting);
      }
      return req;
    }
    case SeqPhase::kArming: {
      req.send_setpoints = true;
      int waiting = -1;
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelFeedback* r = fresh(n);
        if (r == nullptr) {
          if (waiting < 0) waiting = n;
          continue;
        }
        const std::uint8_t s = r->status.state;
        if (is(s, ReelState::kIdle)) {
          command_pending(Command::kArm, n, 0);
          if (waiting < 0) waiting = n;
        } else if (!is(s, ReelState::kPretension)) {
          if (waiting < 0) waiting = n;
          if (latched(s)) {
            fail("latched a fault while arming", n);
            return req;
          }
        }
      }
      if (waiting < 0) {
        next(SeqPhase::kHoming);
      } else if (cycles_ > cfg_.arm_cycles) {
        fail("did not reach PRETENSION", waiting);
      }
      return req;
    }
    case SeqPhase::kHoming: {
      req.send_setpoints = true;
      int waiting = -1;
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelFeedback* r = fresh(n);
        if (r == nullptr || !is(r->status.state, ReelState::kPretension)) {
          fail("left PRETENSION while homing", n);
          return req;
        }
        // The reel's encoder counts unstretched cable: at tension T the geometric length rho is
        // x (1 + T / EA) (k = EA / x), so the offset is the unstretched length at home.
        const double t_N = std::max(0.0, static_cast<double>(r->status.tension_N));
        const double x_m = cfg_.cable_EA_N > 0.0 ? home_m_[n] / (1.0 + t_N / cfg_.cable_EA_N) : home_m_[n];
        if (!sent_[n]) homed_m_[n] = x_m;
        if (std::abs(r->status.length_m - homed_m_[n]) > cfg_.home_tol_m || !sent_[n]) {
          homed_m_[n] = x_m;
          command_pending(Command::kSetLengthOffset, n, static_cast<std::int32_t>(std::lround(x_m * 1e6)));
          if (waiting < 0) waiting = n;
        }
      }
      if (waiting < 0) {
        phase_ = SeqPhase::kArmed;
        cycles_ = 0;
        next(SeqPhase::kTracking);
      } else if (cycles_ > cfg_.home_cycles) {
        fail("does not report its home length", waiting);
      }
      return req;
    }
    case SeqPhase::kArmed:
      req.send_setpoints = true;
      next(SeqPhase::kTracking);
      return req;
    case SeqPhase::kTracking: {
      req.send_setpoints = true;
      req.mode = protocol::SetpointMode::kTrack;
      int waiting = -1;
      for (std::uint8_t n = 0; n < kReelsPerPlatform; ++n) {
        const ReelFeedback* r = fresh(n);
        if (r == nullptr || !(is(r->status.state, ReelState::kActive) || is(r->status.state, ReelState::kPretension))) {
          fail("left PRETENSION before tracking", n);
          return req;
        }
        if (!is(r->status.state, ReelState::kActive) && waiting < 0) waiting = n;
      }
      if (waiting < 0) {
        enter(SeqPhase::kActive);
      } else if (cycles_ > cfg_.track_cycles) {
        fail("did not go ACTIVE on track setpoints", waiting);
      }
      return req;
    }
    case SeqPhase::kActive:
      req.send_setpoints = true;
      req.mode = protocol::SetpointMode::kTrack;
      return req;
  }
  return req;
}

}  // namespace cdli::control
