// SPDX-License-Identifier: Apache-2.0
// Replaces the global operator new/delete (and malloc outside the sanitizers, which own it) so
// that tests/support/alloc_counter.hpp can count every heap allocation, not only Eigen's.
#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

namespace cdli::testing {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};
}  // namespace cdli::testing

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (cdli::testing::g_counting.load(std::memory_order_relaxed)) ++cdli::testing::g_allocs;
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (cdli::testing::g_counting.load(std::memory_order_relaxed)) ++cdli::testing::g_allocs;
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return operator new(n, t);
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
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
#pragma GCC diagnostic pop

#if !defined(__SANITIZE_ADDRESS__)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* malloc(std::size_t n) {
  if (cdli::testing::g_counting.load(std::memory_order_relaxed)) ++cdli::testing::g_allocs;
  return __libc_malloc(n);
}
#endif
