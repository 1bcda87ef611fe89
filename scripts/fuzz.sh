#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs the libFuzzer frame-decoder target for a bounded time: fuzz.sh <fuzz-build-dir> <seconds>
set -euo pipefail
dir=$1
secs=${2:-60}
corpus="$dir/corpus/frame_decoder"
mkdir -p "$corpus"
echo "fuzz: frame decoder for ${secs}s (corpus $corpus)"
log="$dir/fuzz_frame_decoder.log"
rc=0
(cd "$dir" && ./tests/fuzz/fuzz_frame_decoder -max_total_time="$secs" -print_final_stats=1 -rss_limit_mb=2048 \
  "corpus/frame_decoder") >"$log" 2>&1 || rc=$?
grep -E "DONE|^Done|stat::number_of_executed_units|SUMMARY|ERROR" "$log" || true
if [ "$rc" -ne 0 ]; then
  tail -40 "$log" >&2
  echo "fuzz: FAILED (exit $rc); the crashing input is in $dir (crash-*), the log in $log" >&2
  exit "$rc"
fi
echo "fuzz: no crash"
