find_package(doctest REQUIRED)

set(RIDGELINE_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
include(${PROJECT_SOURCE_DIR}/cmake/RidgelineTesting.cmake)

ridgeline_collect_test_sources(RIDGELINE_TEST_SOURCES)
# The calibration tests (tests/calib/, the laser-grid and stereo tests tests/grid/ and tests/stereo/,
# the laser-sweep and photometric tests tests/sweep/, tests/photometric/ and tests/fusion/, and
# those of the calibration-scene, scan, grid and sweep simulators, sim/calib_*_test.cpp,
# sim/scan_*_test.cpp, sim/grid_*_test.cpp and sim/sweep_*_test.cpp) need Eigen
# (ridgeline::calib) and form an executable of their own; without Eigen they are left out.
set(RIDGELINE_CALIB_TEST_SOURCES ${RIDGELINE_TEST_SOURCES})
list(FILTER RIDGELINE_CALIB_TEST_SOURCES INCLUDE REGEX "/calib/|/grid/|/stereo/|/sweep/|/photometric/|/fusion/|/(calib|scan|grid|stereo|sweep)_[a-z_]*_test\\.cpp$")
list(REMOVE_ITEM RIDGELINE_TEST_SOURCES ${RIDGELINE_CALIB_TEST_SOURCES})
if(NOT TARGET ridgeline::calib AND RIDGELINE_CALIB_TEST_SOURCES)
  message(STATUS "ridgeline: no Eigen3, so the calib tests are left out: ${RIDGELINE_CALIB_TEST_SOURCES}")
endif()

# The same unit tests in three builds, each as unity translation units of up to 19 test files
# (two for today's 37: doctest and the headers are parsed, and their templates instantiated, once
# per batch instead of once per file; each test file keeps its names in a namespace of its own
# so that the batches build). All 37 in one: 78 s of CPU at -O3 and 114 s under the sanitizers,
# against 110 s and 177 s in batches of 8.
# 1. As they are.
ridgeline_add_doctest_executable(ridgeline_tests
  SOURCES ${RIDGELINE_TEST_SOURCES}
  LABELS unit)

# 2. As firmware builds it: without exceptions and RTTI, and with the SIMD paths off
#    (RIDGELINE_ENABLE_SIMD=0: the scalar paths, which the Cortex-M runs and which are the
#    definition the SSE2 and NEON paths are tested against); doctest's assertions still all run.
#    core/simd_path_test.cpp checks that this build really takes the scalar path.
ridgeline_add_doctest_executable(ridgeline_tests_noexcept
  SOURCES ${RIDGELINE_TEST_SOURCES}
  COMPILE_OPTIONS -fno-exceptions -fno-rtti
  DEFINITIONS DOCTEST_CONFIG_NO_EXCEPTIONS_BUT_WITH_ALL_ASSERTS RIDGELINE_ENABLE_SIMD=0
              RIDGELINE_TEST_EXPECT_SCALAR=1
  LABELS unit)

# 3. Under AddressSanitizer and UndefinedBehaviorSanitizer; any report fails the run.
# -O1: the sanitizers find the same faults, and the build is several times faster than at -O3
# (the calibration tests' unity translation unit: 206 s at -O3).
set(RIDGELINE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                             -fno-sanitize-recover=all -O1)
ridgeline_add_doctest_executable(ridgeline_tests_asan
  SOURCES ${RIDGELINE_TEST_SOURCES}
  COMPILE_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LINK_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LABELS unit sanitizer)
set_tests_properties(ridgeline_tests_asan PROPERTIES
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")
foreach(t ridgeline_tests ridgeline_tests_noexcept ridgeline_tests_asan)
  set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 19)
endforeach()
# doctest_main.cpp stays out of the unity files (it holds doctest's implementation).
set_source_files_properties(${RIDGELINE_TESTS_DIR}/doctest_main.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# The calibration tests: with EIGEN_NO_MALLOC in every translation unit (one definition for the
# whole program), so any heap use by Eigen aborts the test. Built as unity translation units
# of up to 19 test files (two for today's 37): Eigen and the calibration templates then cost
# their compile time once instead of once per test file (about 15 s each at -O2). Measured on
# the 37 files: 241 s of CPU at -O3 in batches of 6, 187 s in two, 164 s in one (which needs
# 4.2 GB and leaves one core idle); under the sanitizers 326 s in batches of 6, 196 s in one.
# Two builds, which cost most of the suite's build time:
# 1. optimised, as firmware builds it (without exceptions and RTTI);
# 2. under the sanitizers, with exceptions as the host tools build it.
if(TARGET ridgeline::calib AND RIDGELINE_CALIB_TEST_SOURCES)
  ridgeline_add_doctest_executable(ridgeline_calib_tests
    SOURCES ${RIDGELINE_CALIB_TEST_SOURCES}
    COMPILE_OPTIONS -fno-exceptions -fno-rtti
    DEFINITIONS DOCTEST_CONFIG_NO_EXCEPTIONS_BUT_WITH_ALL_ASSERTS
    LABELS unit calib)
  # Under the sanitizers, without the two sweeps' files and the six heaviest whole-scene cases
  # (whole simulated scans, board sweeps and random-rig scene sweeps: 85 of its 145 s in CI, the
  # suite's longest test) that the optimised suite runs in full: the same functions run under
  # the sanitizers in the other cases of the same files, on smaller scenes.
  set(RIDGELINE_CALIB_ASAN_TEST_SOURCES ${RIDGELINE_CALIB_TEST_SOURCES})
  list(FILTER RIDGELINE_CALIB_ASAN_TEST_SOURCES EXCLUDE REGEX "/(calib_sweep|scan_transparent)_test\\.cpp$")
  set(RIDGELINE_CALIB_ASAN_EXCLUDE
      "*at the profiler-resolution scene the issue's goals hold*"
      "*the transparent bead's reflection: whole region*"
      "*sweep over sensors, boards and free poses*"
      "*simulator scenes at random rigs: every clean crossing found*"
      "*random rigs and scenes give the truth's points*"
      "*dropped frames and dropped column runs are bridged*")
  string(REPLACE ";" "," RIDGELINE_CALIB_ASAN_EXCLUDE "${RIDGELINE_CALIB_ASAN_EXCLUDE}")
  # UBSan's pointer checks (vptr, pointer-overflow, alignment, null, object-size) instrument
  # every step of Eigen's expression templates: without them a unity file of these tests
  # compiles in 57 s instead of 96 s (the suite's build, 450 s of CPU, is the longest of CI's).
  # ASan still catches a bad access itself, and the integer checks (signed overflow, shifts,
  # division, bounds, enums, bool) stay; the other suites keep every check.
  set(RIDGELINE_CALIB_SANITIZE_FLAGS ${RIDGELINE_SANITIZE_FLAGS}
      -fno-sanitize=vptr,pointer-overflow,alignment,null,object-size)
  ridgeline_add_doctest_executable(ridgeline_calib_tests_asan
    SOURCES ${RIDGELINE_CALIB_ASAN_TEST_SOURCES}
    COMPILE_OPTIONS ${RIDGELINE_CALIB_SANITIZE_FLAGS}
    LINK_OPTIONS ${RIDGELINE_CALIB_SANITIZE_FLAGS}
    LABELS unit calib sanitizer
    TEST_ARGS "--test-case-exclude=${RIDGELINE_CALIB_ASAN_EXCLUDE}")
  # COST: the longest tests start first (a clean clone has no timing record of its own).
  set_tests_properties(ridgeline_calib_tests_asan PROPERTIES COST 70
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")
  foreach(t ridgeline_calib_tests ridgeline_calib_tests_asan)
    target_link_libraries(${t} PRIVATE ridgeline::calib)
    target_compile_definitions(${t} PRIVATE EIGEN_NO_MALLOC)
    set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 19)
  endforeach()
  set_tests_properties(ridgeline_calib_tests PROPERTIES COST 35)

  # The sweeps (calib/calib_sweep_test.cpp, issue 11 item 5; sim/scan_transparent_test.cpp,
  # issue 12): in the optimised suite above small (3 random sensors per method, 2 transparent
  # scans; the sanitized suite leaves both files out); here the optimised
  # suite's own binary runs them in full (tests/sweep_mode.hpp: 200 sensors per method over the
  # full ranges, 16 transparent scans; about 2.5 minutes of CPU at -O3), in optimised builds
  # only (at -O1 under the sanitizers a calibration is ~20x slower), with no build of its own.
  # Its own label, so `ctest -LE sweep` leaves it out. RIDGELINE_CALIB_SWEEP_GOALS (on by
  # default) asserts the goals: no result beyond 2x without a warning that says why, no solver
  # failure, median <= 1.2 and worst <= 2 over the results returned without a warning.
  option(RIDGELINE_CALIB_SWEEP_GOALS "Assert the calibration sweep's goals (unwarned ratio <= 2, median <= 1.2)" ON)
  if(CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
    set(sweep_environment RIDGELINE_SWEEP_FULL=1)
    if(RIDGELINE_CALIB_SWEEP_GOALS)
      list(APPEND sweep_environment RIDGELINE_SWEEP_GOALS=1)
    endif()
    add_test(NAME ridgeline_calib_sweep_tests
      COMMAND ridgeline_calib_tests "--source-file=*calib_sweep_test.cpp,*scan_transparent_test.cpp")
    set_tests_properties(ridgeline_calib_sweep_tests PROPERTIES
      ENVIRONMENT "${sweep_environment}" LABELS "calib;sweep" COST 35)
  elseif(RIDGELINE_CALIB_SWEEP_GOALS)
    message(WARNING "ridgeline: RIDGELINE_CALIB_SWEEP_GOALS needs CMAKE_BUILD_TYPE Release or RelWithDebInfo "
                    "(the full sweep runs only there)")
  endif()
endif()

# Every public header compiles alone (C++17 and C++20); a broken header fails the build. Here
# the Eigen-based ones (1..10 s each, most of the checks' time) are checked alone in C++17 and
# together in C++20: the Cortex-M4F build of scripts/cross-check checks each of them alone in
# both standards, with -ffreestanding; scripts/test, which runs it after the host suite, checks
# them together in both standards here (-DRIDGELINE_HEADER_CHECK_GROUP_EIGEN="17;20").
if(NOT DEFINED RIDGELINE_HEADER_CHECK_GROUP_EIGEN)
  set(RIDGELINE_HEADER_CHECK_GROUP_EIGEN 20)
endif()
add_subdirectory(headers)

# No heap use: global operator new and malloc are replaced and counted.
add_subdirectory(noalloc)

# The wire protocol's libFuzzer targets (clang with -fsanitize=fuzzer only; CTest label fuzz;
# scripts/fuzz builds and runs them).
if(RIDGELINE_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# The installed CMake package and the PlatformIO manifest.
add_subdirectory(package)

# The Linux port layer's tests (real pseudo-terminals, loopback sockets; kernel drivers in a VM).
if(TARGET ridgeline_port_linux AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/port/CMakeLists.txt)
  add_subdirectory(port)
endif()

# The head firmware end to end (firmware/linux, added before tests/ when the port layer and
# Eigen are there).
if(TARGET ridgeline_head AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/firmware/CMakeLists.txt)
  add_subdirectory(firmware)
endif()

# The host tools' tests (the io library, io/, and the ridgeline program, tools/).
if(RIDGELINE_BUILD_TOOLS AND EXISTS ${PROJECT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()
