# Cortex-M0+ (ARMv6-M: no FPU, no hardware divide; soft-float). qemu has no board with this
# core; its firmware runs on qemu's microbit (-M microbit: an nRF51822, a Cortex-M0, the same
# ARMv6-M instruction set; 256 KiB of flash, 16 KiB of RAM; firmware/cortex-m/microbit.ld).
set(RIDGELINE_CORTEX_M_NAME cortex-m0plus)
set(RIDGELINE_CORTEX_M_FLAGS -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
