# cmake -DQEMU=<qemu-system-arm> -DMACHINE=<mps2-an500> -DELF=<ridgeline_grid_fw.elf>
#       -DEXPECTED=<host_grid.txt> -DOUTPUT=<firmware_grid.txt> [-DTOLERANCE_Q16=66]
#       [-DCOV_TOLERANCE_PERMILLE=10] -P run_and_compare_grid.cmake
#
# Runs the grid firmware under qemu with semihosting, keeps what it printed in OUTPUT, and
# compares it with the host build's results on the same frame (grid_format.hpp's text form):
#  - exactly: the FLM line and every candidate (integer pixel, response, merged count, RCM
#    outcome), the RCM line, each point's outcome and centre counts, the topology line and
#    every node's (i, j);
#  - each refined point's u, v (1/65536 px) within TOLERANCE_Q16 (default 66, 0.001 px) and its
#    covariance within COV_TOLERANCE_PERMILLE of the host's (plus 2^-32 px^2). The floats may
#    differ in their last bits: the Cortex-M7's VFMA (and AArch64's FMADD) fuse a * b + c with
#    one rounding where x86-64 SSE2 rounds twice, and GCC contracts such expressions by default.
#    The "q" lines (the floats' bit patterns) are then only counted: how many points are
#    bit-identical.
# "info" lines of the firmware (its stack use) are reported, not compared.
cmake_minimum_required(VERSION 3.16)
if(NOT DEFINED TOLERANCE_Q16)
  set(TOLERANCE_Q16 66)
endif()
if(NOT DEFINED COV_TOLERANCE_PERMILLE)
  set(COV_TOLERANCE_PERMILLE 10)
endif()
execute_process(
  COMMAND ${QEMU} -M ${MACHINE} -display none -serial none -monitor none
          -chardev stdio,id=semihost -semihosting-config enable=on,target=native,chardev=semihost
          -kernel ${ELF}
  OUTPUT_VARIABLE actual ERROR_VARIABLE errors RESULT_VARIABLE rc TIMEOUT 60)
file(WRITE ${OUTPUT} "${actual}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "grid firmware on ${MACHINE}: exit status ${rc}\n${errors}\n${actual}")
endif()

file(READ ${EXPECTED} expected)
string(STRIP "${expected}" expected)
string(STRIP "${actual}" actual)
string(REPLACE "\n" ";" expected_lines "${expected}")
string(REPLACE "\n" ";" all_actual_lines "${actual}")
set(actual_lines)
set(info)
foreach(a IN LISTS all_actual_lines)
  if(a MATCHES "^info ")
    list(APPEND info "${a}")
  else()
    list(APPEND actual_lines "${a}")
  endif()
endforeach()
list(LENGTH expected_lines n_expected)
list(LENGTH actual_lines n_actual)

function(abs_diff out a b)
  math(EXPR d "${a} - (${b})")
  if(d LESS 0)
    math(EXPR d "0 - (${d})")
  endif()
  set(${out} ${d} PARENT_SCOPE)
endfunction()

set(mismatches 0)
set(points 0)
set(bit_identical 0)
set(max_diff_q16 0)
set(candidates 0)
math(EXPR last "${n_expected} - 1")
foreach(i RANGE 0 ${last})
  list(GET expected_lines ${i} e)
  set(a "<missing>")
  if(i LESS n_actual)
    list(GET actual_lines ${i} a)
  endif()
  set(bad FALSE)
  if(e MATCHES "^c ")
    math(EXPR candidates "${candidates} + 1")
  endif()
  if(e MATCHES "^p ")
    math(EXPR points "${points} + 1")
    string(REPLACE " " ";" ef "${e}")
    string(REPLACE " " ";" af "${a}")
    list(LENGTH ef ne)
    list(LENGTH af na)
    if(NOT ne EQUAL na OR NOT ne EQUAL 11)
      set(bad TRUE)
    else()
      foreach(k 1 2 5 6 7)  # index, outcome, centre and outlier counts: exact
        list(GET ef ${k} x)
        list(GET af ${k} y)
        if(NOT x STREQUAL y)
          set(bad TRUE)
        endif()
      endforeach()
      foreach(k 3 4)  # u, v in 1/65536 px
        list(GET ef ${k} x)
        list(GET af ${k} y)
        abs_diff(d ${x} ${y})
        if(d GREATER max_diff_q16)
          set(max_diff_q16 ${d})
        endif()
        if(d GREATER TOLERANCE_Q16)
          set(bad TRUE)
        endif()
      endforeach()
      foreach(k 8 9 10)  # covariance in 2^-32 px^2: relative
        list(GET ef ${k} x)
        list(GET af ${k} y)
        abs_diff(d ${x} ${y})
        abs_diff(m ${x} 0)
        math(EXPR lim "${m} * ${COV_TOLERANCE_PERMILLE} / 1000 + 1")
        if(d GREATER lim)
          set(bad TRUE)
        endif()
      endforeach()
    endif()
  elseif(e MATCHES "^q ")
    if(a STREQUAL e)
      math(EXPR bit_identical "${bit_identical} + 1")
    endif()
  elseif(NOT a STREQUAL e)
    set(bad TRUE)
  endif()
  if(bad)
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
  message(FATAL_ERROR "grid firmware on ${MACHINE}: results differ from the host's (${mismatches} lines)")
endif()
string(REPLACE ";" ", " info "${info}")
message(STATUS "grid firmware on ${MACHINE}: ${candidates} candidates and the topology equal to the host's, "
               "${points} refined points within ${TOLERANCE_Q16}/65536 px (largest difference "
               "${max_diff_q16}/65536 px), ${bit_identical} of them bit-identical; ${info}")
