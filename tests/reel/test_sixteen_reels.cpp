// SPDX-License-Identifier: Apache-2.0
// Sixteen reel controllers in one process, as the lockstep simulator holds them: two platforms,
// each with its reels on in-memory buses (the shipped 2 x 4 layout), one simulated clock, each
// reel with its own HAL and plant. They are independent (a cut cable faults one reel only) and
// the whole run is deterministic (two runs give the same bits).
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "can/can_backends.hpp"
#include "cdli/plant/reel_plant.hpp"
#include "core/param_store.hpp"
#include "core/reel_controller.hpp"
#include "fake_hal.hpp"
#include "host_peer.hpp"
#include "plant_rig.hpp"

using namespace cdli;

namespace {

struct Reel {
  fwtest::FakeClock* clock;
  fwtest::FakeWatchdog wd;
  fwtest::FakeStorage storage;
  fwtest::FakeReset reset;
  fwtest::FakeEStop estop;
  fw::hal::BoardFacts facts{"lockstep", 1000U, 0.05F, 3U, 3000U, false, 12U, 1.0F};
  plant::ReelPlant plant;
  fwtest::PlantIo io;
  std::unique_ptr<can::CanPort> port;
  std::unique_ptr<fw::hal::Hal> hal;
  std::unique_ptr<fw::ReelController> ctl;

  Reel(fwtest::FakeClock& c, const std::string& bus, std::uint8_t platform, std::uint8_t node)
      : clock(&c), plant(fwtest::PlantRig::make_params()), io(plant) {
    plant.reset(1.5, 40.0);
    plant.set_brake(true);
    port = can::open_port(bus).port;
    fw::ParamStore ps(storage, fw::kReelParamsVersion);
    fw::ReelParams p{};
    p.control = fw::default_control_params(1000.0F);
    (void)ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
    hal = std::make_unique<fw::hal::Hal>(fw::hal::Hal{c, *port, io, io, io, wd, storage, reset, estop, facts});
    ctl = std::make_unique<fw::ReelController>(
        *hal, fw::ReelIdentity{node, platform, static_cast<std::uint16_t>(0x100U + platform * 8U + node)});
    ctl->init();
  }
  void step() {
    ctl->poll();
    io.apply();
    (void)plant.step(1e-3);
  }
};

struct Machine {
  fwtest::FakeClock clock;
  std::vector<std::unique_ptr<Reel>> reels;
  std::vector<std::unique_ptr<can::CanPort>> host_ports;
  std::vector<std::unique_ptr<test::HostPeer>> hosts;  // one per bus, talking to its reels

