#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `make demo`: the main job as far as it exists. Today: a 60 s walk in the lockstep SIL and its
# report, then the protocol and its bus load, then a
# live round trip of real protocol frames over the UDP CAN bus (loopback multicast, TTL 0):
# a capture is encoded by the codec, sent by one process, received and decoded by another.
set -euo pipefail
dir=${1:-build/release}
tool="$dir/host/cdli-can"
out="$dir/demo"
mkdir -p "$out"
bus=udp:239.255.0.1:47000

# The whole machine in lockstep (docs/sil.md): the plant, 16 firmware reels on the in-memory
# buses, the host controller, the VEM over the demo scene and the walker with the real gait.
gait="$(cd "$(dirname "$0")/.." && pwd)/../shared/data/gait/opensim_subject01_walk_grf.mot"
scene="$(cd "$(dirname "$0")/.." && pwd)/host/config/scenes/demo.yaml"
if [ -x "$dir/host/sil/cdli-sil" ] && [ -f "$gait" ]; then
  echo "== the lockstep SIL: a 60 s walk with the real gait over the demo scene (floor, slope, 3 stairs)"
  "$dir/host/sil/cdli-sil" --scene "$scene" --gait "$gait" --duration-s 60 --out "$out/sil-walk"
  echo "demo: the walk report is $out/sil-walk/index.html (summary.json beside it)"
  echo
fi

# The live system (docs/live.md): cdli-sim, 16 cdli-reel, cdli-vem and cdli-bridge as processes on
# the UDP buses and DDS, with the real gait, for a bounded time; its report and every log in one
# directory. (With the host controller of this commit the platforms do not stay ACTIVE: the
# report says how far it got.)
if [ -x "$dir/host/live/cdli-launch" ] && [ -f "$gait" ]; then
  echo "== the live system: 30 s of the real gait over the demo scene, as separate processes"
  "$dir/host/live/cdli-launch" --run-dir "$out/live" --duration-s 30 --status-every-s 5 \
    --scene "$scene" --gait "$gait" || echo "demo: the live run failed (logs in $out/live)"
  echo "demo: the live run's report is $out/live/summary.json (every process's log beside it)"
  echo
fi

echo "== the CAN FD message set (common/include/cdli/protocol/messages.def.hpp)"
"$tool" table

echo
echo "== worst-case bus load of the shipped schedule"
"$tool" busload --png "$out/busload.png" | tee "$out/busload.md"

echo
echo "== live: one bus cycle's frames over $bus"
epoch_bridge=0x5A17
epoch_reel=0x0C01
{
  "$tool" encode HostHeartbeat --node 0 --iface demo epoch=$epoch_bridge state=4 flags=1 seq=0
  for n in 0 1 2 3; do
    "$tool" encode NodeHeartbeat --node $n --iface demo fw_version=0x000100 config_hash=0xC0FFEE epoch=$epoch_reel state=4 uptime_s=12 seq=0
  done
  "$tool" encode TensionSetpoints --epoch $epoch_bridge --iface demo mode=1 reel_mask=15 cycle=1 \
    tension_N=120.5,180,95.25,240,0,0,0,0 seq=1
  for n in 0 1 2 3; do
    "$tool" encode ReelStatus --node $n --epoch $epoch_reel --iface demo tension_N=$((100 + 20 * n)).5 \
      length_m=1.$((2 + n))5 velocity_mps=0.01 state=4 faults=0 setpoint_seq=1 seq=1
  done
  "$tool" encode EStop --iface demo sender=1 reason=1 platform_mask=255 epoch=0x0D0D seq=0
} > "$out/cycle.log"

"$tool" dump "$bus" --decode > "$out/received.log" &
dump_pid=$!
trap 'kill $dump_pid 2>/dev/null || true' EXIT
sleep 0.5
"$tool" send "$bus" "$out/cycle.log"
sleep 0.5
kill "$dump_pid" 2>/dev/null || true
wait "$dump_pid" 2>/dev/null || true
trap - EXIT
sent=$(wc -l < "$out/cycle.log")
got=$(wc -l < "$out/received.log")
cat "$out/received.log"
echo
echo "demo: $got of $sent frames received and decoded by a second process"
[ "$got" -eq "$sent" ] || { echo "demo: frames were lost" >&2; exit 1; }

echo
echo "== the reels of one bus: 4 cdli-reel processes (firmware core, Linux board, built-in plant)"
echo "   a host configures, arms and homes them over CAN, streams a gait-like tension profile at"
echo "   1 kHz for 3 s, then goes silent: every reel must reach its safe state on its own"
reel_bus=udp:239.255.0.2:47001
pids=()
for n in 0 1 2 3; do
  rm -f "$out/reel-$n.nvm" "$out/reel-$n.nvm.reset"
  "$dir/boards/linux/cdli-reel" --node $n --bus $reel_bus --params "$out/reel-$n.nvm" --run-for-s 7 \
    2> "$out/reel-$n.log" &
  pids+=($!)
done
trap 'kill "${pids[@]}" 2>/dev/null || true' EXIT
sleep 0.3
rc=0
"$dir/host/cdli-reel-demo" --bus $reel_bus --nodes 0,1,2,3 --seconds 3 --png "$out/reel-tracking.png" \
  | tee "$out/reel-tracking.txt" || rc=$?
wait "${pids[@]}" || true
trap - EXIT
[ "$rc" -eq 0 ] || { echo "demo: the reels did not track or did not reach their safe state" >&2; exit 1; }

echo
echo "demo: outputs in $out/ (cycle.log: candump capture, received.log: decoded, busload.png/.md,"
echo "      reel-tracking.png/.txt: the four reels, reel-N.log: each reel's own log)"
