# ridgeline reference firmware and the Cortex-M build checks. Configure with a Cortex-M
# toolchain file, e.g.
#
#   cmake -S firmware/cortex-m -B build/cross/cortex-m4f \
#         -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake
#
# Builds (all part of the default build, so a failure fails the build):
#   ridgeline_fw.elf              the firmware: frame buffer fed row by row, streaming extractor,
#                                 profile out through a UART-like console (main.cpp); on the
#                                 M0+ linked for qemu's microbit (microbit.ld), a two-row ring
#   ridgeline_extractor_only.elf  the extractor alone, for the size report
#   ridgeline_extractor_only_cog.elf  the same with RIDGELINE_ENABLE_CENTRE_FIT 0 (cog only)
#   ridgeline_centre_<e>.elf      one centre estimator alone (cog, peak, two, robust), for the same
#   header checks                 every public header alone, -ffreestanding, C++17 and C++20
#                                 (tests/headers, the host's generator)
#   ridgeline_insn_bench_f*.elf   the extractor over the frame 0 and N times (scripts/bench-insn)
#   ridgeline_grid_fw.elf         the laser-grid detection (FLM, RCM, topology) of an embedded
#                                 frame, results out through the console (grid_fw.cpp); not
#                                 on the M0+ (its state does not fit the microbit's RAM)
#   ridgeline_grid_only.elf       the grid detection alone, for the size report (grid_only.cpp);
#                                 ridgeline_grid_flm_only.elf, ridgeline_grid_rcm_only.elf: one part
#   ridgeline_grid_insn_bench_*.elf  not in the default build: scripts/bench-insn's second table
#   ridgeline_sweep_only.elf      the laser sweep's per-pixel stages alone (keyframe separation,
#                                 photometric normals; sweep_only.cpp), for the size report; on
#                                 the Cortex-M0+ (no FPU) checked for soft-float helpers
# and after linking each ELF, a check that no heap or exception symbol is in it.
# CTest: *_no_heap (and that the check rejects an object that allocates and throws); with a
# qemu machine for the core (every core: mps2-an386, mps2-an500, microbit), firmware_profile
# (the firmware under qemu against the host's profile of the same frame, with the stack it used)
# and firmware_grid (the grid firmware against the host's results; M4F and M7);
# firmware_library_json_consumer (the PlatformIO package).
cmake_minimum_required(VERSION 3.16)
project(ridgeline_firmware LANGUAGES CXX)
enable_testing()

if(NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "arm" OR NOT RIDGELINE_CORTEX_M_NAME)
  message(FATAL_ERROR "firmware/cortex-m: configure with a Cortex-M toolchain file, e.g. "
                      "-DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi-cortex-m4f.cmake")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "" FORCE)  # -Os, as firmware ships
endif()

