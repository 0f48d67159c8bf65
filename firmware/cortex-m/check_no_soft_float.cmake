# cmake -DNM=<arm-none-eabi-nm> -DFILES=<elf or objects, ;-separated> -P check_no_soft_float.cmake
cmake_minimum_required(VERSION 3.16)
#
# Fails when any of the files defines or references a soft-float helper of the ARM EABI run-time
# (__aeabi_fadd, __aeabi_dmul, __aeabi_i2d, __aeabi_d2iz, ...) or of libgcc (__addsf3,
# __muldf3, __fixdfsi, __floatsidf, ...): on a core without an FPU such a call is floating point
# done in software, which the per-pixel paths promise not to use.
set(pattern "^(__aeabi_[fd][a-z0-9]*|__aeabi_[a-z0-9]*2[fd][a-z]*|__[a-z]+[sdt]f[0-9]|__(fix|fixuns)[sdt]f[a-z]+|__float[a-z]*[sdt]f)$")

set(check soft-float)
include(${CMAKE_CURRENT_LIST_DIR}/find_symbols.cmake)
if(found)
  message(FATAL_ERROR "soft-float check: FAILED: ${found} in ${FILES}")
endif()
message(STATUS "soft-float check: OK, no soft-float helper in ${count} file(s)")
