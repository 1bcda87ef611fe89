// SPDX-License-Identifier: Apache-2.0
#pragma once
// The whole reel controller on the reel plant model: the plant stands behind the ADC, the
// encoder and the motor driver of an otherwise fake HAL, and a host sends real protocol frames.
// Freestanding, so the same cases can run on the target.

#include <cmath>

#include "cdli/plant/reel_plant.hpp"
#include "cdli/protocol/protocol.hpp"
#include "core/param_store.hpp"
#include "core/reel_controller.hpp"
#include "fake_hal.hpp"

namespace cdli::fwtest {

class PlantIo final : public fw::hal::TensionAdc, public fw::hal::Encoder, public fw::hal::MotorDriver {
 public:
  explicit PlantIo(plant::ReelPlant& p) : plant_(p) {}
  bool read_counts(std::uint16_t& c) override {
    c = plant_.adc_counts();
    return true;
  }
  std::uint32_t count() override { return plant_.encoder_count(); }
  std::uint8_t counter_bits() const override { return plant_.params().encoder_counter_bits; }
  bool healthy() override { return true; }
  void set_current_A(float a) override { cmd_A_ = a; }
  void enable(bool on) override { enabled_ = on; }
  bool fault() override { return false; }
  void brake(bool engaged) override { plant_.set_brake(engaged); }
  float measured_current_A() override { return static_cast<float>(plant_.measured_current_A()); }
  float temperature_C() override { return static_cast<float>(plant_.temperature_C()); }
  float bus_voltage_V() override { return static_cast<float>(plant_.bus_voltage_V()); }
  void apply() { plant_.set_current_command_A(enabled_ ? static_cast<double>(cmd_A_) : 0.0); }
  [[nodiscard]] float command_A() const { return cmd_A_; }
  [[nodiscard]] bool enabled() const { return enabled_; }

 private:
  plant::ReelPlant& plant_;
  float cmd_A_{0.0F};
  bool enabled_{false};
};

struct PlantRig {
  static constexpr std::uint16_t kBridgeEpoch = 0x1B1BU;
  static constexpr std::uint16_t kCliEpoch = 0x0C0CU;
  static constexpr std::uint16_t kReelEpoch = 0x7E7EU;
  static constexpr std::uint8_t kNode = 4U;

