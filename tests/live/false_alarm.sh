#!/bin/bash
# SPDX-License-Identifier: Apache-2.0
# The live system's false-alarm rate (issue 8 section 7): runs the live system without any fault
# for MINUTES, in back-to-back cdli-launch runs of RUN_S seconds (a run's first stop ends its
# ACTIVE time, so every later event of that run is a consequence, not a new alarm), and reports
# the stops per hour of ACTIVE time, and beside them the reel silences that ended within the
# ride-through (detected, redistributed and re-admitted without a stop: control::SafetyConfig).
#   tests/live/false_alarm.sh BUILD_DIR MINUTES [RUN_S] [-- cdli-launch options]
# Default launch options: --no-sim --no-vem (the reels' built-in plants, no contacts: the
# configuration in which the platforms stay ACTIVE with the controller of this commit).
set -u
build=${1:?build dir}
minutes=${2:?minutes}
run_s=${3:-60}
shift 3 2>/dev/null || shift $#
[ "${1:-}" = "--" ] && shift
opts=("$@")
[ ${#opts[@]} -eq 0 ] && opts=(--no-sim --no-vem)
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$(cd "$(dirname "$0")/../.." && pwd)/scripts/cyclonedds-loopback.xml}
launch="$build/host/live/cdli-launch"
end=$(( $(date +%s) + minutes * 60 ))
runs=0; alarms=0; active_total=0; readmitted_total=0
out=$(mktemp -d /tmp/cdli-false-alarm.XXXXXX)
while [ "$(date +%s)" -lt "$end" ]; do
  left=$(( end - $(date +%s) )); d=$run_s; [ "$left" -lt "$d" ] && d=$left; [ "$d" -lt 5 ] && break
  runs=$((runs + 1))
  "$launch" --run-dir "$out/run$runs" --duration-s "$d" --status-every-s 0 "${opts[@]}" > "$out/run$runs.out" 2>&1
  line=$(grep "bridge ACTIVE" "$out/run$runs.out" | tail -1)
  act=$(echo "$line" | sed -n 's/.*bridge ACTIVE \([0-9.]*\) s.*/\1/p'); act=${act:-0}
  ev=$(echo "$line" | sed -n 's/.*, \([0-9]*\) hazard events.*/\1/p'); ev=${ev:-0}
  re=$(echo "$line" | sed -n 's/.*, \([0-9]*\) silent reels re-admitted.*/\1/p'); re=${re:-0}
  first=$(grep -m1 "hazards 0x" "$out/run$runs.out" | sed 's/^cdli-launch: //')
  stopped=0
  grep -qE "^cdli-bridge: (SAFE_STOP|ESTOP)$" "$out/run$runs/bridge.log" 2>/dev/null && stopped=1
  alarms=$((alarms + stopped))
  readmitted_total=$((readmitted_total + re))
  active_total=$(echo "$active_total + $act" | bc -l)
  echo "run $runs: ${d} s, ACTIVE ${act} s, stopped ${stopped}, hazard events ${ev}, re-admitted ${re}${first:+, first: $first}"
done
rate=$(echo "if ($active_total > 0) $alarms * 3600 / $active_total else 0" | bc -l)
rate_re=$(echo "if ($active_total > 0) $readmitted_total * 3600 / $active_total else 0" | bc -l)
printf 'false alarms (stops): %d in %d runs, %.1f s ACTIVE in total: %.1f per hour of ACTIVE; silences re-admitted without a stop: %d, %.1f per hour (logs in %s)\n' \
  "$alarms" "$runs" "$active_total" "$rate" "$readmitted_total" "$rate_re" "$out"
