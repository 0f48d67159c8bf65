# cmake -DNM=<arm-none-eabi-nm> -DFILES=<elf or objects, ;-separated> -P check_no_soft_float.cmake
cmake_minimum_required(VERSION 3.16)
#
# Fails when any of the files defines or references a soft-float helper of the ARM EABI run-time
# (__aeabi_fadd, __aeabi_dmul, __aeabi_i2d, __aeabi_d2iz, ...) or of libgcc (__addsf3,
# __muldf3, __fixdfsi, __floatsidf, ...): on a core without an FPU such a call is floating point
# done in software, which the per-pixel paths promise not to use.
set(pattern "^(__aeabi_[fd][a-z0-9]*|__aeabi_[a-z0-9]*2[fd][a-z]*|__[a-z]+[sdt]f[0-9]|__(fix|fixuns)[sdt]f[a-z]+|__float[a-z]*[sdt]f)$")

set(found)
foreach(file IN LISTS FILES)
  execute_process(COMMAND ${NM} ${file} OUTPUT_VARIABLE symbols RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "soft-float check: ${NM} failed on ${file}: ${err}")
  endif()
  string(REPLACE "\n" ";" lines "${symbols}")
  foreach(line IN LISTS lines)
    if(line MATCHES "^[0-9a-fA-F ]+ [A-Za-z] (.+)$")
      if(CMAKE_MATCH_1 MATCHES "${pattern}")
        list(APPEND found "${CMAKE_MATCH_1}")
      endif()
    endif()
  endforeach()
endforeach()

list(LENGTH FILES count)
if(found)
  list(REMOVE_DUPLICATES found)
  string(REPLACE ";" ", " found "${found}")
  message(FATAL_ERROR "soft-float check: FAILED: ${found} in ${FILES}")
endif()
message(STATUS "soft-float check: OK, no soft-float helper in ${count} file(s)")
