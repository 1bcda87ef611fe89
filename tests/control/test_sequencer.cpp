// SPDX-License-Identifier: Apache-2.0
// The Sequencer against the real reel firmware: 8 fw::ReelController objects on two in-memory
// buses go from boot to ACTIVE (heartbeats, clear faults, arm, pretension, homing at the home
// pose, track) and then track the host's setpoints; latched reels are cleared first; a reel
// that never answers fails the sequence with a reason that names it.
#include <gtest/gtest.h>

#include <cstring>

#include "cdli/control/sequencer.hpp"
#include "cdli/mechanics/kinematics.hpp"
#include "common.hpp"
#include "fw_machine.hpp"

using namespace cdli;
using namespace cdli::control;
using namespace cdli::control::testing;
using protocol::ReelState;

namespace {

std::array<double, kReelsPerPlatform> home_lengths() {
  const mech::PlatformModel& pm = machine().platform[0];
  const mech::Lengths rho = oracle_lengths(pm, pm.home);
  std::array<double, kReelsPerPlatform> out{};
  for (int i = 0; i < kReelsPerPlatform; ++i) out[static_cast<std::size_t>(i)] = rho(i);
  return out;
}

// One host cycle, then one reel cycle. Returns what the sequencer asked.
SeqRequest cycle(FwMachine& m, Sequencer& seq, double track_N, std::uint16_t k) {
  for (auto& l : m.links) l->poll();
  const SeqRequest req = seq.step();
  for (auto& l : m.links) {
    (void)l->heartbeat(HostState::kArmed);
    if (req.send_setpoints) {
      std::array<double, kReelsPerPlatform> t{};
      t.fill(req.mode == protocol::SetpointMode::kTrack ? track_N : 30.0);
      (void)l->setpoints(req.mode, t, k);
    }
  }
  m.step_reels();
  return req;
}

}  // namespace

TEST(Sequencer, EightFirmwareReelsGoFromBootToActiveAndTrack) {
  FwMachine m(machine(), "ctl-seq-a", 1);
  const auto home = home_lengths();
  SequencerConfig cfg;
  cfg.cable_EA_N = machine().reel.cable_EA_N;
  Sequencer seq({m.links[0].get(), m.links[1].get()}, home, cfg);
  seq.start(SeqPhase::kActive);
  int k = 0;
  for (; k < 2000 && !seq.done() && !seq.failed(); ++k) (void)cycle(m, seq, 250.0, static_cast<std::uint16_t>(k));
  ASSERT_TRUE(seq.done()) << seq.failure() << " (phase " << to_string(seq.phase()) << ")";
  std::printf("[ figure ] boot to ACTIVE in %d cycles, %u commands\n", k, seq.commands_sent());
  for (int n = 0; n < 8; ++n) {
    EXPECT_EQ(m.reel(0, n).ctl->state(), ReelState::kActive) << "reel " << n;
    EXPECT_TRUE(m.reel(0, n).ctl->homed());
  }
  // Homed: each reel's length, stretched at its measured tension, is the IKP length at home
  // (the platform is held there; the plant's far end is that length).
  for (int n = 0; n < 8; ++n) {
    const ReelLink& l = *m.links[static_cast<std::size_t>(n / 4)];
    const ReelFeedback& f = l.reel(static_cast<std::uint8_t>(n));
    const double rho = f.status.length_m * (1.0 + f.status.tension_N / machine().reel.cable_EA_N);
    EXPECT_NEAR(rho, home[static_cast<std::size_t>(n)], 1e-4) << "reel " << n;
  }
  for (int i = 0; i < 400; ++i) (void)cycle(m, seq, 250.0, static_cast<std::uint16_t>(k + i));
  for (int n = 0; n < 8; ++n) {
    EXPECT_EQ(m.reel(0, n).ctl->state(), ReelState::kActive) << "reel " << n;
    EXPECT_NEAR(m.reel(0, n).plant.tension_N(), 250.0, 25.0) << "reel " << n;
  }
}

TEST(Sequencer, LatchedReelsAreClearedFirst_MilestonesHold) {
  FwMachine m(machine(), "ctl-seq-b", 1);
  // Every reel latches ESTOP from a broadcast before the sequence starts.
  for (int i = 0; i < 5; ++i) m.step_reels();
  (void)m.links[0]->heartbeat(HostState::kBoot, true);
  (void)m.links[1]->heartbeat(HostState::kBoot, true);
  (void)m.links[0]->estop(1U, 0xFFU);
  (void)m.links[1]->estop(1U, 0xFFU);
  for (int i = 0; i < 5; ++i) m.step_reels();
  for (int n = 0; n < 8; ++n) ASSERT_EQ(m.reel(0, n).ctl->state(), ReelState::kEStop);
  Sequencer seq({m.links[0].get(), m.links[1].get()}, home_lengths());
  seq.start(SeqPhase::kArmed);
  int k = 0;
  for (; k < 2000 && !seq.reached(SeqPhase::kArmed) && !seq.failed(); ++k) {
    (void)cycle(m, seq, 100.0, static_cast<std::uint16_t>(k));
  }
  ASSERT_TRUE(seq.reached(SeqPhase::kArmed)) << seq.failure();
  // The milestone holds: the reels stay in PRETENSION while hold-minimum setpoints flow.
  for (int i = 0; i < 100; ++i) (void)cycle(m, seq, 100.0, static_cast<std::uint16_t>(k + i));
  EXPECT_TRUE(seq.reached(SeqPhase::kArmed));
  for (int n = 0; n < 8; ++n) EXPECT_EQ(m.reel(0, n).ctl->state(), ReelState::kPretension) << "reel " << n;
  seq.resume(SeqPhase::kActive);
  for (int i = 0; i < 300 && !seq.done(); ++i) (void)cycle(m, seq, 100.0, static_cast<std::uint16_t>(k + 100 + i));
  EXPECT_TRUE(seq.done()) << seq.failure();
}

TEST(Sequencer, AReelThatNeverAnswers_FailsTheSequenceNamingIt) {
  FwMachine m(machine(), "ctl-seq-c", 1);
  m.reel(0, 6).silent = true;
  SequencerConfig cfg;
  cfg.wait_nodes_cycles = 300;
  Sequencer seq({m.links[0].get(), m.links[1].get()}, home_lengths(), cfg);
  seq.start();
  for (int k = 0; k < 1000 && !seq.failed(); ++k) (void)cycle(m, seq, 100.0, static_cast<std::uint16_t>(k));
  ASSERT_TRUE(seq.failed());
  EXPECT_STREQ(seq.failure(), "wait-nodes: reel 6 sent no heartbeat");
  // No reel was armed.
  for (int n = 0; n < 8; ++n) EXPECT_NE(m.reel(0, n).ctl->state(), ReelState::kPretension);
}
