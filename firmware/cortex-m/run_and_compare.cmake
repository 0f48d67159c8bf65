# cmake -DQEMU=<qemu-system-arm> -DMACHINE=<mps2-an386> -DELF=<firmware.elf>
#       -DEXPECTED=<host_profile.txt> -DOUTPUT=<firmware_profile.txt> -P run_and_compare.cmake
#
# Runs the firmware under qemu with semihosting, keeps what it printed in OUTPUT, and compares
# it with the host build's profile of the same frame line by line: every row's centre (1/256
# px), peak, width and source must be equal, and so must the counters. "info" lines of the
# firmware (its stack use) are reported, not compared.
cmake_minimum_required(VERSION 3.16)  # list() keeps empty elements (CMP0007)
execute_process(
  # The semihosting console on qemu's stdout, and nothing else there (no serial, no monitor).
  COMMAND ${QEMU} -M ${MACHINE} -display none -serial none -monitor none
          -chardev stdio,id=semihost -semihosting-config enable=on,target=native,chardev=semihost
          -kernel ${ELF}
  OUTPUT_VARIABLE actual ERROR_VARIABLE errors RESULT_VARIABLE rc TIMEOUT 120)
file(WRITE ${OUTPUT} "${actual}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "firmware on ${MACHINE}: exit status ${rc}\n${errors}\n${actual}")
endif()

file(READ ${EXPECTED} expected)
string(STRIP "${expected}" expected)
string(STRIP "${actual}" actual)
string(REPLACE "\n" ";" expected_lines "${expected}")
string(REPLACE "\n" ";" all_actual_lines "${actual}")
set(actual_lines)
set(info)
foreach(line IN LISTS all_actual_lines)
  if(line MATCHES "^info ")
    string(REGEX REPLACE "^info " "" line "${line}")
    list(APPEND info "${line}")
  else()
    list(APPEND actual_lines "${line}")
  endif()
endforeach()
list(LENGTH expected_lines n_expected)
list(LENGTH actual_lines n_actual)
set(mismatches 0)
set(rows 0)
math(EXPR last "${n_expected} - 1")
foreach(i RANGE 0 ${last})
  list(GET expected_lines ${i} e)
  set(a "<missing>")
  if(i LESS n_actual)
    list(GET actual_lines ${i} a)
  endif()
  if(e MATCHES "^[0-9]+ ")
    math(EXPR rows "${rows} + 1")
  endif()
  if(NOT a STREQUAL e)
    math(EXPR mismatches "${mismatches} + 1")
    if(mismatches LESS 10)
      message("line ${i}: host '${e}', firmware '${a}'")
    endif()
  endif()
endforeach()
if(NOT n_actual EQUAL n_expected)
  message("host printed ${n_expected} lines, the firmware ${n_actual}")
  set(mismatches 1)
endif()
if(mismatches GREATER 0)
  message(FATAL_ERROR "firmware on ${MACHINE}: profile differs from the host's (${mismatches} lines)")
endif()
string(REPLACE ";" ", " info "${info}")
message(STATUS "firmware on ${MACHINE}: ${rows} rows, every point equal to the host's "
               "(x in 1/256 px, peak, width, source) and the same counters; ${info}")
