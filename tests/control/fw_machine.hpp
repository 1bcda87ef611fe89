// SPDX-License-Identifier: Apache-2.0
#pragma once
// Real firmware reels for the control tests: fw::ReelController objects on the fake HAL with a
// reel plant behind it (tests/firmware), on in-memory buses in the shipped 2 x 4 layout, and the
// host's ReelLinks on the same buses. One simulated clock; step() is one 1 ms cycle of every reel.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "can/can_backends.hpp"
#include "cdli/control/reel_link.hpp"
#include "cdli/mechanics/geometry.hpp"
#include "cdli/plant/reel_plant.hpp"
#include "core/param_store.hpp"
#include "core/reel_controller.hpp"
#include "fake_hal.hpp"
#include "plant_rig.hpp"

namespace cdli::control::testing {

// A reel's port whose transmit side can be muted: the reel runs and hears the host, but its
// frames are lost (a bus glitch), unlike `FwReel::silent` (a board that stops running).
class MutablePort final : public can::CanPort {
 public:
  explicit MutablePort(std::unique_ptr<can::CanPort> inner) : inner_(std::move(inner)) {}
  bool mute{false};
  [[nodiscard]] can::PortStatus send(const can::Frame& f) override {
    return mute ? can::PortStatus::kOk : inner_->send(f);
  }
  [[nodiscard]] can::PortStatus receive(can::Frame& f) override { return inner_->receive(f); }
  [[nodiscard]] can::PortStatus set_filters(const can::Filter* filters, std::size_t n) override {
    return inner_->set_filters(filters, n);
  }
  [[nodiscard]] can::BusState bus_state() const override { return inner_->bus_state(); }
  [[nodiscard]] const can::PortCounters& counters() const override { return inner_->counters(); }
  [[nodiscard]] const char* name() const override { return inner_->name(); }

 private:
  std::unique_ptr<can::CanPort> inner_;
};

struct FwReel {
  fwtest::FakeClock* clock;
  fwtest::FakeWatchdog wd;
  fwtest::FakeStorage storage;
  fwtest::FakeReset reset;
  fwtest::FakeEStop estop;
  fw::hal::BoardFacts facts{"lockstep", 1000U, 0.05F, 3U, 3000U, false, 12U, 1.0F};
  plant::ReelPlant plant;
  fwtest::PlantIo io;
  std::unique_ptr<MutablePort> port;
  std::unique_ptr<fw::hal::Hal> hal;
  std::unique_ptr<fw::ReelController> ctl;
  bool silent{false};  // a reel that stopped answering: not stepped

  // far_end_m: the cable's geometric length (the platform held in its fixture at home).
  FwReel(fwtest::FakeClock& c, const std::string& bus, std::uint8_t platform, std::uint8_t node, double far_end_m)
      : clock(&c), plant(fwtest::PlantRig::make_params()), io(plant) {
    plant.reset(far_end_m, 40.0);
    plant.set_brake(true);
    port = std::make_unique<MutablePort>(can::open_port(bus).port);
    fw::ParamStore ps(storage, fw::kReelParamsVersion);
    fw::ReelParams p{};
    p.control = fw::default_control_params(1000.0F);
    (void)ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
    hal = std::make_unique<fw::hal::Hal>(fw::hal::Hal{c, *port, io, io, io, wd, storage, reset, estop, facts});
    ctl = std::make_unique<fw::ReelController>(
        *hal, fw::ReelIdentity{node, platform, static_cast<std::uint16_t>(0x300U + platform * 8U + node)});
    ctl->init();
  }
  void step() {
    if (silent) return;
    ctl->poll();
    io.apply();
    (void)plant.step(1e-3);
  }
};

// `platforms` platforms (1 or 2), each with 2 buses of 4 reels, and one ReelLink per bus.
struct FwMachine {
  fwtest::FakeClock clock;
  std::vector<std::unique_ptr<FwReel>> reels;  // platform * 8 + node
  std::vector<std::unique_ptr<can::CanPort>> host_ports;
  std::vector<std::unique_ptr<ReelLink>> links;  // platform * 2 + bus

  FwMachine(const mech::Machine& machine, const std::string& tag, int platforms) {
    clock.t_us = 1000U;
    for (std::uint8_t p = 0U; p < platforms; ++p) {
      for (std::uint8_t b = 0U; b < 2U; ++b) {
        const std::string bus = "mem:" + tag + "-p" + std::to_string(p) + "b" + std::to_string(b);
        for (std::uint8_t k = 0U; k < 4U; ++k) {
          const auto node = static_cast<std::uint8_t>(b * 4U + k);
          const mech::PlatformModel& pm = machine.platform[p];
          const double rho_home_m = (pm.anchor[node] - pm.home.p - pm.home.Q * pm.attach_PF[node]).norm();
          reels.push_back(std::make_unique<FwReel>(clock, bus, p, node, rho_home_m));
        }
        host_ports.push_back(can::open_port(bus).port);
        ReelLinkConfig cfg;
        cfg.platform = p;
        cfg.first_node = static_cast<std::uint8_t>(b * 4U);
        cfg.reel_count = 4;
        cfg.ft_node = b == 0U;
        cfg.imu_node = b == 1U;
        cfg.epoch = static_cast<std::uint16_t>(0xB000U + p);
        links.push_back(std::make_unique<ReelLink>(*host_ports.back(), cfg));
      }
    }
  }
  FwReel& reel(int platform, int node) { return *reels[static_cast<std::size_t>(platform * 8 + node)]; }
  void step_reels() {
    clock.t_us += 1000U;
    for (auto& r : reels) r->step();
  }
};

}  // namespace cdli::control::testing