get_filename_component(RIDGELINE_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
set(RIDGELINE_HOST_CXX c++ CACHE STRING "Host C++ compiler for the frame generator and the reference")
# qemu machines with this core's instruction set, and the memory map (linker script) of the
# images that run on them. The MPS2 boards have the M4F's and the M7's cores and the memory of
# cortex-m.ld. qemu has no M0+ board: its microbit machine (nRF51822) is a Cortex-M0, the same
# ARMv6-M instruction set, with 256 KiB of flash and 16 KiB of RAM (microbit.ld).
set(qemu_machine_cortex-m4f mps2-an386)
set(qemu_machine_cortex-m7 mps2-an500)
set(qemu_machine_cortex-m0plus microbit)
set(RIDGELINE_FW_QEMU_MACHINE "${qemu_machine_${RIDGELINE_CORTEX_M_NAME}}" CACHE STRING
    "qemu-system-arm machine that runs the firmware (empty: build only)")
# Rows of the firmware's frame buffer (main.cpp): the whole frame where RAM allows, as a camera
# DMA into a frame buffer would; on the microbit's 16 KiB a ring of two rows (the DMA fills one
# while the extractor reads the other), which the streaming extractor needs and nothing more.
if(RIDGELINE_FW_QEMU_MACHINE STREQUAL "microbit")
  set(board_linker_script ${CMAKE_CURRENT_SOURCE_DIR}/microbit.ld)
  set(frame_buffer_rows_default 2)
else()
  set(board_linker_script ${CMAKE_CURRENT_SOURCE_DIR}/cortex-m.ld)
  set(frame_buffer_rows_default 0)  # the whole frame
endif()
set(RIDGELINE_FW_FRAME_BUFFER_ROWS ${frame_buffer_rows_default} CACHE STRING
    "Rows of the firmware's frame buffer (0: the whole frame)")

# The grid firmware (grid_fw.cpp) and its host side (the grid frame, rendered with the
# Eigen-based simulator, and the host's results) are built where qemu can run the firmware:
# elsewhere nothing would compare them, and the detection alone (grid_only.cpp) needs no frame.
# The grid detection's state (about 100 KB, most of it FLM's band workspace) does not fit the
# microbit's 16 KiB of RAM: no grid firmware there.
if(RIDGELINE_FW_QEMU_MACHINE AND NOT RIDGELINE_FW_QEMU_MACHINE STREQUAL "microbit")
  set(grid_firmware_default ON)
else()
  set(grid_firmware_default OFF)
endif()
option(RIDGELINE_FW_GRID_FIRMWARE "Build the grid firmware and its host reference" ${grid_firmware_default})

# Eigen (header-only) for the calib/ headers, looked up here too so that its target is visible
# in this directory (an imported target is visible only where it was found and below).
find_package(Eigen3 3.3 NO_MODULE QUIET)

# The library as a user's firmware gets it (its tests, tools and benchmarks stay off).
add_subdirectory(${RIDGELINE_ROOT} ridgeline EXCLUDE_FROM_ALL)

# Every public header alone with the cross compiler. Freestanding: the library promises to need
# nothing from a hosted C++ library. The sim/ headers use <cmath>, which newlib provides, and
# the calib/ headers Eigen, which builds for arm-none-eabi too, so no header is left out.
# Off for a core whose instruction set another build already covers (scripts/cross-check: the
# M7 shares ARMv7E-M with the M4F), as the Eigen-based calib/ headers are slow to compile.
option(RIDGELINE_FW_HEADER_CHECK "Compile every public header alone for this core" ON)
# The Eigen-based headers cost 1 to 10 s each with arm-none-eabi-g++ (about 45 s per standard
# alone). They have no code of their own for any core, so a build for a second core may check
# them together (tests/headers: RIDGELINE_HEADER_CHECK_GROUP_EIGEN) and still catch a fault of
# that core; scripts/cross-check checks them alone for the M4F and together for the M0+.
set(RIDGELINE_FW_HEADER_CHECK_GROUP_EIGEN "" CACHE STRING
    "Standards (17;20) in which the Eigen-based headers are checked in one translation unit")
if(RIDGELINE_FW_HEADER_CHECK)
  set(RIDGELINE_HEADER_CHECK_EXTRA_FLAGS -ffreestanding)
  set(RIDGELINE_HEADER_CHECK_EXCLUDE "")
  set(RIDGELINE_HEADER_CHECK_GROUP_EIGEN ${RIDGELINE_FW_HEADER_CHECK_GROUP_EIGEN})
  add_subdirectory(${RIDGELINE_ROOT}/tests/headers ridgeline_header_check)
endif()

# The host side (frame generator, host reference) with the host compiler, as its own project.
include(ExternalProject)
set(host_dir ${CMAKE_CURRENT_BINARY_DIR}/host)
set(frame_header ${host_dir}/generated/sim_frame.hpp)
set(host_profile ${host_dir}/host_profile.txt)
set(grid_byproducts)
if(RIDGELINE_FW_GRID_FIRMWARE)
  set(grid_frame_header ${host_dir}/generated/grid_frame.hpp)
  set(host_grid ${host_dir}/host_grid.txt)
  set(grid_byproducts ${grid_frame_header} ${host_grid})
endif()
ExternalProject_Add(ridgeline_fw_host
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/host
  BINARY_DIR ${host_dir}
  CMAKE_ARGS -DRIDGELINE_ROOT=${RIDGELINE_ROOT} -DCMAKE_BUILD_TYPE=Release
             -DCMAKE_CXX_COMPILER=${RIDGELINE_HOST_CXX} -DRIDGELINE_FW_GRID=${RIDGELINE_FW_GRID_FIRMWARE}
  INSTALL_COMMAND ""
  BUILD_ALWAYS ON  # its own build decides what is out of date (a changed header, say)
  BUILD_BYPRODUCTS ${frame_header} ${host_profile} ${grid_byproducts})

set(RIDGELINE_FW_WARNINGS -Wall -Wextra -Wpedantic -Werror)
set(generic_linker_script ${CMAKE_CURRENT_SOURCE_DIR}/cortex-m.ld)

# ridgeline_fw_image(<name> SOURCES ... [ENTRY <symbol>] [ON_REQUEST] [BOARD]): one bare-metal
# ELF, checked for heap and exception symbols as soon as it is linked. ON_REQUEST: not in the
# default build (and so no CTest check of it); built when named (scripts/bench-insn). BOARD: an
# image that runs under qemu, linked for the memory map of RIDGELINE_FW_QEMU_MACHINE's board
# (microbit.ld for the M0+); the others (size-only images) link with cortex-m.ld.
function(ridgeline_fw_image name)
  cmake_parse_arguments(ARG "ON_REQUEST;BOARD" "ENTRY" "SOURCES" ${ARGN})
  set(linker_script ${generic_linker_script})
  if(ARG_BOARD)
    set(linker_script ${board_linker_script})
  endif()
  if(ARG_ON_REQUEST)
    add_executable(${name} EXCLUDE_FROM_ALL ${ARG_SOURCES})
  else()
    add_executable(${name} ${ARG_SOURCES})
  endif()
  set_target_properties(${name} PROPERTIES SUFFIX .elf CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                                           CXX_EXTENSIONS OFF
                                           LINK_DEPENDS "${linker_script};${CMAKE_CURRENT_SOURCE_DIR}/cortex-m-sections.ld")
  target_link_libraries(${name} PRIVATE ridgeline::ridgeline)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${host_dir}/generated)
  target_compile_options(${name} PRIVATE ${RIDGELINE_FW_WARNINGS})
  # No crt0: startup.cpp is the start-up code (and the extractor-only image has none).
  # -L: where the linker script's INCLUDE finds cortex-m-sections.ld.
  target_link_options(${name} PRIVATE -nostartfiles -L ${CMAKE_CURRENT_SOURCE_DIR} -T ${linker_script}
                      -Wl,-Map=$<TARGET_FILE:${name}>.map)
  if(ARG_ENTRY)
    target_link_options(${name} PRIVATE -Wl,--entry=${ARG_ENTRY})
  endif()
  add_dependencies(${name} ridgeline_fw_host)
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DFILES=$<TARGET_FILE:${name}>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${name}>
    VERBATIM)
  if(ARG_ON_REQUEST)
    return()
  endif()
  add_test(NAME ${name}_no_heap
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DFILES=$<TARGET_FILE:${name}>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake)
  set_tests_properties(${name}_no_heap PROPERTIES LABELS "cross;noalloc")
