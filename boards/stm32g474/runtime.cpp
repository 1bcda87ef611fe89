// SPDX-License-Identifier: Apache-2.0
// The C++ ABI pieces a heap-free, exception-free image still references, defined so that nothing
// from libstdc++'s allocating or throwing parts is linked. Shared with boards/qemu-m4.
#include <cstddef>
#include <cstdint>
#include <new>

#include "runtime.hpp"

namespace {
constexpr std::uint32_t kFatalDelete = 0xDE1E7EU;
constexpr std::uint32_t kFatalPureVirtual = 0x9F0EU;
}  // namespace

// A class with a virtual destructor (CanPort) has a deleting destructor that references
// operator delete. Nothing is ever deleted (every object is static), so reaching one is a bug:
// trap rather than wrap, which would leave an undefined symbol that the linker must resolve.
void operator delete(void* /*p*/) noexcept {
  cdli_board_fatal(kFatalDelete);
}
void operator delete(void* /*p*/, std::size_t /*n*/) noexcept {
  cdli_board_fatal(kFatalDelete);
}
void operator delete[](void* /*p*/) noexcept {
  cdli_board_fatal(kFatalDelete);
}
void operator delete[](void* /*p*/, std::size_t /*n*/) noexcept {
  cdli_board_fatal(kFatalDelete);
}

extern "C" {
// A pure virtual called during construction or destruction: libsupc++'s version prints and calls
// std::terminate, which drags in the exception runtime.
void __cxa_pure_virtual() {  // NOLINT(bugprone-reserved-identifier)
  cdli_board_fatal(kFatalPureVirtual);
}

// Static objects with non-trivial destructors register them here. main() never returns, so they
// would never run: record nothing (newlib's version could allocate past 32 entries).
int __cxa_atexit(void (* /*fn*/)(void*), void* /*arg*/, void* /*dso*/) {  // NOLINT(bugprone-reserved-identifier)
  return 0;
}
void* __dso_handle = nullptr;  // NOLINT(bugprone-reserved-identifier)

// libm's expf/logf wrappers set errno on a range error through __errno(); newlib's version
// reaches it through _impure_ptr, which links a 1 KB struct _reent (stdio buffers and all) into
// .data. Nothing here reads errno: one word is enough.
int* __errno() {  // NOLINT(bugprone-reserved-identifier)
  static int e = 0;
  return &e;
}
}
