// SPDX-License-Identifier: Apache-2.0
#pragma once
// Bounded single-producer single-consumer queue: the hand-over between the 1 kHz thread and the
// DDS thread, in both directions. Wait-free on both sides, no allocation after construction (the
// storage is inline), and a full queue is a counted drop, never a wait: the real-time side must
// not depend on how fast the soft side drains.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace cdli::rt {

template <typename T, std::size_t N>
class SpscQueue {
  static_assert(N >= 2U && (N & (N - 1U)) == 0U, "capacity must be a power of two");

 public:
  // Producer side. False (and counted) when full.
  bool push(const T& v) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= N) {
      drops_.fetch_add(1U, std::memory_order_relaxed);
      return false;
    }
    buf_[head & (N - 1U)] = v;
    head_.store(head + 1U, std::memory_order_release);
    return true;
  }
  // Consumer side. False when empty.
  bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = buf_[tail & (N - 1U)];
    tail_.store(tail + 1U, std::memory_order_release);
    return true;
  }
  [[nodiscard]] std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] std::uint64_t drops() const noexcept { return drops_.load(std::memory_order_relaxed); }
  static constexpr std::size_t capacity() noexcept { return N; }

 private:
  // Producer and consumer indices on separate cache lines (no false sharing between the threads).
  alignas(64) std::atomic<std::size_t> head_{0U};
  alignas(64) std::atomic<std::size_t> tail_{0U};
  alignas(64) std::atomic<std::uint64_t> drops_{0U};
  std::array<T, N> buf_{};
};

}  // namespace cdli::rt
