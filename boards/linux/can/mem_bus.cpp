// SPDX-License-Identifier: Apache-2.0
// In-process CAN bus for deterministic lockstep tests: a frame sent on one port is in
// every other port's receive ring when send() returns, so a test that steps nodes in a
// fixed order gets the same result on every run, independent of timing.
//
// Threading contract: all ports of one bus are used from a single thread. Nothing on the
// send/receive path is locked (that would make lockstep tests depend on the scheduler).
// Only the registry of named buses is locked, so ports of *different* buses may be opened
// and closed from different threads.
//
// Allocation: the bus and each port's ring are allocated in open_mem_bus(); send() and
// receive() only copy into / out of preallocated rings.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "can/can_backends.hpp"
#include "can/mem_bus_internal.hpp"

namespace cdli::can {
namespace {

// 1024 frames (72 KiB per port): about 110 ms of a full bus at 9 frames per 1 ms cycle, i.e.
// more than 100 lockstep steps without draining. A lockstep test drains every port every
// step, so only a test that stops draining on purpose overflows it; a ring big enough for
// seconds of traffic would only cost memory per port without catching anything more.
constexpr std::size_t kRingCapacity = 1024U;
// Ports per bus reserved at the bus's creation; more are allowed (the vector grows in open).
constexpr std::size_t kExpectedPorts = 16U;

constexpr std::uint8_t kKnownFlags = kFlagFd | kFlagBrs | kFlagEsi;

class MemPort;

struct MemBus {
  std::string name;
  std::vector<MemPort*> ports;
};

// Buses live as long as a port is attached; the last port to detach removes the bus, so a
// later open of the same name starts from an empty bus (tests do not leak into each other).
std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

std::map<std::string, std::unique_ptr<MemBus>, std::less<>>& registry() {
  static std::map<std::string, std::unique_ptr<MemBus>, std::less<>> buses;
  return buses;
}

// Only the bytes the frame carries are copied; the rest is zeroed so receivers never see
// stale payload from whatever the sender's buffer held beyond len.
void canonical_copy(const Frame& in, Frame& out) {
  out.id = in.id;
  out.len = in.len;
  out.flags = static_cast<std::uint8_t>(in.flags & kKnownFlags);
  std::memcpy(out.data, in.data, in.len);
  std::memset(out.data + in.len, 0, kMaxFdLen - in.len);
}

class MemPort final : public CanPort {
 public:
  MemPort(MemBus* bus, std::string port_name)
      : bus_(bus), name_(std::move(port_name)), ring_(new Frame[kRingCapacity]) {}

  ~MemPort() override {
    const std::lock_guard<std::mutex> lock(registry_mutex());
    auto& ports = bus_->ports;
    for (auto it = ports.begin(); it != ports.end(); ++it) {
      if (*it == this) {
        ports.erase(it);
        break;
      }
    }
    if (ports.empty()) {
      // Erasing destroys the bus; bus_ is not used after this point.
      auto& buses = registry();
      const auto found = buses.find(bus_->name);
      if (found != buses.end()) {
        buses.erase(found);
      }
    }
  }

  MemPort(const MemPort&) = delete;
  MemPort& operator=(const MemPort&) = delete;
  MemPort(MemPort&&) = delete;
  MemPort& operator=(MemPort&&) = delete;

  [[nodiscard]] PortStatus send(const Frame& frame) override {
    if (!is_valid_frame(frame)) {
      ++counters_.tx_invalid;
      return PortStatus::kInvalidFrame;
    }
    // Like SocketCAN without CAN_RAW_RECV_OWN_MSGS: everyone but the sender sees it.
    for (MemPort* const rx : bus_->ports) {
      if (rx != this) {
        rx->deliver(frame);
      }
    }
    ++counters_.tx_frames;
    return PortStatus::kOk;
  }

  [[nodiscard]] PortStatus receive(Frame& frame) override {
    // Frames queued before the last set_filters() passed the old set; they are filtered again
    // here, as SocketCAN's receive() does with frames the kernel queued under the old set. The
    // loop is bounded by the ring (at most kRingCapacity in-memory comparisons), so no
    // separate skip limit is needed to keep a call short.
    while (count_ != 0U) {
      const Frame& queued = ring_[head_];
      head_ = (head_ + 1U) % kRingCapacity;
      --count_;
      if (!filters_.accepts(queued.id)) {
        ++counters_.rx_filtered;
        continue;
      }
      frame = queued;
      ++counters_.rx_frames;
      return PortStatus::kOk;
    }
    return PortStatus::kWouldBlock;
  }

  [[nodiscard]] PortStatus set_filters(const Filter* filters, std::size_t n) override {
    return filters_.assign(filters, n);
  }

  [[nodiscard]] BusState bus_state() const override { return BusState::kErrorActive; }
  [[nodiscard]] const PortCounters& counters() const override { return counters_; }
  [[nodiscard]] const char* name() const override { return name_.c_str(); }

 private:
  // Filters run at delivery, as the kernel's do, so a filtered frame never takes ring space.
  void deliver(const Frame& frame) {
    if (!filters_.accepts(frame.id)) {
      ++counters_.rx_filtered;
      return;
    }
    if (count_ == kRingCapacity) {
      ++counters_.rx_overflow;
      return;
    }
    canonical_copy(frame, ring_[(head_ + count_) % kRingCapacity]);
    ++count_;
  }

  MemBus* bus_;
  std::string name_;
  std::unique_ptr<Frame[]> ring_;
  std::size_t head_{0U};
  std::size_t count_{0U};
  FilterSet filters_{};
  PortCounters counters_{};
};

}  // namespace

namespace detail {

std::size_t mem_bus_port_count(std::string_view name) {
  const std::lock_guard<std::mutex> lock(registry_mutex());
  const auto& buses = registry();
  const auto found = buses.find(name);
  return (found == buses.end()) ? 0U : found->second->ports.size();
}

}  // namespace detail

OpenResult open_mem_bus(std::string_view name) {
  OpenResult result;
  if (name.empty()) {
    result.error = "mem bus: empty bus name; use mem:<name>, e.g. mem:bus0";
    return result;
  }
  std::string port_name = "mem:";
  port_name.append(name);

  const std::lock_guard<std::mutex> lock(registry_mutex());
  auto& buses = registry();
  auto found = buses.find(name);
  if (found == buses.end()) {
    auto bus = std::make_unique<MemBus>();
    bus->name = std::string(name);
    bus->ports.reserve(kExpectedPorts);
    found = buses.emplace(bus->name, std::move(bus)).first;
  }
  MemBus* const bus = found->second.get();
  auto port = std::make_unique<MemPort>(bus, std::move(port_name));
  bus->ports.push_back(port.get());
  result.port = std::move(port);
  return result;
}

}  // namespace cdli::can
