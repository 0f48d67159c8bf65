find_package(doctest REQUIRED)

set(RIDGELINE_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
include(${PROJECT_SOURCE_DIR}/cmake/RidgelineTesting.cmake)

ridgeline_collect_test_sources(RIDGELINE_TEST_SOURCES)
# The calibration tests need Eigen (ridgeline::calib); without it they are left out.
if(NOT TARGET ridgeline::calib)
  set(left_out ${RIDGELINE_TEST_SOURCES})
  list(FILTER left_out INCLUDE REGEX "/calib/")
  list(FILTER RIDGELINE_TEST_SOURCES EXCLUDE REGEX "/calib/")
  if(left_out)
    message(STATUS "ridgeline: no Eigen3, so the calib tests are left out: ${left_out}")
  endif()
endif()

# The same unit tests in three builds.
# 1. As they are.
ridgeline_add_doctest_executable(ridgeline_tests
  SOURCES ${RIDGELINE_TEST_SOURCES}
  LABELS unit)

# 2. Without exceptions and RTTI, as firmware builds it; doctest's assertions still all run.
ridgeline_add_doctest_executable(ridgeline_tests_noexcept
  SOURCES ${RIDGELINE_TEST_SOURCES}
  COMPILE_OPTIONS -fno-exceptions -fno-rtti
  DEFINITIONS DOCTEST_CONFIG_NO_EXCEPTIONS_BUT_WITH_ALL_ASSERTS
  LABELS unit)

# 3. Under AddressSanitizer and UndefinedBehaviorSanitizer; any report fails the run.
set(RIDGELINE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                             -fno-sanitize-recover=all)
ridgeline_add_doctest_executable(ridgeline_tests_asan
  SOURCES ${RIDGELINE_TEST_SOURCES}
  COMPILE_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LINK_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LABELS unit sanitizer)
set_tests_properties(ridgeline_tests_asan PROPERTIES
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")

# Eigen for the calibration tests, with EIGEN_NO_MALLOC in every translation unit of the test
# executables (one definition for the whole program): any heap use by Eigen aborts the test.
if(TARGET ridgeline::calib)
  foreach(t ridgeline_tests ridgeline_tests_noexcept ridgeline_tests_asan)
    target_link_libraries(${t} PRIVATE ridgeline::calib)
    target_compile_definitions(${t} PRIVATE EIGEN_NO_MALLOC)
  endforeach()
endif()

# Every public header compiles alone (C++17 and C++20); a broken header fails the build.
add_subdirectory(headers)

# No heap use: global operator new and malloc are replaced and counted.
add_subdirectory(noalloc)

# The installed CMake package and the PlatformIO manifest.
add_subdirectory(package)

# The host tools' tests (tools/: the ridgeline_host library and the ridgeline program).
if(RIDGELINE_BUILD_TOOLS AND EXISTS ${PROJECT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()
