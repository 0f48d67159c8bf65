# Cortex-M7 with its double-precision FPU (hard-float ABI). qemu: -M mps2-an500.
set(RIDGELINE_CORTEX_M_NAME cortex-m7)
set(RIDGELINE_CORTEX_M_FLAGS -mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
