cmake_minimum_required(VERSION 3.16)
project(ridgeline VERSION 0.1.0 DESCRIPTION "Allocation-free laser line-scan core" LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# PROJECT_IS_TOP_LEVEL needs CMake 3.21; this works on 3.16 too.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(RIDGELINE_IS_TOP_LEVEL ON)
else()
  set(RIDGELINE_IS_TOP_LEVEL OFF)
endif()

option(RIDGELINE_BUILD_TESTS "Build the doctest suite and the build checks" ${RIDGELINE_IS_TOP_LEVEL})
option(RIDGELINE_BUILD_TOOLS "Build the host tools" ${RIDGELINE_IS_TOP_LEVEL})
option(RIDGELINE_BUILD_FUZZ "Build the libFuzzer targets of the wire protocol (clang only)" OFF)
option(RIDGELINE_BUILD_BENCHMARKS "Build the benchmarks" ${RIDGELINE_IS_TOP_LEVEL})
option(RIDGELINE_INSTALL "Generate the install rules and the CMake package" ${RIDGELINE_IS_TOP_LEVEL})

# The core: header-only, C++17.
add_library(ridgeline INTERFACE)
add_library(ridgeline::ridgeline ALIAS ridgeline)
set_target_properties(ridgeline PROPERTIES EXPORT_NAME ridgeline)
target_include_directories(ridgeline INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ridgeline INTERFACE cxx_std_17)

# Calibration (include/ridgeline/calib/): the same headers plus Eigen (fixed-size types only).
# Optional: without Eigen 3.3+ there is no ridgeline::calib and the Eigen headers are left out
# of the header checks and tests.
find_package(Eigen3 3.3 NO_MODULE)
if(TARGET Eigen3::Eigen)
  add_library(ridgeline_calib INTERFACE)
  add_library(ridgeline::calib ALIAS ridgeline_calib)
  set_target_properties(ridgeline_calib PROPERTIES EXPORT_NAME calib)
  target_link_libraries(ridgeline_calib INTERFACE ridgeline::ridgeline Eigen3::Eigen)
else()
  message(STATUS "ridgeline: Eigen3 3.3+ not found, so no ridgeline::calib target")
endif()

if(RIDGELINE_INSTALL)
  # Header-only, so the package files are architecture independent and go under share/.
  set(RIDGELINE_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/cmake/ridgeline"
      CACHE STRING "Where ridgelineConfig.cmake is installed, relative to the prefix")
  # One component, so that tests/package can install exactly the library whatever else
  # (tools, benchmarks) adds install rules of its own.
  set(RIDGELINE_INSTALL_COMPONENT ridgeline_development)

  install(TARGETS ridgeline EXPORT ridgelineTargets COMPONENT ${RIDGELINE_INSTALL_COMPONENT})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          COMPONENT ${RIDGELINE_INSTALL_COMPONENT} FILES_MATCHING PATTERN "*.hpp")
  install(EXPORT ridgelineTargets NAMESPACE ridgeline:: DESTINATION ${RIDGELINE_CMAKE_INSTALL_DIR}
          COMPONENT ${RIDGELINE_INSTALL_COMPONENT})
  # ridgeline::calib in its own export file, so that the package needs Eigen only for it
  # (ridgelineConfig.cmake looks for Eigen3 only when this file exists).
  if(TARGET ridgeline_calib)
    install(TARGETS ridgeline_calib EXPORT ridgelineCalibTargets COMPONENT ${RIDGELINE_INSTALL_COMPONENT})
    install(EXPORT ridgelineCalibTargets NAMESPACE ridgeline:: DESTINATION ${RIDGELINE_CMAKE_INSTALL_DIR}
            COMPONENT ${RIDGELINE_INSTALL_COMPONENT})
  endif()

  configure_package_config_file(cmake/ridgelineConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/ridgelineConfig.cmake
    INSTALL_DESTINATION ${RIDGELINE_CMAKE_INSTALL_DIR})
  # Before 1.0 a minor version may break the interface, so only the same minor is compatible.
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ridgelineConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ridgelineConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/ridgelineConfigVersion.cmake
          DESTINATION ${RIDGELINE_CMAKE_INSTALL_DIR} COMPONENT ${RIDGELINE_INSTALL_COMPONENT})
endif()

# The Linux port layer (port/linux: V4L2, GPIO, UART, TCP), before the tests that use it.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  set(RIDGELINE_PORT_DEFAULT ${RIDGELINE_IS_TOP_LEVEL})
else()
  set(RIDGELINE_PORT_DEFAULT OFF)
endif()
option(RIDGELINE_BUILD_PORT "Build the Linux port layer (port/linux)" ${RIDGELINE_PORT_DEFAULT})

# The host library (io/: ridgeline::io): the file formats (PGM, CSV, depth maps, calibration
# file) and io::outcome, the host's error shape, for the tools, the port layer and the Linux
# head; host code, so not in a bare-metal build (tools and port both off).
if((RIDGELINE_BUILD_TOOLS OR RIDGELINE_BUILD_PORT) AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/io/CMakeLists.txt)
  add_subdirectory(io)
endif()
# The host processing library (host/: ridgeline::host, normal integration with FFTW), on io.
if(TARGET ridgeline_io AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/host/CMakeLists.txt)
  add_subdirectory(host)
endif()
if(RIDGELINE_BUILD_PORT AND TARGET ridgeline_io AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/port/linux/CMakeLists.txt)
  add_subdirectory(port/linux)
endif()

# The Linux head firmware (firmware/linux: ridgeline-head), on the port layer, the calibration
# and the io library.
if(TARGET ridgeline_port_linux AND TARGET ridgeline::calib AND TARGET ridgeline_io)
  add_subdirectory(firmware/linux)
endif()

if(RIDGELINE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(RIDGELINE_BUILD_TOOLS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/CMakeLists.txt)
  add_subdirectory(tools)
endif()

if(RIDGELINE_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()

option(RIDGELINE_BUILD_EXAMPLES "Build the examples" ${RIDGELINE_IS_TOP_LEVEL})
if(RIDGELINE_BUILD_EXAMPLES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()
