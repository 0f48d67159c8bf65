# Helpers shared by the test targets. Included from tests/CMakeLists.txt.

# The stages of the pipeline that have unit tests: tests/<stage>/*_test.cpp joins the suite.
# A stage without a folder (yet) simply contributes nothing.
set(RIDGELINE_TEST_STAGES core extract sim calib depth measure proto grid stereo sweep photometric fusion)

# A local escape hatch while a test is being written: a regex of test files to leave out,
# e.g. -DRIDGELINE_TEST_EXCLUDE=extract/foo_test. Empty (everything) by default and in CI.
set(RIDGELINE_TEST_EXCLUDE "" CACHE STRING "Regex of tests/<stage>/*_test.cpp files to leave out")

# Under an emulator (a cross build with CMAKE_CROSSCOMPILING_EMULATOR, e.g. qemu-aarch64) a
# wall-clock test measures the emulator, not the code: such test cases are left out there, by
# doctest name pattern (comma separated). Every other test case runs as on the host.
set(RIDGELINE_EMULATED_TEST_EXCLUDE "*renders well under a second*" CACHE STRING
    "doctest --test-case-exclude patterns for test executables run under an emulator")

# Warnings every test target compiles with.
set(RIDGELINE_TEST_WARNINGS -Wall -Wextra -Wpedantic -Werror)
# The float fits of the extraction (centre_estimator two and robust) must give the line and the
# column extractors the same bits, which the tests check; a fused multiply-add contracted in one
# inlined copy and not in the other (GCC's default on AArch64) would break that. So the tests
# build without contraction (docs/extraction.md, "Known limits").
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  list(APPEND RIDGELINE_TEST_WARNINGS -ffp-contract=off)
endif()

# ridgeline_collect_test_sources(<out-var>): the one place that says which files are unit tests.
function(ridgeline_collect_test_sources out_var)
  set(patterns)
  foreach(stage IN LISTS RIDGELINE_TEST_STAGES)
    list(APPEND patterns ${RIDGELINE_TESTS_DIR}/${stage}/*_test.cpp)
  endforeach()
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${patterns})
  if(RIDGELINE_TEST_EXCLUDE)
    set(left_out ${sources})
    list(FILTER left_out INCLUDE REGEX "${RIDGELINE_TEST_EXCLUDE}")
    list(FILTER sources EXCLUDE REGEX "${RIDGELINE_TEST_EXCLUDE}")
    message(WARNING "RIDGELINE_TEST_EXCLUDE leaves out: ${left_out}")
  endif()
  list(SORT sources)
  set(${out_var} ${sources} PARENT_SCOPE)
endfunction()

# ridgeline_add_doctest_executable(<name> SOURCES ... [COMPILE_OPTIONS ...] [LINK_OPTIONS ...]
#                                  [DEFINITIONS ...] [LABELS ...] [TEST_ARGS ...])
# One doctest executable (with the shared main), registered with CTest under the same name
# (run with TEST_ARGS, e.g. a doctest filter).
function(ridgeline_add_doctest_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;COMPILE_OPTIONS;LINK_OPTIONS;DEFINITIONS;LABELS;TEST_ARGS" ${ARGN})
  add_executable(${name} ${RIDGELINE_TESTS_DIR}/doctest_main.cpp ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ridgeline::ridgeline doctest::doctest)
  target_compile_options(${name} PRIVATE ${RIDGELINE_TEST_WARNINGS} ${ARG_COMPILE_OPTIONS})
  target_compile_definitions(${name} PRIVATE ${ARG_DEFINITIONS})
  target_link_options(${name} PRIVATE ${ARG_LINK_OPTIONS})
  if(CMAKE_CROSSCOMPILING_EMULATOR AND RIDGELINE_EMULATED_TEST_EXCLUDE)
    add_test(NAME ${name} COMMAND ${name} "--test-case-exclude=${RIDGELINE_EMULATED_TEST_EXCLUDE}")
  else()
    add_test(NAME ${name} COMMAND ${name} ${ARG_TEST_ARGS})
  endif()
  if(ARG_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()