endfunction()

ridgeline_fw_image(ridgeline_fw SOURCES startup.cpp main.cpp BOARD)
target_compile_definitions(ridgeline_fw PRIVATE RIDGELINE_FW_FRAME_BUFFER_ROWS=${RIDGELINE_FW_FRAME_BUFFER_ROWS})
ridgeline_fw_image(ridgeline_extractor_only SOURCES extractor_only.cpp ENTRY ridgeline_extract_lines)
# The same with the centre estimators of issue 12 compiled out (RIDGELINE_ENABLE_CENTRE_FIT 0).
ridgeline_fw_image(ridgeline_extractor_only_cog SOURCES extractor_only.cpp ENTRY ridgeline_extract_lines)
target_compile_definitions(ridgeline_extractor_only_cog PRIVATE RIDGELINE_ENABLE_CENTRE_FIT=0)
# One centre estimator alone (issue 12), for the size report: ridgeline_centre_<name>.elf.
foreach(centre IN ITEMS cog:0 peak:1 two:2 robust:3)
  string(REPLACE ":" ";" centre_pair ${centre})
  list(GET centre_pair 0 centre_name)
  list(GET centre_pair 1 centre_value)
  ridgeline_fw_image(ridgeline_centre_${centre_name} SOURCES centre_only.cpp ENTRY ridgeline_centre_region)
  target_compile_definitions(ridgeline_centre_${centre_name} PRIVATE RIDGELINE_FW_CENTRE=${centre_value})
