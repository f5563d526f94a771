/* QEMU mps2-an386 (Cortex-M4F): code in ZBT SSRAM1 at 0, data in SSRAM2/3 at 0x20000000. QEMU
   loads every segment of the ELF, so nothing is copied at boot; crt0 clears .bss. */
MEMORY
{
  CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(reset_handler)
SECTIONS
{
  .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini))
            . = ALIGN(4); __preinit_array_start = .; KEEP(*(.preinit_array))
            __preinit_array_end = .; __init_array_start = .; KEEP(*(SORT(.init_array.*)))
            KEEP(*(.init_array)) __init_array_end = .; __fini_array_start = .;
            KEEP(*(.fini_array)) __fini_array_end = .; } > CODE
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx*) __exidx_end = .; } > CODE
  .data : { *(.data*) } > RAM
  .bss : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(8); __bss_end__ = .; } > RAM
  end = .;
  __end__ = .;
  __stack = ORIGIN(RAM) + LENGTH(RAM);
}
