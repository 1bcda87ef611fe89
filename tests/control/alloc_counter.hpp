// SPDX-License-Identifier: Apache-2.0
#pragma once
// Counts every heap allocation (global operator new and malloc) while `g_counting` is set.
// Include from exactly one translation unit of a test program.
#include <atomic>
#include <cstdlib>
#include <new>

namespace cdli::control::testing {
inline std::atomic<long> g_allocs{0};
inline std::atomic<bool> g_counting{false};
}  // namespace cdli::control::testing

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (cdli::control::testing::g_counting.load(std::memory_order_relaxed)) ++cdli::control::testing::g_allocs;
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
#pragma GCC diagnostic pop

#if !defined(__SANITIZE_ADDRESS__)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* malloc(std::size_t n) {
  if (cdli::control::testing::g_counting.load(std::memory_order_relaxed)) ++cdli::control::testing::g_allocs;
  return __libc_malloc(n);
}
#endif
