#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The firmware core's FWTEST cases on Cortex-M4F under QEMU: test-m4.sh [build-root]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-$here/../../build}
elf=$out/arm-qemu-m4/fwtest-m4.elf
log=$out/arm-qemu-m4/fwtest-m4.log
start=$(date +%s.%N)
set +e
"$here/qemu-run.sh" "$elf" 2>&1 | tr -d '\r' >"$log"
rc=${PIPESTATUS[0]}
set -e
took=$(echo "$(date +%s.%N) - $start" | bc)
grep -E '^\[ (RUN|      OK|  FAILED) |failure:|^\[==|^\[ stack' "$log" | grep -vE '^\[ RUN' || true
printf 'qemu-m4: fwtest exit status %d, %.2f s wall (log %s)\n' "$rc" "$took" "$log"
exit $rc
