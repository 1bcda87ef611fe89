// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one allocation counter of the host tests: link `cdli_test_alloc` and every global
// operator new (and, outside the sanitizers, every malloc) made while `g_counting` is set is
// counted in `g_allocs`. The tests that prove a cycle allocation-free count around it.
#include <atomic>

namespace cdli::testing {
extern std::atomic<long> g_allocs;
extern std::atomic<bool> g_counting;

// Counts the allocations made while it lives.
class CountAllocations {
 public:
  CountAllocations() : start_(g_allocs.load()) { g_counting = true; }
  ~CountAllocations() { g_counting = false; }
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  [[nodiscard]] long count() const { return g_allocs.load() - start_; }

 private:
  long start_;
};
}  // namespace cdli::testing
