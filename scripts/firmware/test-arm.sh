#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every ARM check, for `make test`: builds both ARM trees, then the reel image's flash/RAM
# budgets, the no-heap nm check on every image, the worst-case stack (<= 2 KB with a nested
# exception) and its painted cross-check, the FWTEST cases on Cortex-M4F under QEMU, and the
# instruction-count target of the fast tick. Non-zero on any failure.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
out=${1:-$root/build}
step() { printf '== %s\n' "$1"; }
t0=$SECONDS
step "arm: build (build/arm-stm32g474, build/arm-qemu-m4)"
"$here/build.sh" all "$out" >"$out/arm-build.log" 2>&1 || { tail -40 "$out/arm-build.log" >&2; exit 1; }
reel=$out/arm-stm32g474/cdli-reel-stm32g474.elf
step "arm: budgets"
"$here/check-budgets.sh" "$reel" 65536 16384
step "arm: no heap"
"$here/check-no-heap.sh" "$reel" "$out/arm-qemu-m4/fwtest-m4.elf" "$out/arm-qemu-m4/reel-bench-m4.elf"
step "arm: worst-case stack of the reel image"
python3 "$here/stack.py" "$reel" "$out/arm-stm32g474" --budget 2048
step "arm: benchmark on QEMU (instruction counts, painted stack)"
"$here/bench-m4.sh" "$out" --check
painted=$(awk '/^BENCH stack_high_water_bytes/ { print $3 }' "$out/arm-qemu-m4/bench-m4.txt")
step "arm: static stack bound of the benchmark image against its painted high-water mark"
python3 "$here/stack.py" "$out/arm-qemu-m4/reel-bench-m4.elf" "$out/arm-qemu-m4" --painted "$painted" | tail -2
step "arm: FWTEST cases on Cortex-M4F (qemu mps2-an386)"
"$here/test-m4.sh" "$out"
echo "== arm: all checks passed ($((SECONDS - t0)) s)"
