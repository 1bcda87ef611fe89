#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Instruction counts of the reel firmware on Cortex-M4F (QEMU -icount, deterministic):
#   bench-m4.sh [build-root] [--check]
# prints a table and writes build/arm-qemu-m4/bench-m4.txt; --check fails when the fast tick
# (control task with the CAN poll, no frame) exceeds 1500 instructions.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-$here/../../build}
check=${2:-}
elf=$out/arm-qemu-m4/reel-bench-m4.elf
raw=$out/arm-qemu-m4/bench-m4.txt
"$here/qemu-run.sh" "$elf" -icount shift=6 2>&1 | tr -d '\r' >"$raw"
grep -q '^BENCH pass_any_insns' "$raw" || { cat "$raw" >&2; echo "bench-m4: no results" >&2; exit 1; }
awk '
  /^BENCH .* mean / { printf "  %-28s mean %8.0f  min %8.0f  max %8.0f  (n %d)\n", $2, $4, $6, $8, $10 }
  /^BENCH stack_high_water_bytes/ { printf "  %-28s %d bytes\n", "painted stack high-water", $3 }
' "$raw"
tick=$(awk '/^BENCH tick_insns/ { printf "%d", $8 }' "$raw")  # the max
if [ "$check" = "--check" ] && [ "$tick" -gt 1500 ]; then
  echo "bench-m4: fast tick max $tick instructions > 1500" >&2
  exit 1
fi
echo "bench-m4: fast tick max $tick instructions (target <= 1500)"
