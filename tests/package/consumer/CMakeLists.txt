# A project that uses ridgeline the way a user would, in one of two ways:
#   find_package:      -DCMAKE_PREFIX_PATH=<install prefix> [-DRIDGELINE_EXPECTED_DIR=<dir>]
#   add_subdirectory:  -DRIDGELINE_SOURCE_DIR=<ridgeline checkout>
# Built by tests/package/package_test.cmake.
cmake_minimum_required(VERSION 3.16)
project(ridgeline_consumer LANGUAGES CXX)

if(RIDGELINE_SOURCE_DIR)
  add_subdirectory(${RIDGELINE_SOURCE_DIR} ridgeline)
  # As a subproject ridgeline must not build its tests, tools or benchmarks.
  if(TARGET ridgeline_tests OR RIDGELINE_BUILD_TESTS OR RIDGELINE_BUILD_TOOLS OR RIDGELINE_BUILD_BENCHMARKS)
    message(FATAL_ERROR "ridgeline built its tests/tools/benchmarks as a subproject")
  endif()
else()
  find_package(ridgeline 0.1 REQUIRED CONFIG)
  message(STATUS "ridgeline ${ridgeline_VERSION} from ${ridgeline_DIR}")
  if(RIDGELINE_EXPECTED_DIR)
    get_filename_component(found "${ridgeline_DIR}" REALPATH)
    get_filename_component(expected "${RIDGELINE_EXPECTED_DIR}" REALPATH)
    if(NOT found STREQUAL expected)
      message(FATAL_ERROR "found ridgeline in ${found}, expected the test install in ${expected}")
    endif()
  endif()
endif()

# No CMAKE_CXX_STANDARD here: C++17 must come from the ridgeline::ridgeline target.
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ridgeline::ridgeline)
target_compile_options(consumer PRIVATE -Wall -Wextra -pedantic-errors -Werror)