endforeach()

# The substrate reflection's correction of a frame (correct_reflection, the fit beyond the
# moments' range), alone, for the size report.
ridgeline_fw_image(ridgeline_reflection_only SOURCES reflection_only.cpp ENTRY ridgeline_correct_frame)

# scripts/bench-insn: the extractor over the frame 0 and RIDGELINE_BENCH_FRAMES times; the
# difference of their instruction counts under qemu is the cost of the frames.
set(RIDGELINE_BENCH_FRAMES 8 CACHE STRING "Frames extracted by the instruction-count benchmark")
foreach(frames IN ITEMS 0 ${RIDGELINE_BENCH_FRAMES})
  ridgeline_fw_image(ridgeline_insn_bench_f${frames} SOURCES startup.cpp insn_bench.cpp BOARD)
  target_compile_definitions(ridgeline_insn_bench_f${frames} PRIVATE RIDGELINE_BENCH_FRAMES=${frames})
endforeach()

# The laser-grid detection of issue 14 (grid_format.hpp): the firmware that runs it on the
# embedded grid frame (RIDGELINE_FW_GRID_FIRMWARE), and the detection alone (all of it, FLM
# alone, RCM alone) for the size report.
if(RIDGELINE_FW_GRID_FIRMWARE)
  ridgeline_fw_image(ridgeline_grid_fw SOURCES startup.cpp grid_fw.cpp BOARD)
endif()
foreach(part IN ITEMS grid_only:3 grid_flm_only:1 grid_rcm_only:2)
  string(REPLACE ":" ";" part_pair ${part})
  list(GET part_pair 0 part_name)
  list(GET part_pair 1 part_value)
  ridgeline_fw_image(ridgeline_${part_name} SOURCES grid_only.cpp ENTRY ridgeline_detect_grid)
  target_compile_definitions(ridgeline_${part_name} PRIVATE RIDGELINE_FW_GRID_PART=${part_value})
endforeach()
# scripts/bench-insn's second table: the grid detection once (f0), then with N more runs of FLM,
# of RCM or of the topology. Only built on request (bench-insn names them); they embed the frame.
set(grid_bench_variants)
if(RIDGELINE_FW_GRID_FIRMWARE)
  set(grid_bench_variants f0:0:0:0 flm:${RIDGELINE_BENCH_FRAMES}:0:0 rcm:0:${RIDGELINE_BENCH_FRAMES}:0
                          topology:0:0:${RIDGELINE_BENCH_FRAMES})
endif()
foreach(variant IN LISTS grid_bench_variants)
  string(REPLACE ":" ";" v ${variant})
  list(GET v 0 v_name)
  list(GET v 1 v_flm)
  list(GET v 2 v_rcm)
  list(GET v 3 v_topology)
  ridgeline_fw_image(ridgeline_grid_insn_bench_${v_name} SOURCES startup.cpp grid_insn_bench.cpp ON_REQUEST BOARD)
  target_compile_definitions(ridgeline_grid_insn_bench_${v_name} PRIVATE RIDGELINE_GRID_BENCH_FLM=${v_flm}
                             RIDGELINE_GRID_BENCH_RCM=${v_rcm} RIDGELINE_GRID_BENCH_TOPOLOGY=${v_topology})
endforeach()

# The laser sweep's per-pixel stages of issue 15 alone, for the size report. Where the core has
# no FPU (the M0+) they must not call a soft-float helper: integer per pixel, as documented.
ridgeline_fw_image(ridgeline_sweep_only SOURCES sweep_only.cpp ENTRY ridgeline_sweep_pixels)
if(RIDGELINE_CORTEX_M_NAME STREQUAL "cortex-m0plus")
  add_custom_command(TARGET ridgeline_sweep_only POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DFILES=$<TARGET_FILE:ridgeline_sweep_only>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_soft_float.cmake
    VERBATIM)
  add_test(NAME ridgeline_sweep_only_no_soft_float
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DFILES=$<TARGET_FILE:ridgeline_sweep_only>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_soft_float.cmake)
  set_tests_properties(ridgeline_sweep_only_no_soft_float PROPERTIES LABELS cross)
  # The check must be able to fail: an object with a float multiply and a double division.
  add_library(ridgeline_fw_soft_float_canary OBJECT soft_float_canary.cpp)
  add_test(NAME firmware_no_soft_float_check_detects_float
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DFILES=$<TARGET_OBJECTS:ridgeline_fw_soft_float_canary>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_soft_float.cmake)
  set_tests_properties(firmware_no_soft_float_check_detects_float PROPERTIES LABELS cross WILL_FAIL TRUE)
