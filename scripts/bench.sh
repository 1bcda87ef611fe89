#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs every Google Benchmark program of a build: bench.sh <build-dir>. Results in <build-dir>/bench/.
set -euo pipefail
dir=$1
out="$dir/bench"
mkdir -p "$out"
found=0
while IFS= read -r b; do
  found=1
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$out/$name.json" --benchmark_out_format=json --benchmark_min_time=0.2
done < <(find "$dir/tests/bench" -maxdepth 1 -type f -name 'bench_*' -perm -u+x | sort)
[ "$found" -eq 1 ] || { echo "bench: no benchmark programs in $dir/tests/bench" >&2; exit 1; }
# The machine's timing floor for the bridge (issue: the live system): the bridge's own periodic
# loop with no work, under SCHED_OTHER and SCHED_FIFO, and cyclictest from rt-tests, in one run.
if [ -x "$dir/host/rt/cdli-rt-probe" ]; then
  echo "== timing floor: bare 1 kHz loop (cdli-rt-probe) and cyclictest, 10 s each"
  "$dir/host/rt/cdli-rt-probe" --seconds 10 | tee "$out/rt-floor.txt"
  "$dir/host/rt/cdli-rt-probe" --seconds 10 --fifo 80 | tee -a "$out/rt-floor.txt"
  if command -v cyclictest >/dev/null 2>&1; then
    cyclictest --mlockall --priority=80 --interval=1000 --distance=0 --loops=10000 --quiet \
      | tee -a "$out/rt-floor.txt" || echo "cyclictest failed (no RT privileges?)"
  fi
fi
# Contact-set latency over DDS (issue: the live system): the VEM's type, size and QoS through the
# real publisher, one way (a shared CLOCK_MONOTONIC), and ddsperf's ping/pong (half its round
# trip) at the same rate and size in the same run, both on the repo's loopback config.
if [ -x "$dir/host/cdli-dds-latency" ]; then
  export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$(cd "$(dirname "$0")/.." && pwd)/scripts/cyclonedds-loopback.xml}
  echo "== DDS contact-set latency (10 s at 200 Hz) and ddsperf ping/pong (376 B, 200 Hz, 10 s)"
  "$dir/host/cdli-dds-latency" --seconds 10 --rate-hz 200 --domain 202 | tee "$out/dds-latency.txt"
  if command -v ddsperf >/dev/null 2>&1; then
    timeout 20 ddsperf -i 203 -D 12 pong waitset >/dev/null 2>&1 &
    pong=$!
    timeout 20 ddsperf -i 203 -D 10 -Qminmatch:1 -Qinitwait:5 ping 200Hz size 376 waitset 2>&1 \
      | grep " size 376 " | tee -a "$out/dds-latency.txt" || echo "ddsperf ping failed"
    wait "$pong" 2>/dev/null || true
  else
    echo "bench: no ddsperf (cyclonedds-tools): the DDS comparison is skipped"
  fi
fi
echo "bench: JSON results in $out/"
# The reel firmware on Cortex-M4F: instructions per tension-control step and per fast tick
# (QEMU -icount, deterministic). Skipped, not failed, where the ARM toolchain is missing.
root=$(cd "$(dirname "$0")/.." && pwd)
if command -v arm-none-eabi-g++ >/dev/null 2>&1 && command -v qemu-system-arm >/dev/null 2>&1; then
  echo "== firmware instruction counts (Cortex-M4F, qemu mps2-an386 -icount)"
  "$root/scripts/firmware/build.sh" qemu-m4 "$root/build" >"$out/arm-build.log" 2>&1 || { tail -20 "$out/arm-build.log" >&2; exit 1; }
  "$root/scripts/firmware/bench-m4.sh" "$root/build" | tee "$out/firmware-insns.txt"
else
  echo "bench: no arm-none-eabi-g++/qemu-system-arm: firmware instruction counts skipped"
fi
