// SPDX-License-Identifier: Apache-2.0
#pragma once
// FDCAN1 behind the CanPort interface: CAN FD at 1 Mbit/s nominal and 5 Mbit/s data with BRS
// (bit timing in board.hpp), hardware acceptance filters, the Tx FIFO (frames leave in the order
// they were queued, as the sequence counters need), Rx FIFO 0, bus-off detection and restart.
// Never blocks: every call touches at most one FIFO's three elements.

#include <cstddef>
#include <cstdint>

#include "cdli/can/can_port.hpp"
#include "hal/hal.hpp"

namespace cdli::board::stm32g474 {

class FdcanPort final : public can::CanPort {
 public:
  explicit constexpr FdcanPort(fw::hal::Clock& clock) : clock_{clock} {}

  // Clock, pins, bit timing and message RAM; then an internal-loopback self-test (a frame sent
  // and received inside the controller, nothing on the bus); then joins the bus. false when the
  // controller did not answer or the loopback frame did not come back: bus_state() then reads
  // bus-off, which the core's self-test reports.
  [[nodiscard]] bool init();

  can::PortStatus send(const can::Frame& frame) override;
  can::PortStatus receive(can::Frame& frame) override;
  can::PortStatus set_filters(const can::Filter* filters, std::size_t n) override;
  can::BusState bus_state() const override;
  const can::PortCounters& counters() const override { return counters_; }
  const char* name() const override { return "fdcan1"; }

  [[nodiscard]] bool loopback_passed() const { return loopback_ok_; }
  [[nodiscard]] std::uint32_t tx_refused_bus_off() const { return tx_bus_off_; }
  [[nodiscard]] std::uint32_t restarts() const { return restarts_; }

 private:
  [[nodiscard]] bool enter_init();
  void leave_init();
  void write_filters();
  [[nodiscard]] bool loopback_test();
  void service();  // bus-off, error-passive and overflow bookkeeping; the restart
  void write_tx(std::uint32_t index, const can::Frame& f);
  [[nodiscard]] bool read_rx(std::uint32_t index, can::Frame& f);

  fw::hal::Clock& clock_;
  can::Filter filters_[can::kMaxFilters]{};
  std::size_t n_filters_{0U};
  can::PortCounters counters_{};
  std::uint32_t tx_bus_off_{0U};
  std::uint32_t restarts_{0U};
  std::uint32_t bus_off_since_us_{0U};
  bool bus_off_{false};
  bool error_passive_{false};
  bool loopback_ok_{false};
};

}  // namespace cdli::board::stm32g474
