// SPDX-License-Identifier: Apache-2.0
#include "reel/alloc_guard.hpp"

#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// The linker's --wrap mandates these reserved names.
// NOLINTBEGIN(bugprone-reserved-identifier)
extern "C" {
void* __real_malloc(std::size_t n);
void* __real_calloc(std::size_t n, std::size_t m);
void* __real_realloc(void* p, std::size_t n);
void __real_free(void* p);
void* __wrap_malloc(std::size_t n);
void* __wrap_calloc(std::size_t n, std::size_t m);
void* __wrap_realloc(void* p, std::size_t n);
void __wrap_free(void* p);
}

namespace cdli::board::alloc_guard {
namespace {
std::atomic<bool> g_armed{false};
std::atomic<bool> g_abort{false};
std::atomic<std::uint64_t> g_count{0U};

void on_alloc() {
  if (!g_armed.load(std::memory_order_relaxed)) {
    return;
  }
  g_count.fetch_add(1U, std::memory_order_relaxed);
  if (g_abort.load(std::memory_order_relaxed)) {
    static const char kMsg[] = "cdli-reel: heap allocation after init: aborting (the core must not allocate)\n";
    const ssize_t w = ::write(2, kMsg, sizeof(kMsg) - 1U);
    (void)w;
    std::abort();
  }
}
}  // namespace

void arm(Mode mode) {
  g_abort.store(mode == Mode::kAbort);
  g_count.store(0U);
  g_armed.store(true);
}
void disarm() {
  g_armed.store(false);
}
std::uint64_t allocations_after_arm() {
  return g_count.load();
}

}  // namespace cdli::board::alloc_guard

using cdli::board::alloc_guard::on_alloc;

extern "C" {
void* __wrap_malloc(std::size_t n) {
  on_alloc();
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t n, std::size_t m) {
  on_alloc();
  return __real_calloc(n, m);
}
void* __wrap_realloc(void* p, std::size_t n) {
  on_alloc();
  return __real_realloc(p, n);
}
void __wrap_free(void* p) {
  __real_free(p);
}
}
// NOLINTEND(bugprone-reserved-identifier)

namespace {
void* checked_new(std::size_t n) {
  on_alloc();
  void* p = __real_malloc((n == 0U) ? 1U : n);
  if (p == nullptr) {
    std::abort();  // out of memory at init: there is nothing sensible to unwind to
  }
  return p;
}
void* checked_new_aligned(std::size_t n, std::align_val_t a) {
  on_alloc();
  void* p = nullptr;
  if (::posix_memalign(&p, static_cast<std::size_t>(a), (n == 0U) ? 1U : n) != 0) {
    std::abort();
  }
  return p;
}
}  // namespace

void* operator new(std::size_t n) {
  return checked_new(n);
}
void* operator new[](std::size_t n) {
  return checked_new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return checked_new(n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return checked_new(n);
}
void* operator new(std::size_t n, std::align_val_t a) {
  return checked_new_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return checked_new_aligned(n, a);
}
void operator delete(void* p) noexcept {
  __real_free(p);
}
void operator delete[](void* p) noexcept {
  __real_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  __real_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  __real_free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
