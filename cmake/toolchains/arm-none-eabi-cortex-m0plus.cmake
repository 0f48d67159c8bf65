# Cortex-M0+ (ARMv6-M: no FPU, no hardware divide; soft-float). Built for the size report;
# qemu has no MPS2 machine with this core, so its firmware is linked but not run.
set(RIDGELINE_CORTEX_M_NAME cortex-m0plus)
set(RIDGELINE_CORTEX_M_FLAGS -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
