// SPDX-License-Identifier: Apache-2.0
#pragma once
// The CAN port seen by the host and by the firmware's Linux board: non-blocking, filtered,
// counted. Backends (SocketCAN, UDP bus, in-memory) live in boards/linux/can.

#include <cstddef>
#include <cstdint>

#include "cdli/can/frame.hpp"

namespace cdli::can {

enum class PortStatus : std::uint8_t {
  kOk = 0U,
  kWouldBlock,    // nothing to receive / no room to send right now; try again next cycle
  kInvalidFrame,  // the frame itself is malformed (length, ID, flags)
  kBusOff,        // controller is bus-off; sends are refused until it recovers
  kTooManyFilters,
  kIoError,
};

[[nodiscard]] constexpr const char* to_string(PortStatus s) {
  switch (s) {
    case PortStatus::kOk:
      return "ok";
    case PortStatus::kWouldBlock:
      return "would-block";
    case PortStatus::kInvalidFrame:
      return "invalid-frame";
    case PortStatus::kBusOff:
      return "bus-off";
    case PortStatus::kTooManyFilters:
      return "too-many-filters";
    case PortStatus::kIoError:
      return "io-error";
  }
  return "unknown";
}

enum class BusState : std::uint8_t { kErrorActive = 0U, kErrorWarning, kErrorPassive, kBusOff };

[[nodiscard]] constexpr const char* to_string(BusState s) {
  switch (s) {
    case BusState::kErrorActive:
      return "error-active";
    case BusState::kErrorWarning:
      return "error-warning";
    case BusState::kErrorPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "unknown";
}

// A frame passes when (frame.id & mask) == (id & mask), as SocketCAN's can_filter.
struct Filter {
  std::uint32_t id{0U};
  std::uint32_t mask{0U};
};

inline constexpr std::size_t kMaxFilters = 16U;

[[nodiscard]] constexpr bool filters_accept(const Filter* filters, std::size_t n, std::uint32_t id) {
  if (n == 0U) {
    return true;  // no filter installed: accept everything, as a fresh SocketCAN socket does
  }
  for (std::size_t i = 0U; (i < n) && (i < kMaxFilters); ++i) {
    if ((id & filters[i].mask) == (filters[i].id & filters[i].mask)) {
      return true;
    }
  }
  return false;
}

// A port's software copy of its filters, with the argument checks every backend shares.
class FilterSet {
 public:
  // kOk when `filters`/`n` is an acceptable set; the refusals of CanPort::set_filters otherwise.
  [[nodiscard]] static PortStatus check(const Filter* filters, std::size_t n) {
    if (n > kMaxFilters) {
      return PortStatus::kTooManyFilters;
    }
    if ((n > 0U) && (filters == nullptr)) {
      return PortStatus::kInvalidFrame;  // the closest refusal: the interface has no bad-argument status
    }
    return PortStatus::kOk;
  }
  // Replaces the set; on refusal the previous set stays in force.
  [[nodiscard]] PortStatus assign(const Filter* filters, std::size_t n) {
    const PortStatus st = check(filters, n);
    if (st != PortStatus::kOk) {
      return st;
    }
    for (std::size_t i = 0U; i < n; ++i) {
      f_[i] = filters[i];
    }
    n_ = n;
    return PortStatus::kOk;
  }
  [[nodiscard]] bool accepts(std::uint32_t id) const { return filters_accept(f_, n_, id); }
  [[nodiscard]] std::size_t size() const { return n_; }

 private:
  Filter f_[kMaxFilters]{};
  std::size_t n_{0U};
};

struct PortCounters {
  std::uint64_t tx_frames{0U};
  std::uint64_t rx_frames{0U};
  std::uint64_t tx_would_block{0U};  // ENOBUFS / full queue: frame not sent, counted
  std::uint64_t tx_invalid{0U};
  std::uint64_t tx_bus_off{0U};    // refused with kBusOff: the controller was bus-off
  std::uint64_t rx_invalid{0U};    // malformed frames received and dropped
  std::uint64_t rx_filtered{0U};   // dropped by a software filter
  std::uint64_t rx_overflow{0U};   // lost because the receive queue was full
  std::uint64_t error_frames{0U};  // SocketCAN: also those the kernel dropped before we read them
  std::uint64_t bus_off_events{0U};
  std::uint64_t error_passive_events{0U};
  std::uint64_t io_errors{0U};
};

class CanPort {
 public:
  CanPort() = default;
  virtual ~CanPort() = default;
  CanPort(const CanPort&) = delete;
  CanPort& operator=(const CanPort&) = delete;
  CanPort(CanPort&&) = delete;
  CanPort& operator=(CanPort&&) = delete;

  // Never blocks. kWouldBlock when the transmit queue is full (counted); kBusOff while the
  // controller is bus-off (counted in tx_bus_off).
  [[nodiscard]] virtual PortStatus send(const Frame& frame) = 0;
  // Never blocks. kWouldBlock when no frame is pending. Error frames are consumed
  // internally (they update state() and counters()) and never returned as data.
  // Malformed, foreign and filtered frames are dropped and counted; a call skips only a
  // bounded number of them, then returns kWouldBlock even though more may be queued:
  // "nothing more this cycle", so a flood of bad frames cannot stretch a control cycle.
  // The next call continues where this one stopped.
  [[nodiscard]] virtual PortStatus receive(Frame& frame) = 0;
  // Replaces the filter set; n == 0 accepts everything.
  [[nodiscard]] virtual PortStatus set_filters(const Filter* filters, std::size_t n) = 0;
  [[nodiscard]] virtual BusState bus_state() const = 0;
  [[nodiscard]] virtual const PortCounters& counters() const = 0;
  [[nodiscard]] virtual const char* name() const = 0;
};

}  // namespace cdli::can
