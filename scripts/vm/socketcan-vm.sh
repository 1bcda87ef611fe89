#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs the SocketCAN backend tests inside a throwaway VM, because the host kernel has no CAN
# at all (no AF_CAN, no vcan). The VM is Debian's own kernel under QEMU/TCG with a tiny
# initramfs: busybox, the test binaries with their shared libraries, can-utils and the CAN
# modules. Several binaries (e.g. the release and the ASan build) run one after the other in
# the same VM, so the boot is paid once.
#
#   scripts/vm/socketcan-vm.sh <build-dir>...     runs <build-dir>/tests/can/test_socketcan, and
#                                                 <build-dir>/tests/live/test_live_vcan where it
#                                                 exists (release builds: the live system on vcan)
#   scripts/vm/socketcan-vm.sh <path/to/test_socketcan>...
#
# Environment:
#   CDLI_VM_TEST_BIN   one test binary (overrides the arguments' lookup; then one argument)
#   CDLI_VM_WORKDIR    where the initramfs and console.log go (default <first build-dir>/vm, or
#                      <first binary's dir>/vm when given a binary)
#   CDLI_VM_TIMEOUT    seconds before the VM is killed (default 600; a run with the live test takes ~2 min)
#   CDLI_VM_TEST_ARGS  extra arguments for every test binary (e.g. --gtest_filter=SocketCan.*)
#   CDLI_VM_KERNEL     a /boot/vmlinuz-<ver> to use instead of the newest one with CAN modules
#   CDLI_VM_SMP        guest CPUs (default 1)
#   CDLI_VM_ICOUNT     qemu -icount option (default shift=0,sleep=on: the guest clock counts
#                      executed instructions, 1 ns each, so the guest runs as a 1 GIPS machine
#                      whatever the host's load, only slower than the wall clock; "off": the
#                      guest clock is the wall clock, on which TCG holds ~130 Hz for the live
#                      test, see docs/live.md)
#   CDLI_VM_NO_LIVE    1: leave out the live test (test_live_vcan) even where it is built
#   CDLI_VM_LIVE_MIN_HZ  the slowest status rate per reel the live test accepts in the VM
#                      (default 600 under -icount, where 736-971 Hz were measured; docs/live.md,
#                      "In the SocketCAN VM")
#
# Exit status: the first failing binary's; 124 when the VM timed out; 1 when a result marker
# is missing. In the VM: vcan0 (up, mtu 72), vcan1 (up, mtu 16, classic only), vcan2 (down),
# the slcan module (the tests make a pty-backed slcan interface) and /dev/pts; for the live test
# vcan3, vcan4, vcan5 (up, mtu 72), /dev/shm (the HIL slots), lo up (Cyclone DDS on loopback).
# Sanitizer builds run with ASAN_OPTIONS/UBSAN_OPTIONS as scripts/run-tests.sh uses them on the host.
# Missing qemu-system-x86, linux-image-amd64, busybox-static or can-utils are apt-get
# installed (sudo when not root). Typical run under TCG -icount: ~13 s to boot, then the tests.
set -euo pipefail

readonly MARKER_BOOTED="CDLI-VM-BOOTED"
readonly MARKER_RESULT="CDLI-VM-RESULT"
readonly MARKER_RUN="CDLI-VM-RUN"
readonly CAN_MODULES=(can can-raw can-dev vcan slcan)  # insmod order: dependencies first

die() { echo "socketcan-vm: $*" >&2; exit 1; }
log() { echo "socketcan-vm: $*" >&2; }

