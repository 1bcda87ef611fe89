// SPDX-License-Identifier: Apache-2.0
#pragma once
// A CanPort wrapper that injects link faults between a node and its in-memory bus: frames
// dropped or corrupted (one bit flipped in the payload, so the E2E CRC must catch it) with a
// given probability, delayed by a fixed time, or a node whose transmitter is dead (a reel that
// stops answering). Deterministic: its own xorshift stream from the run's seed, and delayed
// frames are released by the stepper's pump() at the simulated time, never by a thread.
// No allocation after construction: the delay line is a fixed ring.

#include <array>
#include <cstdint>
#include <memory>

#include "cdli/can/can_port.hpp"
#include "cdli/sil/sil_hal.hpp"

namespace cdli::sil {

struct LinkFaults {
  double drop_probability{0.0};     // per frame, each direction
  double corrupt_probability{0.0};  // per frame, each direction
  std::uint32_t delay_us{0U};       // added to every frame sent through this port
  bool tx_dead{false};              // nothing this node sends reaches the bus
  [[nodiscard]] bool any() const {
    return (drop_probability > 0.0) || (corrupt_probability > 0.0) || (delay_us > 0U) || tx_dead;
  }
};

struct LinkFaultCounters {
  std::uint64_t dropped{0U};
  std::uint64_t corrupted{0U};
  std::uint64_t delayed{0U};
  std::uint64_t delay_overflow{0U};  // the delay line was full: the frame was lost (counted)
  std::uint64_t tx_dead{0U};
};

class FaultCanPort final : public can::CanPort {
 public:
  FaultCanPort(std::unique_ptr<can::CanPort> inner, SimClock& clock, std::uint64_t seed);

  void set_faults(const LinkFaults& f) { faults_ = f; }
  [[nodiscard]] const LinkFaults& faults() const { return faults_; }
  [[nodiscard]] const LinkFaultCounters& fault_counters() const { return fc_; }
  // Sends the delayed frames that are due at the clock's time. The stepper calls it each step.
  void pump();

  [[nodiscard]] can::PortStatus send(const can::Frame& frame) override;
  [[nodiscard]] can::PortStatus receive(can::Frame& frame) override;
  [[nodiscard]] can::PortStatus set_filters(const can::Filter* filters, std::size_t n) override {
    return inner_->set_filters(filters, n);
  }
  [[nodiscard]] can::BusState bus_state() const override { return inner_->bus_state(); }
  [[nodiscard]] const can::PortCounters& counters() const override { return inner_->counters(); }
  [[nodiscard]] const char* name() const override { return inner_->name(); }

 private:
  // Decides the fate of one frame: false when it is dropped; may flip a bit in `f`.
  bool mangle(can::Frame& f);
  [[nodiscard]] double uniform();

  static constexpr std::size_t kDelayCapacity = 512U;  // 50 ms of one node's 1 kHz status and more
  struct Delayed {
    std::uint32_t due_us{0U};
    can::Frame frame{};
  };

  std::unique_ptr<can::CanPort> inner_;
  SimClock& clock_;
  std::uint64_t rng_;
  LinkFaults faults_{};
  LinkFaultCounters fc_{};
  std::unique_ptr<std::array<Delayed, kDelayCapacity>> line_;
  std::size_t head_{0U};
  std::size_t count_{0U};
};

}  // namespace cdli::sil
