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
# The machine's timing floor for the bridge (issue 8 section 8): the bridge's own periodic loop
# with no work, under SCHED_OTHER and SCHED_FIFO, and cyclictest from rt-tests, in this run.
if [ -x "$dir/host/rt/cdli-rt-probe" ]; then
  echo "== timing floor: bare 1 kHz loop (cdli-rt-probe) and cyclictest, 10 s each"
  "$dir/host/rt/cdli-rt-probe" --seconds 10 | tee "$out/rt-floor.txt"
  "$dir/host/rt/cdli-rt-probe" --seconds 10 --fifo 80 | tee -a "$out/rt-floor.txt"
  if command -v cyclictest >/dev/null 2>&1; then
    # Its histogram (1 us bins to 2 ms, the rest overflows) gives the wake-ups later than 50 us,
    # 5 % of the period: the nearest figure to the 5 % rule (a late wake-up stretches one period).
    cyclictest --mlockall --priority=80 --interval=1000 --distance=0 --loops=10000 --quiet --histogram=2000 \
      2>/dev/null | awk '/^[0-9]/ { n += $2; if ($1 + 0 > 50) late += $2 }
        /^# Histogram Overflows:/ { ovf = $4 + 0 } /^# Max Latencies:/ { mx = $4 + 0 } /^# Avg Latencies:/ { avg = $4 + 0 }
        END { if (n + ovf > 0) printf "cyclictest -p80 -i1000, %d loops: avg %d us, max %d us, wake-ups later than 50 us (5 %% of the period) %.3f %%\n", n + ovf, avg, mx, 100 * (late + ovf) / (n + ovf); else print "cyclictest failed (no RT privileges?)" }' \
      | tee -a "$out/rt-floor.txt" || echo "cyclictest failed (no RT privileges?)"
  fi
fi
# The live figures (issue 8 section 8): the bridge with 16 cdli-reel on the UDP bus for 60 s:
# compute time, jitter, deadline misses by the 5 % rule, the CAN round trip, the contact-set age.
if [ -x "$dir/host/live/cdli-live-bench" ]; then
  export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$(cd "$(dirname "$0")/.." && pwd)/scripts/cyclonedds-loopback.xml}
  echo "== live system: the bridge with 16 cdli-reel on the UDP bus, 60 s (cdli-live-bench)"
  "$dir/host/live/cdli-live-bench" --seconds "${CDLI_LIVE_BENCH_S:-60}" --json "$out/live-bench.json" \
    | tee "$out/live-bench.txt" || echo "cdli-live-bench failed (see its message above)"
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
# The live timing figures of issue 8 section 8 in one report, the floor of the same run beside them.
if [ -f "$out/live-bench.txt" ]; then
  echo "== live timing report (issue 8 section 8; floor and live figures from this run)"
  cat "$out/rt-floor.txt" "$out/live-bench.txt" 2>/dev/null
  grep -h -E "^(contact|ddsperf|.* size 376 )" "$out/dds-latency.txt" 2>/dev/null || true
fi | tee "$out/live-report.txt"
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
