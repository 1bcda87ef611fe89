#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs an mps2-an386 image under QEMU with semihosting; the guest's exit status (SYS_EXIT_EXTENDED)
# is this script's. qemu-run.sh <elf> [extra qemu args...]
set -euo pipefail
elf=$1
shift
exec timeout 600 qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native "$@" -kernel "$elf"