endif()

# The check must be able to fail: an object that does use the heap and throws.
add_library(ridgeline_fw_heap_canary OBJECT heap_canary.cpp)
target_compile_options(ridgeline_fw_heap_canary PRIVATE -fexceptions)
add_test(NAME firmware_no_heap_check_detects_heap
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DFILES=$<TARGET_OBJECTS:ridgeline_fw_heap_canary>"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake)
set_tests_properties(firmware_no_heap_check_detects_heap PROPERTIES LABELS cross WILL_FAIL TRUE)

if(RIDGELINE_FW_QEMU_MACHINE)
  find_program(RIDGELINE_QEMU_SYSTEM_ARM qemu-system-arm REQUIRED)
  add_test(NAME firmware_profile
    COMMAND ${CMAKE_COMMAND} -DQEMU=${RIDGELINE_QEMU_SYSTEM_ARM}
            -DMACHINE=${RIDGELINE_FW_QEMU_MACHINE} -DELF=$<TARGET_FILE:ridgeline_fw>
            -DEXPECTED=${host_profile} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/firmware_profile.txt
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare.cmake)
  set_tests_properties(firmware_profile PROPERTIES LABELS cross TIMEOUT 180)
endif()
if(RIDGELINE_FW_QEMU_MACHINE AND RIDGELINE_FW_GRID_FIRMWARE)
  add_test(NAME firmware_grid
    COMMAND ${CMAKE_COMMAND} -DQEMU=${RIDGELINE_QEMU_SYSTEM_ARM}
            -DMACHINE=${RIDGELINE_FW_QEMU_MACHINE} -DELF=$<TARGET_FILE:ridgeline_grid_fw>
            -DEXPECTED=${host_grid} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/firmware_grid.txt
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_and_compare_grid.cmake)
  set_tests_properties(firmware_grid PROPERTIES LABELS cross TIMEOUT 120)
endif()

# The PlatformIO package for a board: the files library.json exports, and only those, build a
# Cortex-M consumer with this toolchain (PlatformIO itself cannot be installed here).
# One core is enough for this (scripts/cross-check: the M4F); it compiles every header at once.
option(RIDGELINE_FW_PACKAGE_CHECK "Build the library.json consumer for this core" ON)
find_package(Python3 COMPONENTS Interpreter)
if(RIDGELINE_FW_PACKAGE_CHECK AND Python3_Interpreter_FOUND)
  string(JOIN " " cortex_m_flags ${RIDGELINE_CORTEX_M_FLAGS})
  get_directory_property(ridgeline_version DIRECTORY ${RIDGELINE_ROOT} DEFINITION PROJECT_VERSION)
  # The calib/ headers need Eigen, which a PlatformIO project would get through lib_deps.
  set(dependency_includes)
  if(TARGET Eigen3::Eigen)
    get_target_property(eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
    foreach(d IN LISTS eigen_dirs)
      list(APPEND dependency_includes "--dependency-include=${d}")
    endforeach()
  endif()
  add_test(NAME firmware_library_json_consumer
    COMMAND Python3::Interpreter ${RIDGELINE_ROOT}/tests/package/check_library_json.py
      --root ${RIDGELINE_ROOT} --version ${ridgeline_version}
      --cross-cxx ${CMAKE_CXX_COMPILER} "--cross-flags=${cortex_m_flags}" ${dependency_includes}
      --work ${CMAKE_CURRENT_BINARY_DIR}/library_json_check)
  set_tests_properties(firmware_library_json_consumer PROPERTIES LABELS "cross;package" TIMEOUT 120)
endif()
