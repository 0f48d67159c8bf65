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

/* The sections, shared with microbit.ld (found through the -L path the build gives). */
INCLUDE cortex-m-sections.ld
