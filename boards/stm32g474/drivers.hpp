// SPDX-License-Identifier: Apache-2.0
#pragma once
// Register-level drivers of the reel board behind the core's HAL (firmware/hal/hal.hpp). Each
// driver has a trivial constructor (no hardware access before main configures the clocks) and an
// init() that main() calls once; every call the core makes is bounded and non-blocking except
// Storage::write, which the core calls only in IDLE.

#include <cstddef>
#include <cstdint>

#include "board.hpp"
#include "hal/hal.hpp"

namespace cdli::board::stm32g474 {

// GPIO set-up by the pin table.
void gpio_output(const Pin& p, bool high);
void gpio_input_pulldown(const Pin& p);
void gpio_alternate(const Pin& p, bool pull_up);
void gpio_analog(const Pin& p);
void gpio_write(const Pin& p, bool high);
[[nodiscard]] bool gpio_read(const Pin& p);

// TIM2, 32 bits at 1 MHz: wraps every 2^32 us as the HAL requires.
class UsClock final : public fw::hal::Clock {
 public:
  void init();
  std::uint32_t now_us() override;
};

// TIM5 in encoder mode 3 (x4 on both channels), a 32-bit counter.
class QuadEncoder final : public fw::hal::Encoder {
 public:
  void init();
  std::uint32_t count() override;
  std::uint8_t counter_bits() const override { return 32U; }
  // An A/B encoder without a line-break output cannot report itself broken: the board checks only
  // that the counter runs; the core's jump detector catches a garbled count.
  bool healthy() override;
};

// ADC1 injected sequence of four channels (tension, drive current, temperature, bus voltage),
// software-triggered: read_counts() takes the finished sequence and starts the next one, so each
// reading is one control period old and no call waits on a conversion (4 x 60 ADC clocks at
// 42.5 MHz = 5.6 us, far inside the period).
class AnalogFrontEnd final : public fw::hal::TensionAdc {
 public:
  [[nodiscard]] bool init(fw::hal::Clock& clock);
  bool read_counts(std::uint16_t& counts) override;
  [[nodiscard]] std::uint16_t imon_counts() const { return imon_; }
  [[nodiscard]] std::uint16_t temp_counts() const { return temp_; }
  [[nodiscard]] std::uint16_t vbus_counts() const { return vbus_; }

 private:
  bool take();
  std::uint16_t tension_{0U};
  std::uint16_t imon_{0U};
  std::uint16_t temp_{0U};
  std::uint16_t vbus_{0U};
};

// The drive: TIM1 CH1 PWM current command (50 % = 0 A), enable and brake outputs, fault input;
// measured current, temperature and bus voltage from the analog front end.
class MotorDrive final : public fw::hal::MotorDriver {
 public:
  explicit constexpr MotorDrive(AnalogFrontEnd& analog) : analog_{analog} {}
  void init();  // brake engaged, drive disabled, 0 A: the state before anything else runs
  void set_current_A(float current_A) override;
  void enable(bool on) override;
  bool fault() override;
  void brake(bool engaged) override;
  float measured_current_A() override;
  float temperature_C() override;
  float bus_voltage_V() override;

 private:
  AnalogFrontEnd& analog_;
  bool enabled_{false};
};

class IndependentWatchdog final : public fw::hal::HardwareWatchdog {
 public:
  [[nodiscard]] bool start();
  void kick() override;
};

// Two 2 KB pages at the end of bank 2, one per parameter copy. Flash cannot be rewritten in
// place: a write whose target is not blank erases every page it touches first. That is exactly
// ParamStore's pattern (payload, then the header of the same copy); a caller that writes one page
// in several unordered pieces would lose data. Offsets must be 8-byte aligned (the programming
// unit is a double word); the tail of the last double word is left erased (0xFF).
class FlashStorage final : public fw::hal::Storage {
 public:
  explicit constexpr FlashStorage(fw::hal::Clock& clock) : clock_{clock} {}
  std::size_t size() const override { return kParamSize; }
  bool read(std::size_t offset, std::uint8_t* data, std::size_t len) override;
  bool write(std::size_t offset, const std::uint8_t* data, std::size_t len) override;

 private:
  bool erase_page(std::uint32_t addr);
  bool program_dword(std::uint32_t addr, std::uint32_t lo, std::uint32_t hi);
  bool wait_idle(std::uint32_t timeout_us);
  fw::hal::Clock& clock_;
};

// RCC_CSR read once at boot (then cleared), so the cause survives until the next reset.
class ResetCauseInfo final : public fw::hal::ResetInfo {
 public:
  void capture();
  fw::hal::ResetCause cause() override { return cause_; }
  void request_reset() override;

 private:
  fw::hal::ResetCause cause_{fw::hal::ResetCause::kUnknown};
};

class EStopPin final : public fw::hal::EStopInput {
 public:
  void init();
  bool asserted() override;
};

// Outputs to their safe levels with nothing but GPIO (usable from a fault handler).
void force_safe_outputs();

}  // namespace cdli::board::stm32g474