  explicit PlantRig(std::uint32_t period_us, double cable_length_m = 1.5)
      : facts{"plant", period_us, 0.05F, 3U, 3U * period_us, false, 12U, 1.0F},
        plant{make_params()},
        io{plant},
        hal{clock, can, io, io, io, wd, storage, reset, estop, facts},
        reel{hal, fw::ReelIdentity{kNode, 0U, kReelEpoch}} {
    cable_m = cable_length_m;
    plant.reset(cable_m, 40.0);
    plant.set_brake(true);
    clock.t_us = 5000000U;
    fw::ParamStore ps(storage, fw::kReelParamsVersion);
    fw::ReelParams p{};
    p.control = fw::default_control_params(1.0e6F / static_cast<float>(period_us));
    (void)ps.save(reinterpret_cast<const std::uint8_t*>(&p), sizeof(p));
    reel.init();
  }
  static plant::ReelPlantParams make_params() {
    plant::ReelPlantParams p{};
    p.encoder_counter_bits = 32U;
    return p;
  }
  // One control period: the host side (setpoints every 1 ms), the controller, the plant.
  void tick() {
    clock.t_us += facts.control_period_us;
    elapsed_us += facts.control_period_us;
    if (streaming && (elapsed_us - last_sp_us >= 1000U)) {
      last_sp_us = elapsed_us;
      setpoint(setpoint_N, mode);
    }
    if (far_amp_m > 0.0) {
      // The platform moves the attachment point: the cable length follows it.
      const double w = 6.283185307179586 * far_hz;
      const double t = static_cast<double>(elapsed_us - sway_start_us) * 1e-6;
      plant.set_far_end(cable_m + far_amp_m * std::sin(w * t), far_amp_m * w * std::cos(w * t));
    }
    reel.poll();
    io.apply();
    (void)plant.step(static_cast<double>(facts.control_period_us) * 1e-6);
  }
  void run_s(double s) {
    const auto n = static_cast<std::uint32_t>(s * 1e6 / static_cast<double>(facts.control_period_us));
    for (std::uint32_t i = 0U; i < n; ++i) tick();
  }
  template <typename T>
  void push(const T& m, std::uint8_t node, std::uint16_t epoch) {
    can::Frame f;
    (void)protocol::encode(m, node, epoch, f);
    (void)can.push_rx(f);
    can.clear_tx();  // the test reads the controller, not its frames
  }
  void setpoint(float t_N, protocol::SetpointMode m) {
    protocol::TensionSetpoints sp{};
    sp.mode = static_cast<std::uint8_t>(m);
    sp.reel_mask = 0xFFU;
    sp.tension_N.fill(t_N);
    sp.seq = sp_seq++;
    push(sp, 0U, kBridgeEpoch);
  }
  void command(protocol::Command c, std::int32_t arg = 0) {
    protocol::ReelCommand cmd{};
    cmd.sender = static_cast<std::uint8_t>(protocol::Sender::kCli);
    cmd.command = static_cast<std::uint8_t>(c);
    cmd.arg = arg;
    cmd.seq = cmd_seq++;
    push(cmd, kNode, kCliEpoch);
  }
  void param(std::uint16_t id, float value) {
    protocol::ParamRequest r{};
    r.sender = static_cast<std::uint8_t>(protocol::Sender::kCli);
    r.op = static_cast<std::uint8_t>(protocol::ParamOp::kSet);
    r.param_id = id;
    r.value = value;
    r.seq = param_seq++;
    push(r, kNode, kCliEpoch);
  }
  // The bridge's and the cli's heartbeats: their frames are accepted from now on.
  void heartbeats() {
    protocol::HostHeartbeat hb{};
    hb.epoch = kBridgeEpoch;
    hb.seq = hb_seq++;
    push(hb, 0U, 0U);
    hb.epoch = kCliEpoch;
    push(hb, static_cast<std::uint8_t>(protocol::Sender::kCli), 0U);
    tick();
  }
  // GIVEN heartbeats seen, armed, homed at the cable length, streaming `t_N` in track mode.
  void arm_home_track(float t_N) {
    heartbeats();
    command(protocol::Command::kArm);
    streaming = true;
    setpoint_N = 30.0F;
    mode = protocol::SetpointMode::kHoldMinimum;
    run_s(0.3);
    command(protocol::Command::kSetLengthOffset, static_cast<std::int32_t>(cable_m * 1e6));
    run_s(0.01);
    setpoint_N = t_N;
    mode = protocol::SetpointMode::kTrack;
  }

  FakeClock clock;
  FakeCan can;
  FakeWatchdog wd;
  FakeStorage storage;
  FakeReset reset;
  FakeEStop estop;
  fw::hal::BoardFacts facts;
  plant::ReelPlant plant;
  PlantIo io;
  fw::hal::Hal hal;
  fw::ReelController reel;
  std::uint32_t elapsed_us{0U};
  std::uint32_t last_sp_us{0U};
  bool streaming{false};
  float setpoint_N{30.0F};
  protocol::SetpointMode mode{protocol::SetpointMode::kHoldMinimum};
  std::uint8_t sp_seq{0U};
  std::uint8_t cmd_seq{0U};
  std::uint8_t param_seq{0U};
  std::uint8_t hb_seq{0U};
  double cable_m{1.5};
  double far_amp_m{0.0};
  double far_hz{1.0};
  std::uint32_t sway_start_us{0U};
  // The attachment point starts to sway from where it is (sin from phase zero: no jump).
  void start_sway(double amp_m, double hz) {
    sway_start_us = elapsed_us;
    far_amp_m = amp_m;
    far_hz = hz;
  }
};

}  // namespace cdli::fwtest
