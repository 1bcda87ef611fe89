#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Configures and builds the ARM trees, each separate from the host tree:
#   build.sh [stm32g474|qemu-m4|all] [build-root]   (default: all, build)
# -> build/arm-stm32g474/cdli-reel-stm32g474.{elf,bin,hex,map,size.txt}
#    build/arm-qemu-m4/{fwtest-m4,reel-bench-m4}.elf
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
which=${1:-all}
out=${2:-$root/build}
gen=$(command -v ninja >/dev/null 2>&1 && echo Ninja || echo "Unix Makefiles")
build_one() {
  local board=$1 dir=$out/arm-$1
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake -S "$root/boards/$board" -B "$dir" -G "$gen" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_TOOLCHAIN_FILE="$root/cmake/arm-none-eabi.cmake" >/dev/null
  fi
  cmake --build "$dir" -j "$(nproc)"
}
case $which in
  stm32g474 | qemu-m4) build_one "$which" ;;
  all) build_one stm32g474 && build_one qemu-m4 ;;
  *) echo "build.sh: unknown board '$which' (stm32g474, qemu-m4, all)" >&2; exit 2 ;;
esac
