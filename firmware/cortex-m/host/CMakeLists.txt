# The firmware's host side, built with the host compiler as an external project of the
# firmware build (firmware/cortex-m/CMakeLists.txt): renders the embedded frame (sim_frame.hpp)
# and computes the reference profile (host_profile.txt) from it; renders the embedded laser-grid
# frame (grid_frame.hpp, with the Eigen-based simulator) and computes the grid detection's
# reference results (host_grid.txt) from it.
cmake_minimum_required(VERSION 3.16)
project(ridgeline_firmware_host LANGUAGES CXX)

set(RIDGELINE_ROOT "" CACHE PATH "The ridgeline checkout")
set(RIDGELINE_FW_SCENARIO halo_glints CACHE STRING "Scenario of the embedded frame")
set(RIDGELINE_FW_FRAME_SIZE 256 128 CACHE STRING "Width and height of the embedded frame, px")
set(RIDGELINE_FW_SEED 2024 CACHE STRING "Seed of the embedded frame")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_executable(ridgeline_fw_frame_gen frame_gen.cpp)
target_include_directories(ridgeline_fw_frame_gen PRIVATE ${RIDGELINE_ROOT}/include)
target_compile_options(ridgeline_fw_frame_gen PRIVATE -Wall -Wextra -Werror)

set(frame_header ${CMAKE_CURRENT_BINARY_DIR}/generated/sim_frame.hpp)
add_custom_command(OUTPUT ${frame_header}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ridgeline_fw_frame_gen ${frame_header} ${RIDGELINE_FW_SCENARIO} ${RIDGELINE_FW_FRAME_SIZE}
          ${RIDGELINE_FW_SEED}
  DEPENDS ridgeline_fw_frame_gen
  COMMENT "Rendering the firmware's frame (${RIDGELINE_FW_SCENARIO})")
add_custom_target(ridgeline_fw_frame ALL DEPENDS ${frame_header})

add_executable(ridgeline_fw_host_reference host_reference.cpp ${frame_header})
target_include_directories(ridgeline_fw_host_reference PRIVATE
  ${RIDGELINE_ROOT}/include ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(ridgeline_fw_host_reference PRIVATE -Wall -Wextra -Werror)

set(host_profile ${CMAKE_CURRENT_BINARY_DIR}/host_profile.txt)
add_custom_command(OUTPUT ${host_profile}
  COMMAND ridgeline_fw_host_reference > ${host_profile}
  DEPENDS ridgeline_fw_host_reference
  COMMENT "Host reference profile of the firmware's frame")
add_custom_target(ridgeline_fw_host_profile ALL DEPENDS ${host_profile})

# The laser-grid frame (issue 14) and the grid detection's reference results (only for a
# firmware build that runs the grid firmware: RIDGELINE_FW_GRID_FIRMWARE there).
option(RIDGELINE_FW_GRID "Render the grid frame and compute the grid reference" ON)
if(NOT RIDGELINE_FW_GRID)
  return()
endif()
set(RIDGELINE_FW_GRID_SURFACE sphere CACHE STRING "Surface of the embedded grid frame (sim/grid_scene.hpp)")
set(RIDGELINE_FW_GRID_SEED 14 CACHE STRING "Noise seed of the embedded grid frame")
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
add_executable(ridgeline_fw_grid_frame_gen grid_frame_gen.cpp)
target_include_directories(ridgeline_fw_grid_frame_gen PRIVATE ${RIDGELINE_ROOT}/include)
target_link_libraries(ridgeline_fw_grid_frame_gen PRIVATE Eigen3::Eigen)
target_compile_options(ridgeline_fw_grid_frame_gen PRIVATE -Wall -Wextra -Werror)

set(grid_frame_header ${CMAKE_CURRENT_BINARY_DIR}/generated/grid_frame.hpp)
add_custom_command(OUTPUT ${grid_frame_header}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ridgeline_fw_grid_frame_gen ${grid_frame_header} ${RIDGELINE_FW_GRID_SURFACE} ${RIDGELINE_FW_GRID_SEED}
  DEPENDS ridgeline_fw_grid_frame_gen
  COMMENT "Rendering the grid firmware's frame (${RIDGELINE_FW_GRID_SURFACE})")
add_custom_target(ridgeline_fw_grid_frame ALL DEPENDS ${grid_frame_header})

add_executable(ridgeline_fw_grid_host_reference grid_host_reference.cpp ${grid_frame_header})
target_include_directories(ridgeline_fw_grid_host_reference PRIVATE
  ${RIDGELINE_ROOT}/include ${CMAKE_CURRENT_SOURCE_DIR}/.. ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_options(ridgeline_fw_grid_host_reference PRIVATE -Wall -Wextra -Werror -fno-exceptions -fno-rtti)

set(host_grid ${CMAKE_CURRENT_BINARY_DIR}/host_grid.txt)
add_custom_command(OUTPUT ${host_grid}
  COMMAND ridgeline_fw_grid_host_reference > ${host_grid}
  DEPENDS ridgeline_fw_grid_host_reference
  COMMENT "Host reference of the grid firmware's detection")
add_custom_target(ridgeline_fw_host_grid ALL DEPENDS ${host_grid})
