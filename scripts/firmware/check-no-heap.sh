#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# No heap and no exceptions in an image: check-no-heap.sh <elf>...
# The link already failed if anything referenced an allocator (every entry point is wrapped with
# -Wl,--wrap and no __wrap_ symbol exists); this checks the result independently with nm.
set -euo pipefail
rc=0
for elf in "$@"; do
  syms=$(arm-none-eabi-nm "$elf" | awk '{print $NF}')
  bad=$(grep -E '^(malloc|calloc|realloc|free|_malloc_r|_calloc_r|_realloc_r|_free_r|_sbrk|_sbrk_r|_Znw.*|_Zna.*|__cxa_throw|__cxa_allocate_exception|__cxa_begin_catch|__gxx_personality_v0|_Unwind_.*)$' <<<"$syms" || true)
  wraps=$(grep -E '^__wrap_' <<<"$syms" || true)
  if [ -n "$bad" ] || [ -n "$wraps" ]; then
    echo "no-heap: $(basename "$elf"): FAILED:" $bad $wraps >&2
    rc=1
  else
    echo "no-heap: $(basename "$elf"): no malloc/_Znw*/_Zna*/__cxa_throw/__cxa_allocate_exception/_sbrk, no __wrap_ definitions"
  fi
  # A virtual destructor's deleting variant references operator delete: where linked, it must be
  # the trapping definition of boards/stm32g474/runtime.cpp, never libstdc++'s (which frees).
  if arm-none-eabi-nm -C "$elf" | grep -q ' operator delete(void\*'; then
    if ! arm-none-eabi-nm -C -l "$elf" 2>/dev/null | grep ' operator delete(void\*' | grep -q 'runtime.cpp'; then
      echo "no-heap: $(basename "$elf"): operator delete is not the trapping one" >&2
      rc=1
    fi
  fi
done
exit $rc
