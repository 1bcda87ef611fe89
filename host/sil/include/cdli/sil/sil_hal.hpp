// SPDX-License-Identifier: Apache-2.0
#pragma once
// The HAL one firmware reel core sees inside the lockstep SIL: a simulated clock shared by all
// sixteen cores, the tension ADC, encoder and motor driver of one plant::ReelPlant of the
// MachinePlant, and plain in-memory watchdog, storage, reset and e-stop. Every object is built
// once; the calls only read or write the plant. The knobs are the fault injections at the reel
// (a stuck or railed tension sensor is the plant's own ADC model; encoder loss is here).

#include <array>
#include <cstdint>
#include <cstring>

#include "cdli/plant/reel_plant.hpp"
#include "hal/hal.hpp"

namespace cdli::sil {

// The SIL's one time base: microseconds since the start of the run, advanced by the stepper.
class SimClock final : public fw::hal::Clock {
 public:
  std::uint32_t now_us() override { return t_us; }
  std::uint32_t t_us{0U};
};

// The reel's sensors and actuator over the plant: the firmware reads the ADC (noise, offset,
// quantization, stuck and rail faults are the plant's) and the encoder, and commands current.
class PlantReelIo final : public fw::hal::TensionAdc, public fw::hal::Encoder, public fw::hal::MotorDriver {
 public:
  explicit PlantReelIo(plant::ReelPlant& p) : plant_(p) {}

  bool read_counts(std::uint16_t& c) override {
    c = plant_.adc_counts();
    return true;
  }
  std::uint32_t count() override {
    // A lost encoder (cable unplugged): the counter stops and the line check fails.
    if (!encoder_lost) frozen_count_ = plant_.encoder_count();
    return frozen_count_;
  }
  std::uint8_t counter_bits() const override { return plant_.params().encoder_counter_bits; }
  bool healthy() override { return !encoder_lost; }
  void set_current_A(float a) override { cmd_A_ = a; }
  void enable(bool on) override { enabled_ = on; }
  bool fault() override { return false; }
  void brake(bool engaged) override { plant_.set_brake(engaged); }
  float measured_current_A() override { return static_cast<float>(plant_.measured_current_A()); }
  float temperature_C() override { return static_cast<float>(plant_.temperature_C()); }
  float bus_voltage_V() override { return static_cast<float>(plant_.bus_voltage_V()); }

  // The driver's current loop input: what the core commanded while enabled, else nothing.
  void apply() { plant_.set_current_command_A(enabled_ ? static_cast<double>(cmd_A_) : 0.0); }
  [[nodiscard]] float command_A() const { return cmd_A_; }
  [[nodiscard]] bool enabled() const { return enabled_; }

  bool encoder_lost{false};

 private:
  plant::ReelPlant& plant_;
  float cmd_A_{0.0F};
  bool enabled_{false};
  std::uint32_t frozen_count_{0U};
};

class SimWatchdog final : public fw::hal::HardwareWatchdog {
 public:
  void kick() override { ++kicks; }
  std::uint32_t kicks{0U};
};

// The parameter flash: a RAM copy the SIL fills with the shipped parameters before init().
class SimStorage final : public fw::hal::Storage {
 public:
  static constexpr std::size_t kSize = 2048U;
  [[nodiscard]] std::size_t size() const override { return kSize; }
  bool read(std::size_t off, std::uint8_t* d, std::size_t n) override {
    if ((off > kSize) || (n > kSize - off)) return false;
    std::memcpy(d, &bytes_[off], n);
    return true;
  }
  bool write(std::size_t off, const std::uint8_t* d, std::size_t n) override {
    if ((off > kSize) || (n > kSize - off)) return false;
    std::memcpy(&bytes_[off], d, n);
    return true;
  }

 private:
  std::array<std::uint8_t, kSize> bytes_{};
};

class SimReset final : public fw::hal::ResetInfo {
 public:
  fw::hal::ResetCause cause() override { return fw::hal::ResetCause::kPowerOn; }
  void request_reset() override { ++requests; }
  std::uint32_t requests{0U};
};

class SimEStop final : public fw::hal::EStopInput {
 public:
  bool asserted() override { return on; }
  bool on{false};
};

// The SIL board's facts: the MCU's (5 kHz loop, +-5 % window) by default, since the simulated
// clock has no scheduling jitter; the period is configurable (the Linux board runs 1 kHz).
[[nodiscard]] inline fw::hal::BoardFacts sil_board_facts(std::uint32_t control_period_us) {
  return fw::hal::BoardFacts{"sil", control_period_us, 0.05F, 3U, 3U * control_period_us, false, 12U, 1.0F};
}

}  // namespace cdli::sil
