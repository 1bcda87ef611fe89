#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Flash and static-RAM budgets of an image: check-budgets.sh <elf> [flash-budget] [ram-budget]
# Flash = every section loaded into flash (vectors, code, constants, the CCM code's and .data's
# load images); static RAM = .data + .bss + .noinit (the stack is separate: stack.py).
set -euo pipefail
elf=$1
flash_budget=${2:-65536}
ram_budget=${3:-16384}
declare -A sz
while read -r name size _; do
  [[ $name == .* ]] && sz[$name]=$size
done < <(arm-none-eabi-size -A -d "$elf" | tail -n +3)
get() { echo "${sz[$1]:-0}"; }
flash=$(( $(get .isr_vector) + $(get .text) + $(get .ARM.exidx) + $(get .preinit_array) + $(get .init_array) \
        + $(get .fini_array) + $(get .ccmtext) + $(get .data) ))
ram=$(( $(get .data) + $(get .bss) + $(get .noinit) ))
printf 'budgets: %s\n' "$(basename "$elf")"
printf '  flash      %6d bytes of %6d (%4.1f %%)  [code %d in CCM, copied at reset]\n' "$flash" "$flash_budget" \
  "$(echo "100*$flash/$flash_budget" | bc -l)" "$(get .ccmtext)"
printf '  static RAM %6d bytes of %6d (%4.1f %%)  [.data %d, .bss %d, .noinit %d; stack %d reserved]\n' "$ram" \
  "$ram_budget" "$(echo "100*$ram/$ram_budget" | bc -l)" "$(get .data)" "$(get .bss)" "$(get .noinit)" "$(get .stack)"
rc=0
[ "$flash" -le "$flash_budget" ] || { echo "budgets: FLASH OVER BUDGET" >&2; rc=1; }
[ "$ram" -le "$ram_budget" ] || { echo "budgets: STATIC RAM OVER BUDGET" >&2; rc=1; }
[ "$(get .ARM.exidx)" -le 8 ] || { echo "budgets: unwind tables present: an exception path was linked" >&2; rc=1; }
exit $rc
