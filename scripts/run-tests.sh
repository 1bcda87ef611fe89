#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every test of `make test`, in order; the build trees exist already (make build asan).
#   0. lint (clang-format check, clang-tidy)
#   1. unit, property and integration tests (release build)
#   2. the same tests under AddressSanitizer + UndefinedBehaviorSanitizer
#   3. a bounded libFuzzer run of the frame decoder (clang)
#   4. the SocketCAN backend for real, in a qemu VM with Debian's kernel, vcan and slcan, for
#      the release and the ASan build
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
JOBS=${JOBS:-$(nproc)}
FUZZ_TEST_SECONDS=${FUZZ_TEST_SECONDS:-30}
GEN=$(command -v ninja >/dev/null 2>&1 && echo Ninja || echo "Unix Makefiles")
start=$(date +%s)
step() { printf '\n== %s (%ss)\n' "$1" "$(( $(date +%s) - start ))"; }

step "lint: clang-format and clang-tidy"
./scripts/lint.sh "$BUILD/release"

step "unit and integration tests (release)"
ctest --test-dir "$BUILD/release" --output-on-failure -j "$JOBS"

step "the same under ASan + UBSan"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$BUILD/asan" --output-on-failure -j "$JOBS"

step "fuzzing the frame decoder for ${FUZZ_TEST_SECONDS}s"
CC=clang CXX=clang++ cmake -S . -B "$BUILD/fuzz" -G "$GEN" -DCDLI_FUZZ=ON -DCDLI_BENCH=OFF >/dev/null
cmake --build "$BUILD/fuzz" -j "$JOBS" --target fuzz_frame_decoder >/dev/null
./scripts/fuzz.sh "$BUILD/fuzz" "$FUZZ_TEST_SECONDS"

step "SocketCAN in a VM (release and ASan + UBSan builds, one boot)"
./scripts/vm/socketcan-vm.sh "$BUILD/release" "$BUILD/asan"

step "the firmware on its target: ARM builds, budgets, no-heap link, stack, Cortex-M4 tests in QEMU"
./scripts/firmware/test-arm.sh "$BUILD"

step "all tests passed"
