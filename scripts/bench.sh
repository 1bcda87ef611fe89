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
echo "bench: JSON results in $out/"
