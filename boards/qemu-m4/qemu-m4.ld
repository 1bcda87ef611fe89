/* SPDX-License-Identifier: Apache-2.0 */
/* QEMU mps2-an386: code in ZBT SSRAM1 at 0 (where the M4 fetches its vector table), data in
   SSRAM2 at 0x20000000. Sizes are QEMU's, not the reel board's: the tests hold large fixtures
   (a 64-frame fake CAN queue, plant models) on the stack, so it is 64 KB here. */
ENTRY(Reset_Handler)

MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

_stack_size = DEFINED(_stack_size) ? _stack_size : 64K;

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > CODE
  .text :
  {
    *(.text .text.* .ramfunc .ramfunc.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE
  .ARM.exidx : { *(.ARM.exidx*) } > CODE
  .preinit_array : { __preinit_array_start = .; KEEP(*(.preinit_array*)) __preinit_array_end = .; } > CODE
  .init_array :
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > CODE

  /* No CCM here: the board's copy loop sees an empty section. */
  _sccmtext = .;
  _eccmtext = .;
  _siccmtext = .;

  .data : ALIGN(4) { _sdata = .; *(.data .data.*) . = ALIGN(4); _edata = .; } > RAM AT > CODE
  _sidata = LOADADDR(.data);
  .bss (NOLOAD) : ALIGN(4) { _sbss = .; *(.bss .bss.* COMMON) . = ALIGN(4); _ebss = .; } > RAM
  .noinit (NOLOAD) : ALIGN(4) { *(.noinit .noinit.*) } > RAM
  .stack (NOLOAD) : ALIGN(8) { _sstack = .; . += _stack_size; _estack = .; } > RAM

  /DISCARD/ : { *(.note.GNU-stack) }
  .ARM.attributes 0 : { *(.ARM.attributes) }
}
