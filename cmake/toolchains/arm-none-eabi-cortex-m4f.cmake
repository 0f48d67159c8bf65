# Cortex-M4 with its single-precision FPU (hard-float ABI). qemu: -M mps2-an386.
set(RIDGELINE_CORTEX_M_NAME cortex-m4f)
set(RIDGELINE_CORTEX_M_FLAGS -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
