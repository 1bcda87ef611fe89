// SPDX-License-Identifier: Apache-2.0
#pragma once
// The Linux board: the HAL of one reel as a process. Sensors and actuators come either from
// the simulator through a shared-memory HIL slot (hil_slot.hpp) or from a built-in single-reel
// plant for standalone runs. Everything is opened and allocated in open(); afterwards nothing
// allocates, and tick() never blocks.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "can/can_backends.hpp"
#include "cdli/plant/reel_plant.hpp"
#include "hal/hal.hpp"
#include "reel/board_facts.hpp"
#include "reel/hil_slot.hpp"

namespace cdli::board {

struct LinuxBoardOptions {
  std::string bus;              // CanPort spec: socketcan:can0, udp:239.255.0.1:47000, mem:...
  std::string storage_path;     // the non-volatile parameter file (created if missing)
  std::string hil;              // "" = built-in plant; else the HIL instance name ("0")
  std::uint32_t hil_index{0U};  // slot index, platform * 8 + node
  std::uint32_t watchdog_ms{100U};
  double plant_far_end_m{2.5};  // built-in plant: distance drum exit -> attachment point
  // The control period (board_facts.hpp's by default). The loop-timing trip keeps its time:
  // period_trip_count of the default period, so a faster loop trips on the same 10 ms of late
  // periods, not on a shorter stretch.
  std::uint32_t control_period_us{linux_board::kFacts.control_period_us};
};

class LinuxBoard final {
 public:
  LinuxBoard();
  ~LinuxBoard();
  LinuxBoard(const LinuxBoard&) = delete;
  LinuxBoard& operator=(const LinuxBoard&) = delete;

  // Opens every resource; on failure returns a message naming what and how to fix it.
  [[nodiscard]] std::string open(const LinuxBoardOptions& opt);
  [[nodiscard]] fw::hal::Hal& hal() { return *hal_; }
  [[nodiscard]] const fw::hal::BoardFacts& facts() const { return facts_; }

  // Before each controller pass: bring the sensors up to date (steps the built-in plant by the
  // measured dt, or reads the HIL slot). After it: publish the actuators.
  void before_poll(double dt_s);
  void after_poll();

  // Synchronous boards (the simulator sets it in the HIL region, hil_slot.hpp): the control period
  // starts on the simulator's tick instead of this process's timer.
  [[nodiscard]] bool hil_synchronous() const { return (hil_ != nullptr) && (hil_->sync_period_us != 0U); }
  // Sleeps until the simulator's next tick or the absolute CLOCK_MONOTONIC deadline; true: a tick.
  [[nodiscard]] bool wait_for_tick(const timespec& deadline);
  // After after_poll() of a period that a tick started: counts this board in, and the last one
  // wakes the simulator.
  void answer_tick();

  void set_estop(bool asserted) { estop_.on.store(asserted); }
  [[nodiscard]] bool reset_requested() const { return reset_.requested.load(); }
  [[nodiscard]] std::uint32_t hil_misses() const { return hil_misses_; }
  [[nodiscard]] const plant::ReelPlant* plant() const { return plant_.get(); }

 private:
  struct Io {
    HilSensors sensors{};
    HilActuators actuators{};
  };

  class Clock final : public fw::hal::Clock {
   public:
    std::uint32_t now_us() override;
    // HIL: the simulator's stamp of the slot's sample (its simulated clock, which ticks in
    // plant steps and lags the wall in a catch-up); the built-in plant samples now.
    bool sample_time_us(std::uint32_t& t_us) override;
    const Io* hil_io{nullptr};
  };
  class Adc final : public fw::hal::TensionAdc {
   public:
    explicit Adc(Io& io) : io_(io) {}
    bool read_counts(std::uint16_t& c) override {
      c = io_.sensors.adc_counts;
      return true;
    }

   private:
    Io& io_;
  };
  class Enc final : public fw::hal::Encoder {
   public:
    explicit Enc(Io& io) : io_(io) {}
    std::uint32_t count() override { return io_.sensors.encoder_count; }
    std::uint8_t counter_bits() const override { return 32U; }
    bool healthy() override { return io_.sensors.encoder_ok != 0U; }

   private:
    Io& io_;
  };
  class Motor final : public fw::hal::MotorDriver {
   public:
    explicit Motor(Io& io) : io_(io) {}
    void set_current_A(float a) override { io_.actuators.current_cmd_A = a; }
    void enable(bool on) override { io_.actuators.enable = on ? 1U : 0U; }
    bool fault() override { return io_.sensors.driver_fault != 0U; }
    void brake(bool engaged) override { io_.actuators.brake = engaged ? 1U : 0U; }
    float measured_current_A() override { return io_.sensors.measured_current_A; }
    float temperature_C() override { return io_.sensors.temperature_C; }
    float bus_voltage_V() override { return io_.sensors.bus_voltage_V; }

   private:
    Io& io_;
  };
  // The IWDG: a thread that re-executes the process (a reset) when not kicked in time.
  class Watchdog final : public fw::hal::HardwareWatchdog {
   public:
    void kick() override;
    std::atomic<std::uint64_t> last_kick_ns{0U};
  };
  class FileStorage final : public fw::hal::Storage {
   public:
    std::size_t size() const override { return 4096U; }
    bool read(std::size_t off, std::uint8_t* d, std::size_t n) override;
    bool write(std::size_t off, const std::uint8_t* d, std::size_t n) override;
    int fd{-1};
  };
  class Reset final : public fw::hal::ResetInfo {
   public:
    fw::hal::ResetCause cause() override { return why; }
    void request_reset() override { requested.store(true); }
    fw::hal::ResetCause why{fw::hal::ResetCause::kPowerOn};
    std::atomic<bool> requested{false};
  };
  class EStop final : public fw::hal::EStopInput {
   public:
    bool asserted() override { return on.load() || (io_ != nullptr && io_->sensors.estop != 0U); }
    std::atomic<bool> on{false};
    Io* io_{nullptr};
  };

  void watchdog_loop();

  Io io_{};
  Clock clock_{};
  Adc adc_{io_};
  Enc enc_{io_};
  Motor motor_{io_};
  Watchdog wd_{};
  FileStorage storage_{};
  Reset reset_{};
  EStop estop_{};
  std::unique_ptr<can::CanPort> can_;
  fw::hal::BoardFacts facts_{linux_board::kFacts};
  std::unique_ptr<fw::hal::Hal> hal_;
  std::unique_ptr<plant::ReelPlant> plant_;
  HilRegion* hil_{nullptr};
  std::size_t hil_bytes_{0U};
  std::uint32_t hil_index_{0U};
  std::uint32_t tick_seen_{0U};
  std::uint32_t hil_misses_{0U};
  std::uint32_t tick_{0U};
  std::string reset_path_;
  std::uint32_t watchdog_ms_{100U};
  std::atomic<bool> stop_{false};
  std::thread wd_thread_;
};

}  // namespace cdli::board
