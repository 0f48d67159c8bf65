/* ridgeline firmware: the sections of every Cortex-M image, for the memory map of the file
   that includes this one (cortex-m.ld: the MPS2 boards; microbit.ld: the nRF51 of qemu's
   microbit machine). That file defines the FLASH and RAM regions and __min_stack_size. */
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