usage() { sed -n '3,38p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

# ---------------------------------------------------------------- arguments
[[ $# -ge 1 ]] || usage
# find_test_bin ARG: the test binary ARG names (a binary, or a build dir that contains one).
find_test_bin() {
  if [[ -f "$1" && -x "$1" ]]; then
    echo "$1"
  elif [[ -x "$1/tests/can/test_socketcan" ]]; then
    echo "$1/tests/can/test_socketcan"
  elif [[ -x "$1/test_socketcan" ]]; then
    echo "$1/test_socketcan"
  else
    die "no test binary: expected $1/tests/can/test_socketcan (build it first) or set CDLI_VM_TEST_BIN"
  fi
}
test_bins=()
labels=()
if [[ -n "${CDLI_VM_TEST_BIN:-}" ]]; then
  [[ $# -eq 1 ]] || die "CDLI_VM_TEST_BIN names one binary; give one argument with it"
  test_bins=("$CDLI_VM_TEST_BIN")
else
  for arg in "$@"; do test_bins+=("$(find_test_bin "$arg")"); done
fi
for i in "${!test_bins[@]}"; do
  test_bins[i]=$(readlink -f "${test_bins[i]}")
  [[ -x "${test_bins[i]}" ]] || die "${test_bins[i]} is not executable"
  # Label: the build directory's name (release, asan, ...), which is what a reader looks for.
  arg=${*:i+1:1}
  if [[ -d "$arg" ]]; then labels+=("$(basename "$(readlink -f "$arg")")"); else labels+=("bin$((i + 1))"); fi
done
if [[ -d "$1" ]]; then build_dir=$1; else build_dir=$(dirname "${test_bins[0]}"); fi
work=$(readlink -f "${CDLI_VM_WORKDIR:-$build_dir/vm}")
timeout_s=${CDLI_VM_TIMEOUT:-600}
smp=${CDLI_VM_SMP:-1}
icount=${CDLI_VM_ICOUNT:-shift=0,sleep=on}
[[ "$icount" != off ]] || icount=""

# ---------------------------------------------------------------- host tools
as_root() { if [[ $(id -u) -eq 0 ]]; then "$@"; else sudo "$@"; fi; }

install_packages() {
  log "installing $* ..."
  # A fresh machine may have no package lists yet; update once and retry.
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y "$@" ||
    { as_root apt-get update && as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y "$@"; }
}

# need TOOL PACKAGE: installs PACKAGE when TOOL is missing.
need() { command -v "$1" >/dev/null || install_packages "$2"; }

# Prints the path of a kernel module (possibly .ko.xz / .ko.zst) under /lib/modules/<ver>.
find_module() {
  local ver=$1 name=$2
  find "/lib/modules/$ver/kernel" \( -name "$name.ko" -o -name "$name.ko.xz" -o -name "$name.ko.zst" \
    -o -name "$name.ko.gz" \) -print -quit
}

# The newest installed kernel that ships can.ko: the running kernel may be a different one
# (here it is a host kernel without CAN and without modules on disk).
pick_kernel() {
  if [[ -n "${CDLI_VM_KERNEL:-}" ]]; then echo "$CDLI_VM_KERNEL"; return; fi
  local k ver
  for k in $(compgen -G '/boot/vmlinuz-*' | sort -V -r); do
    ver=${k#/boot/vmlinuz-}
    if [[ -n "$(find_module "$ver" can 2>/dev/null)" ]]; then echo "$k"; return; fi
  done
}

need qemu-system-x86_64 qemu-system-x86
# The interop tests use the standard tools; they are part of the test, not optional.
need cansend can-utils
need candump can-utils
kernel=$(pick_kernel)
if [[ -z "$kernel" ]]; then
  install_packages linux-image-amd64
  kernel=$(pick_kernel)
fi
[[ -n "$kernel" ]] || die "no /boot/vmlinuz-* with CAN modules, even after installing linux-image-amd64"
[[ -r "$kernel" ]] || die "$kernel is not readable (run as root)"
kver=${kernel#/boot/vmlinuz-}

# busybox-static, not the dynamic busybox: the initramfs has no libc of its own for it.
busybox=/bin/busybox
static_busybox() { [[ -x $busybox ]] && ! ldd "$busybox" >/dev/null 2>&1; }
static_busybox || install_packages busybox-static
static_busybox || die "$busybox is missing or not static"

# ---------------------------------------------------------------- initramfs
[[ "$work" != / ]] || die "refusing to use / as the work directory"
root=$work/initramfs-root  # rebuilt from scratch on every run
rm -rf "$root"
mkdir -p "$root"/{bin,sbin,usr/bin,usr/sbin,proc,sys,dev,tmp,cdli,modules,opt/iproute2}

# Copies a dynamic executable and everything ldd lists (the loader too) to the same paths.
copy_with_libs() {
  local exe=$1 dest=$2 lib
  install -D -m 0755 "$exe" "$root$dest"
  for lib in $(ldd "$exe" | grep -o '/[^ ]*'); do
    [[ -e "$root$lib" ]] || install -D -m 0755 "$(readlink -f "$lib")" "$root$lib"
  done
}

install -m 0755 "$busybox" "$root/bin/busybox"
: >"$root/cdli/tests"
for i in "${!test_bins[@]}"; do
  copy_with_libs "${test_bins[i]}" "/cdli/$((i + 1))/test_socketcan"
  printf '%s /cdli/%s/test_socketcan\n' "${labels[i]}" "$((i + 1))" >>"$root/cdli/tests"
done

# The live system on vcan (tests/live/test_live_vcan, release builds only: 10 real-time processes
# cannot keep time under the sanitizers, least of all under TCG). It starts cdli-sim, cdli-reel
# and cdli-bridge by the absolute paths it was built with, and they read the source tree's
# configuration: all are copied to the same paths, debug info stripped (it is most of their size).
copy_stripped() {
  copy_with_libs "$1" "$2"
  strip --strip-debug "$root$2"
}
live_build=""
if [[ "${CDLI_VM_NO_LIVE:-0}" != 1 ]]; then
  for arg in "$@"; do
    if [[ -d "$arg" && -x "$arg/tests/live/test_live_vcan" ]]; then live_build=$(readlink -f "$arg"); break; fi
  done
fi
if [[ -n "$live_build" ]]; then
  src_dir=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$live_build/CMakeCache.txt")
  [[ -d "$src_dir/host/config" ]] || die "no source tree for $live_build (CMakeCache.txt: '$src_dir')"
  for exe in boards/linux/cdli-reel host/live/cdli-sim host/bridge/cdli-bridge; do
    [[ -x "$live_build/$exe" ]] || die "$live_build/$exe is missing: build it (make build)"
    copy_stripped "$live_build/$exe" "$live_build/$exe"
  done
  mkdir -p "$root$src_dir/host" "$root$src_dir/scripts"
  cp -r "$src_dir/host/config" "$root$src_dir/host/"
  cp "$src_dir/scripts/cyclonedds-loopback.xml" "$root$src_dir/scripts/"
  live_label="$(basename "$live_build")-live"
  copy_stripped "$live_build/tests/live/test_live_vcan" /cdli/live/test_live_vcan
  printf '%s /cdli/live/test_live_vcan\n' "$live_label" >>"$root/cdli/tests"
  labels+=("$live_label")
  printf 'CDLI_LIVE_VCAN_MIN_HZ=%s\nCDLI_LIVE_VCAN_REEL_WDG_MS=2000\nCYCLONEDDS_URI=file://%s/scripts/cyclonedds-loopback.xml\n' \
    "${CDLI_VM_LIVE_MIN_HZ:-600}" "$src_dir" >"$root/cdli/live_env"
fi

for m in "${CAN_MODULES[@]}"; do
  # `|| true`: under set -e a failing find would end the script here, without the message below.
  src=$(find_module "$kver" "$m" 2>/dev/null || true)
  [[ -n "$src" ]] || die "module $m.ko not found under /lib/modules/$kver"
  # busybox insmod takes plain .ko files only.
  case $src in
    *.ko.xz) need xz xz-utils && xz -dc "$src" >"$root/modules/$m.ko" ;;
    *.ko.zst) need zstd zstd && zstd -qdc "$src" >"$root/modules/$m.ko" ;;
    *.ko.gz) gzip -dc "$src" >"$root/modules/$m.ko" ;;
    *) cp "$src" "$root/modules/$m.ko" ;;
  esac
done

# iproute2's ip as a fallback, in case busybox's ip cannot create a vcan link.
if [[ -x /sbin/ip ]]; then
  copy_with_libs /sbin/ip /opt/iproute2/ip
fi
# can-utils for the interop tests (installed above when missing).
for tool in cansend candump; do
  tool_path=$(command -v "$tool") || die "$tool is missing even after installing can-utils"
  copy_with_libs "$tool_path" "/usr/bin/$tool"
done

# Written with a quoted here-doc: nothing in it is expanded on the host.
cat >"$root/init" <<'INIT'
#!/bin/busybox sh
# PID 1 of the test VM: set up CAN, run the tests, report, power off.
/bin/busybox mount -t proc proc /proc
/bin/busybox --install -s
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mkdir -p /dev/pts
mount -t devpts -o ptmxmode=0666 devpts /dev/pts  # the slcan tests use a pty
export PATH=/bin:/sbin:/usr/bin:/usr/sbin HOME=/tmp GTEST_COLOR=no
# As scripts/run-tests.sh runs the sanitizer builds on the host; ignored by the release build.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

finish() {
  echo "CDLI-VM-RESULT rc=$1"
  sync
  poweroff -f
  sleep 10  # poweroff -f does not return; should it, the kernel panics on init's exit
  exit "$1"
}

for m in can can-raw can-dev vcan slcan; do
  insmod "/modules/$m.ko" || { echo "init: insmod $m failed"; finish 90; }
done

add_vcan() {
  ip link add dev "$1" type vcan 2>/dev/null && return 0
  echo "init: busybox ip cannot create $1, trying iproute2"
  /opt/iproute2/ip link add dev "$1" type vcan || { echo "init: cannot create $1"; finish 91; }
}
# setup_vcan NAME MTU [up]
setup_vcan() {
  add_vcan "$1"
  ip link set "$1" mtu "$2" || { echo "init: cannot set the MTU of $1"; finish 92; }
  if [ "${3:-}" = up ]; then
    ip link set "$1" up || { echo "init: cannot bring $1 up"; finish 92; }
  fi
}
setup_vcan vcan0 72 up  # CAN FD
setup_vcan vcan1 16 up  # classic only: the tests check that FD frames are refused
setup_vcan vcan2 72     # left down: the tests check the "interface is down" error
ip link set lo up
# The live test: the platform's second bus and the other platform's two, the HIL slots' shm.
setup_vcan vcan3 72 up
setup_vcan vcan4 72 up
setup_vcan vcan5 72 up
mkdir -p /dev/shm
mount -t tmpfs -o mode=1777 tmpfs /dev/shm || { echo "init: cannot mount /dev/shm"; finish 94; }
if [ -f /cdli/live_env ]; then
  while read -r kv; do export "$kv"; done </cdli/live_env
fi

echo "CDLI-VM-BOOTED uptime=$(cut -d' ' -f1 /proc/uptime)s"
ip link show | grep -A1 vcan
args=$(cat /cdli/test_args 2>/dev/null)
cd /tmp || finish 93
rc=0
while read -r label bin; do
  echo "CDLI-VM-RUN $label start uptime=$(cut -d' ' -f1 /proc/uptime)s"
  # shellcheck disable=SC2086 # the extra arguments are meant to split into words
  "$bin" $args
  r=$?
  echo "CDLI-VM-RUN $label rc=$r uptime=$(cut -d' ' -f1 /proc/uptime)s"
  if [ "$rc" -eq 0 ]; then rc=$r; fi
done </cdli/tests
echo "CDLI-VM-TESTS-DONE uptime=$(cut -d' ' -f1 /proc/uptime)s"
finish "$rc"
INIT
chmod 0755 "$root/init"
printf '%s\n' "${CDLI_VM_TEST_ARGS:-}" >"$root/cdli/test_args"

initramfs=$work/initramfs.cpio.gz
(cd "$root" && find . -print0 | LC_ALL=C sort -z | cpio --null -o -H newc --quiet) | gzip -1 >"$initramfs"
log "kernel $kernel, initramfs $initramfs ($(du -h "$initramfs" | cut -f1))"

# ---------------------------------------------------------------- boot
# TCG: KVM is not usable here. -no-reboot turns the kernel's panic-reboot into a QEMU exit, so
# a crashed init ends the run instead of looping. stdin is /dev/null: nothing to type at.
# The exit status travels as a last console line because the caller reads this through a pipe.
run_vm() {
  local rc=0
  timeout -k 10 "$timeout_s" \
    qemu-system-x86_64 -accel tcg -cpu max -smp "$smp" ${icount:+-icount "$icount"} -m 1024 -nographic -no-reboot -nic none \
    -kernel "$kernel" -initrd "$initramfs" \
    -append "console=ttyS0 panic=1 loglevel=4 quiet" </dev/null 2>&1 || rc=$?
  echo "QEMU-EXIT rc=$rc"
}

console=$work/console.log
: >"$console"
t_start=$(date +%s.%N)
t_booted=""
while IFS= read -r line; do
  line=${line%$'\r'}
  printf '%s\n' "$line" >>"$console"
  printf '%s\n' "$line"
  if [[ -z "$t_booted" && "$line" == *"$MARKER_BOOTED"* ]]; then t_booted=$(date +%s.%N); fi
done < <(run_vm)
t_end=$(date +%s.%N)

qemu_rc=$(sed -n 's/^QEMU-EXIT rc=\([0-9]*\)$/\1/p' "$console" | tail -n 1)
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
echo "----------------------------------------------------------------"
if [[ -n "$t_booted" ]]; then
  log "boot to test start: $(elapsed "$t_start" "$t_booted") s (guest uptime $(sed -n "s/.*$MARKER_BOOTED uptime=\([0-9.]*\)s.*/\1/p" "$console" | head -n 1) s)"
fi
# Per binary: guest uptime at its start and end (the guest clock is the one that saw it run).
for label in "${labels[@]}"; do
  t0=$(sed -n "s/.*$MARKER_RUN $label start uptime=\([0-9.]*\)s.*/\1/p" "$console" | tail -n 1)
  line=$(sed -n "s/.*$MARKER_RUN $label rc=\([0-9]*\) uptime=\([0-9.]*\)s.*/\1 \2/p" "$console" | tail -n 1)
  if [[ -n "$t0" && -n "$line" ]]; then
    log "$label: exit ${line%% *}, $(elapsed "$t0" "${line##* }") s in the guest"
  else
    log "$label: did not finish"
  fi
done
log "total VM run time: $(elapsed "$t_start" "$t_end") s (qemu exit ${qemu_rc:-?})"

result=$(sed -n "s/.*$MARKER_RESULT rc=\([0-9]*\).*/\1/p" "$console" | tail -n 1)
if [[ -z "$result" ]]; then
  if [[ "${qemu_rc:-}" == 124 || "${qemu_rc:-}" == 137 ]]; then
    log "timed out after ${timeout_s} s without a result (console: $console)"
    exit 124
  fi
  log "no '$MARKER_RESULT' line on the console: the VM did not finish the tests (console: $console)"
  exit 1
fi
log "tests exited with status $result"
exit "$result"
