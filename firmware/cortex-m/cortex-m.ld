/* ridgeline firmware: memory layout of the MPS2 boards as qemu models them (mps2-an386 for the
   Cortex-M4F, mps2-an500 for the Cortex-M7): code in SSRAM1 at 0x0, where the core fetches
   its vector table, data in SSRAM2/3 at 0x20000000. The lengths are smaller than the boards'
   4 MiB, about what a mid-range MCU has, so an image that would not fit one fails to link. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

/* The main stack: the rest of RAM above .bss, at least this much. */
__min_stack_size = 8K;

ENTRY(ridgeline_reset_handler)

SECTIONS
{
  .text :
  {
    KEEP(*(.isr_vector))
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  /* Unwind tables: -fno-exceptions leaves only libgcc's, kept apart so that size counts them. */
  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load_start = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  ASSERT(__stack_top - __bss_end >= __min_stack_size, "RAM: less than __min_stack_size left for the stack")

  /DISCARD/ : { *(.ARM.attributes.discard) }
}
