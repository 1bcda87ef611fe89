#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# clang-format check of every C++ file, then clang-tidy over the build's compile_commands.json.
set -euo pipefail
dir=${1:-build/release}
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h')
echo "lint: clang-format on ${#files[@]} files"
clang-format --dry-run -Werror "${files[@]}"
# The path-sensitive static analyzer (clang-analyzer-*) runs on the code that goes on the reel
# boards and on its Linux board; the host gets every other check (lint took 4-12 min with the
# analyzer over the whole tree, about 4 min so), and the host's real-time rules are proven by
# its tests.
mapfile -t fw < <(git ls-files 'common/*.cpp' 'boards/linux/*.cpp' 'firmware/*.cpp')
mapfile -t hostsrc < <(git ls-files 'host/*.cpp')
echo "lint: clang-tidy on ${#fw[@]} firmware-side sources (with the analyzer), ${#hostsrc[@]} host sources"
log="$dir/clang-tidy.log"
rc=0
{
  run-clang-tidy -quiet -p "$dir" -j "$(nproc)" "${fw[@]}" || rc=$?
  run-clang-tidy -quiet -p "$dir" -j "$(nproc)" -checks='-clang-analyzer-*' "${hostsrc[@]}" || rc=$?
} >"$log" 2>&1
grep -E "(warning|error):" "$log" | sort -u | head -60 || true
if [ "$rc" -ne 0 ]; then
  echo "lint: clang-tidy found problems (full log: $log)" >&2
  exit "$rc"
fi
echo "lint: clean"