  explicit Machine(const std::string& tag) {
    clock.t_us = 1000U;
    for (std::uint8_t p = 0U; p < 2U; ++p) {
      for (std::uint8_t b = 0U; b < 2U; ++b) {
        const std::string bus = "mem:" + tag + "-p" + std::to_string(p) + "b" + std::to_string(b);
        for (std::uint8_t k = 0U; k < 4U; ++k) {
          reels.push_back(std::make_unique<Reel>(clock, bus, p, static_cast<std::uint8_t>(b * 4U + k)));
        }
        host_ports.push_back(can::open_port(bus).port);
      }
    }
  }
  // The host side per bus: heartbeats, arm and home every reel, then track `t_N`.
  void run(double seconds, float t_N, int cut_reel = -1) {
    const auto ticks = static_cast<int>(seconds * 1000.0);
    for (int k = 0; k < ticks; ++k) {
      clock.t_us += 1000U;
      for (std::size_t b = 0; b < host_ports.size(); ++b) {
        can::CanPort& port = *host_ports[b];
        if (k % 100 == 0) send_heartbeats(port, static_cast<std::uint8_t>(k / 100));
        for (std::uint8_t n = 0U; n < 4U; ++n) {
          const auto node = static_cast<std::uint8_t>((b % 2U) * 4U + n);
          if (k == 5) send_command(port, node, protocol::Command::kArm, 0U);
          if (k == 200) send_command(port, node, protocol::Command::kSetLengthOffset, 1U);
        }
        if (k > 5) send_setpoints(port, (k > 220) ? t_N : 30.0F, k > 220, static_cast<std::uint8_t>(k), b % 2U);
      }
      if (k == ticks / 2 && cut_reel >= 0) reels[static_cast<std::size_t>(cut_reel)]->plant.cut_cable();
      for (auto& r : reels) r->step();
      for (auto& p : host_ports) {
        can::Frame f;
        while (p->receive(f) == can::PortStatus::kOk) {
        }
      }
    }
  }
  static void send(can::CanPort& port, const auto& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    if (protocol::encode(m, node, epoch, f).ok()) (void)port.send(f);
  }
  static void send_heartbeats(can::CanPort& port, std::uint8_t seq) {
    protocol::HostHeartbeat hb{};
    hb.seq = seq;
    hb.epoch = test::HostPeer::kBridgeEpoch;
    send(port, hb, 0U, 0U);
    hb.epoch = test::HostPeer::kCliEpoch;
    send(port, hb, static_cast<std::uint8_t>(protocol::Sender::kCli), 0U);
  }
  void send_command(can::CanPort& port, std::uint8_t node, protocol::Command c, std::uint8_t seq) {
    protocol::ReelCommand m{};
    m.sender = static_cast<std::uint8_t>(protocol::Sender::kCli);
    m.command = static_cast<std::uint8_t>(c);
    m.arg = (c == protocol::Command::kSetLengthOffset) ? 1500000 : 0;
    m.seq = static_cast<std::uint8_t>(seq + static_cast<std::uint8_t>(c));
    send(port, m, node, test::HostPeer::kCliEpoch);
  }
  static void send_setpoints(can::CanPort& port, float t_N, bool track, std::uint8_t seq, std::size_t half) {
    protocol::TensionSetpoints m{};
    m.mode = static_cast<std::uint8_t>(track ? protocol::SetpointMode::kTrack : protocol::SetpointMode::kHoldMinimum);
    m.reel_mask = (half == 0U) ? 0x0FU : 0xF0U;
    m.tension_N.fill(t_N);
    m.seq = seq;
    send(port, m, 0U, test::HostPeer::kBridgeEpoch);
  }
};

}  // namespace

TEST(SixteenReels, AllSixteenTrackInLockstepAndACutCableFaultsOnlyItsReel) {
  Machine m("sixteen-a");
  m.run(1.0, 400.0F, 9);
  int active = 0;
  for (std::size_t i = 0; i < m.reels.size(); ++i) {
    const auto& r = *m.reels[i];
    if (i == 9U) {
      EXPECT_EQ(r.ctl->state(), protocol::ReelState::kFault);
      EXPECT_NE(r.ctl->faults() & protocol::kFaultCableCut, 0U);
      continue;
    }
    EXPECT_EQ(r.ctl->state(), protocol::ReelState::kActive) << "reel " << i;
    EXPECT_NEAR(r.plant.tension_N(), 400.0, 25.0) << "reel " << i;
    if (r.ctl->state() == protocol::ReelState::kActive) ++active;
  }
  EXPECT_EQ(active, 15);
}

TEST(SixteenReels, TheLockstepRunIsDeterministic) {
  Machine a("sixteen-b");
  Machine b("sixteen-c");
  a.run(0.5, 300.0F);
  b.run(0.5, 300.0F);
  for (std::size_t i = 0; i < a.reels.size(); ++i) {
    EXPECT_EQ(a.reels[i]->plant.tension_N(), b.reels[i]->plant.tension_N()) << "reel " << i;
    EXPECT_EQ(a.reels[i]->plant.encoder_count(), b.reels[i]->plant.encoder_count()) << "reel " << i;
  }
}
