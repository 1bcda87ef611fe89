// SPDX-License-Identifier: Apache-2.0
#pragma once
// Brings one platform's 8 reels (on its two ReelLinks) from boot to ACTIVE, the way the reel
// firmware expects it (firmware/core/reel_controller.cpp, docs/reel-firmware.md):
//   1. kWaitNodes: every reel sends heartbeats and statuses, each with the expected firmware
//      version (0 accepts any), and is in IDLE or a latched state;
//   2. kClearing: ClearFaults to every reel in TIMEOUT/FAULT/ESTOP until all are IDLE;
//   3. kArming: Arm to every IDLE reel until all are in PRETENSION (they hold tau_min; the
//      setpoint watchdog starts, so from here the caller sends setpoints every cycle in mode
//      kHoldMinimum);
//   4. kHoming: with the platform in its fixture at `home`, SetLengthOffset(rho_i(home) in um,
//      less the cable's elastic stretch at its measured tension) to every reel (the firmware
//      takes the current encoder position as that length), until every status reports that
//      length within home_tol_m;
//   5. kTracking: the caller now sends track-mode setpoints; done when all 8 are ACTIVE.
// kNodesReady, kArmed and kActive are milestones: the sequence stops at the one its caller
// asked for (start/resume `until`) and goes on from there when resumed, so the host state
// machine can hold READY (nodes ready) and ARMED (pretension, homed) for as long as it wants.
// Every phase has a bound in cycles; a phase that does not finish fails the sequence with a
// reason that names the phase and the first reel that held it up. Commands are repeated every
// retry_cycles while a reel has not answered. Allocation-free; one step() per cycle after the
// links' poll().
#include <array>
#include <cstdint>

#include "cdli/control/reel_link.hpp"

namespace cdli::control {

enum class SeqPhase : std::uint8_t {
  kOff = 0,
  kWaitNodes,
  kNodesReady,  // milestone
  kClearing,
  kArming,
  kHoming,
  kArmed,  // milestone: all PRETENSION and homed
  kTracking,
  kActive,  // milestone
  kFailed
};
[[nodiscard]] const char* to_string(SeqPhase p) noexcept;

struct SequencerConfig {
  std::uint32_t expected_fw_version{0};   // 0: any
  std::uint32_t fresh_cycles{5};          // a status older than this does not count
  std::uint32_t retry_cycles{20};         // re-send a command a reel has not acted on
  std::uint32_t wait_nodes_cycles{1500};  // heartbeats come at 10 Hz: > 1 period
  std::uint32_t clear_cycles{200};
  std::uint32_t arm_cycles{200};
  std::uint32_t home_cycles{200};
  std::uint32_t track_cycles{200};
  double home_tol_m{5e-5};
  // The encoder measures the unstretched cable; the home length is geometric. With EA > 0 the
  // offset sent is rho_home / (1 + T / EA) with T the reel's measured tension (k = EA / L).
  double cable_EA_N{0.0};
};

// What the caller must send this cycle besides the sequencer's own commands.
struct SeqRequest {
  bool send_setpoints{false};  // from kArming on: the reels' setpoint watchdog runs
  protocol::SetpointMode mode{protocol::SetpointMode::kHoldMinimum};
};

class Sequencer {
 public:
  // links[0] carries nodes 0-3, links[1] nodes 4-7 (any split works: each node is sent to the
  // link that has it). home_length_m: the IKP lengths at the home pose.
  Sequencer(std::array<ReelLink*, 2> links, const std::array<double, kReelsPerPlatform>& home_length_m,
            const SequencerConfig& cfg = {});

  // Begins at kWaitNodes and stops at the milestone `until` (kNodesReady, kArmed or kActive).
  void start(SeqPhase until = SeqPhase::kActive);
  // Goes on from the current milestone to a later one (no effect when failed or off).
  void resume(SeqPhase until);
  void abort();  // to kOff (the caller takes over: stop, disarm)
  SeqRequest step();

  [[nodiscard]] SeqPhase phase() const { return phase_; }
  [[nodiscard]] bool reached(SeqPhase milestone) const { return phase_ == milestone; }
  [[nodiscard]] bool done() const { return phase_ == SeqPhase::kActive; }
  [[nodiscard]] bool failed() const { return phase_ == SeqPhase::kFailed; }
  // Why it failed: "<phase>: reel <n> <what>" (static storage, valid until the next start()).
  [[nodiscard]] const char* failure() const { return failure_.data(); }
  [[nodiscard]] std::uint32_t phase_cycles() const { return cycles_; }
  [[nodiscard]] std::uint32_t commands_sent() const { return commands_; }

 private:
  [[nodiscard]] ReelLink* link_of(std::uint8_t node) const;
  [[nodiscard]] const ReelFeedback* fresh(std::uint8_t node) const;
  void enter(SeqPhase p);
  void fail(const char* what, int node);
  void command_pending(protocol::Command c, std::uint8_t node, std::int32_t arg);

  std::array<ReelLink*, 2> links_;
  std::array<double, kReelsPerPlatform> home_m_{};
  std::array<double, kReelsPerPlatform> homed_m_{};  // the offset last sent
  SequencerConfig cfg_;
  SeqPhase phase_{SeqPhase::kOff};
  SeqPhase until_{SeqPhase::kActive};
  std::uint32_t cycles_{0};
  std::uint32_t commands_{0};
  std::array<std::uint32_t, kReelsPerPlatform> last_sent_{};
  std::array<bool, kReelsPerPlatform> sent_{};
  std::array<char, 96> failure_{};
};

}  // namespace cdli::control
