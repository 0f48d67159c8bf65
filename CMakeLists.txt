cmake_minimum_required(VERSION 3.16)
project(ridgeline VERSION 0.1.0 DESCRIPTION "Allocation-free laser line-scan core" LANGUAGES CXX)

include(GNUInstallDirs)

# The core: header-only, C++17.
add_library(ridgeline INTERFACE)
add_library(ridgeline::ridgeline ALIAS ridgeline)
target_include_directories(ridgeline INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ridgeline INTERFACE cxx_std_17)

option(RIDGELINE_BUILD_TESTS "Build the doctest suite" ${PROJECT_IS_TOP_LEVEL})
option(RIDGELINE_BUILD_TOOLS "Build the host tools" ${PROJECT_IS_TOP_LEVEL})
option(RIDGELINE_BUILD_BENCHMARKS "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})

if(RIDGELINE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
