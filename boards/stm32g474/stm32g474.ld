/* SPDX-License-Identifier: Apache-2.0 */
/* STM32G474 (RM0440 2.3): 512 KB flash, SRAM1 80 KB, SRAM2 16 KB, CCM SRAM 32 KB. The numbers
   are board.hpp's; the last two flash pages hold the parameters. The stack and the hot loop of
   the control path live in CCM (zero wait states on the I-bus, no contention with DMA). */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
  SRAM1 (rwx) : ORIGIN = 0x20000000, LENGTH = 80K
  SRAM2 (rwx) : ORIGIN = 0x20014000, LENGTH = 16K
  CCM   (rwx) : ORIGIN = 0x10000000, LENGTH = 32K
}

__param_start = ORIGIN(FLASH) + LENGTH(FLASH) - 4K;
_stack_size = 4K;   /* budget 2 KB worst case (scripts/firmware/stack.py); the rest is margin */

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH

  /* The control path, copied to CCM at reset (runtime.hpp). Before .text, whose
     wildcard would otherwise claim these sections first. */
  .ccmtext : ALIGN(4)
  {
    _sccmtext = .;
    *(.ramfunc .ramfunc.*)
    *(.text._ZN4cdli2fw14ReelController12task_controlEv)
    *(.text._ZN4cdli2fw14ReelController13drive_outputsEmf)
    *(.text._ZN4cdli2fw14ReelController11can_receiveEm)
    *(.text._ZN4cdli2fw17TensionController6updateEfffff)
    *(.text._ZN4cdli2fw13TensionSignal6updateEtf)
    *(.text._ZN4cdli2fw17CableLengthSensor6updateEmf)
    *(.text._ZN4cdli2fw13EncoderUnwrap6updateEm)
    *(.text._ZN4cdli2fw17VelocityEstimator6updateEff)
    *(.text._ZN4cdli2fw13SafetyMonitor6updateERKNS0_12SafetyInputsE)
    *(.text._ZN4cdli2fw13PeriodMonitor7on_tickEm)
    *(.text._ZN4cdli2fw9Scheduler3dueEjm)
    *(.text._ZN4cdli2fw9Scheduler8finishedEjmm)
    *(.text._ZN4cdli2fw14ReelController4pollEv)
    . = ALIGN(4);
    _eccmtext = .;
  } > CCM AT > FLASH
  _siccmtext = LOADADDR(.ccmtext);

  .text :
  {
    *(.text .text.* .gnu.linkonce.t.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
    *(.rodata .rodata.* .gnu.linkonce.r.*)
    . = ALIGN(4);
  } > FLASH

  /* No exceptions: an unwind table would mean a throwing path was linked. Kept for the size
     report so that one would be seen. */
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*) __exidx_end = .; } > FLASH

  .preinit_array : { __preinit_array_start = .; KEEP(*(.preinit_array*)) __preinit_array_end = .; } > FLASH
  .init_array :
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > FLASH
  .fini_array : { KEEP(*(.fini_array*)) } > FLASH


  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(4);
    _edata = .;
  } > SRAM1 AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.* .gnu.linkonce.b.* COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > SRAM1

  /* Survives a reset: never zeroed, never loaded. */
  .noinit (NOLOAD) : ALIGN(4) { *(.noinit .noinit.*) } > SRAM1

  .stack (ORIGIN(CCM) + LENGTH(CCM) - _stack_size) (NOLOAD) :
  {
    _sstack = .;
    . += _stack_size;
    _estack = .;
  } > CCM

  /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) *(.gnu.lto_*) }

  .ARM.attributes 0 : { *(.ARM.attributes) }
}

ASSERT(LOADADDR(.data) + SIZEOF(.data) <= __param_start, "code and data reach the parameter pages")
ASSERT(_estack == ORIGIN(CCM) + LENGTH(CCM), "the stack tops CCM")
