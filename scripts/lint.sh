#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# clang-format check of every C++ file, then clang-tidy over the build's compile_commands.json.
set -euo pipefail
dir=${1:-build/release}
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h')
echo "lint: clang-format on ${#files[@]} files"
clang-format --dry-run -Werror "${files[@]}"
mapfile -t srcs < <(git ls-files 'common/*.cpp' 'boards/linux/*.cpp' 'host/*.cpp' 'firmware/*.cpp')
echo "lint: clang-tidy on ${#srcs[@]} sources"
log="$dir/clang-tidy.log"
rc=0
run-clang-tidy -quiet -p "$dir" -j "$(nproc)" "${srcs[@]}" >"$log" 2>&1 || rc=$?
grep -E "(warning|error):" "$log" | sort -u | head -60 || true
if [ "$rc" -ne 0 ]; then
  echo "lint: clang-tidy found problems (full log: $log)" >&2
  exit "$rc"
fi
echo "lint: clean"
