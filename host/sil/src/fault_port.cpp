// SPDX-License-Identifier: Apache-2.0
#include "cdli/sil/fault_port.hpp"

#include <utility>

namespace cdli::sil {

FaultCanPort::FaultCanPort(std::unique_ptr<can::CanPort> inner, SimClock& clock, std::uint64_t seed)
    : inner_(std::move(inner)),
      clock_(clock),
      rng_((seed * 0x9E3779B97F4A7C15ULL) | 1U),
      line_(std::make_unique<std::array<Delayed, kDelayCapacity>>()) {}

double FaultCanPort::uniform() {
  rng_ ^= rng_ >> 12U;
  rng_ ^= rng_ << 25U;
  rng_ ^= rng_ >> 27U;
  return static_cast<double>((rng_ * 2685821657736338717ULL) >> 11U) * (1.0 / 9007199254740992.0);
}

bool FaultCanPort::mangle(can::Frame& f) {
  if ((faults_.drop_probability > 0.0) && (uniform() < faults_.drop_probability)) {
    ++fc_.dropped;
    return false;
  }
  if ((faults_.corrupt_probability > 0.0) && (f.len > 0U) && (uniform() < faults_.corrupt_probability)) {
    // One bit anywhere in the payload, as a noise burst the controller's own CRC missed.
    const auto bit = static_cast<std::uint32_t>(uniform() * 8.0 * static_cast<double>(f.len));
    const auto byte = static_cast<std::size_t>(bit / 8U);
    f.data[byte] = static_cast<std::uint8_t>(f.data[byte] ^ static_cast<std::uint8_t>(1U << (bit % 8U)));
    ++fc_.corrupted;
  }
  return true;
}

can::PortStatus FaultCanPort::send(const can::Frame& frame) {
  if (faults_.tx_dead) {
    ++fc_.tx_dead;
    return can::PortStatus::kOk;  // the node believes it sent it; the transceiver is dead
  }
  if (!faults_.any()) {
    return inner_->send(frame);
  }
  can::Frame f = frame;
  if (!mangle(f)) {
    return can::PortStatus::kOk;
  }
  if (faults_.delay_us > 0U) {
    if (count_ == kDelayCapacity) {
      ++fc_.delay_overflow;
      return can::PortStatus::kOk;
    }
    (*line_)[(head_ + count_) % kDelayCapacity] = Delayed{clock_.now_us() + faults_.delay_us, f};
    ++count_;
    ++fc_.delayed;
    return can::PortStatus::kOk;
  }
  return inner_->send(f);
}

void FaultCanPort::pump() {
  const std::uint32_t now = clock_.now_us();
  while (count_ > 0U) {
    const Delayed& d = (*line_)[head_];
    if (static_cast<std::int32_t>(now - d.due_us) < 0) {
      break;
    }
    (void)inner_->send(d.frame);
    head_ = (head_ + 1U) % kDelayCapacity;
    --count_;
  }
}

can::PortStatus FaultCanPort::receive(can::Frame& frame) {
  // Bounded: at most one ring's worth of dropped frames per call, like a real port's skip limit.
  for (std::size_t i = 0U; i < 1024U; ++i) {
    const can::PortStatus st = inner_->receive(frame);
    if (st != can::PortStatus::kOk) {
      return st;
    }
    if ((faults_.drop_probability <= 0.0) && (faults_.corrupt_probability <= 0.0)) {
      return st;
    }
    if (mangle(frame)) {
      return st;
    }
  }
  return can::PortStatus::kWouldBlock;
}

}  // namespace cdli::sil
