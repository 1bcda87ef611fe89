#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Flashes the reel board over SWD: flash.sh <elf> [openocd|st-flash]
# openocd (default): Debian's openocd 0.12 with interface/stlink.cfg and target/stm32g4x.cfg,
# program + verify + reset. st-flash writes the BIN at 0x08000000.
set -euo pipefail
elf=$1
tool=${2:-${FLASH_TOOL:-openocd}}
case $tool in
  openocd)
    exec openocd -f interface/stlink.cfg -f target/stm32g4x.cfg \
      -c "program $elf verify reset exit" ;;
  st-flash)
    exec st-flash --reset write "${elf%.elf}.bin" 0x08000000 ;;
  *) echo "flash.sh: unknown tool '$tool' (openocd, st-flash)" >&2; exit 2 ;;
esac
