/* ridgeline firmware: memory layout of the nRF51822 of qemu's microbit machine (a Cortex-M0,
   ARMv6-M like the Cortex-M0+ the firmware is built for): 256 KiB of flash at 0x0, where the
   core fetches its vector table, and 16 KiB of RAM at 0x20000000. The runnable Cortex-M0+
   images (the firmware, the instruction-count benchmark) link with this; the M0+'s size-only
   images keep cortex-m.ld, as the grid detection's 100 KB of state does not fit this RAM. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}

/* The main stack: the rest of RAM above .bss, at least this much. */
__min_stack_size = 4K;

/* The sections, shared with cortex-m.ld (found through the -L path the build gives). */
INCLUDE cortex-m-sections.ld
