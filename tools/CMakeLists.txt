# Host tools: the `ridgeline` command-line program, on the io library (io/: ridgeline::io, the
# file formats). Host code: the full C++17 standard library is allowed here, unlike in include/.

set(RIDGELINE_TOOL_WARNINGS -Wall -Wextra -Wpedantic -Werror)

add_executable(ridgeline_cli
  ridgeline/main.cpp
  ridgeline/cli.cpp
  ridgeline/methods.cpp
  ridgeline/scenes.cpp
  ridgeline/extract_cmd.cpp
  ridgeline/simulate_cmd.cpp
  ridgeline/demo_cmd.cpp
  ridgeline/calib_cmds.cpp
  ridgeline/volume_cmd.cpp
  ridgeline/scan_cmd.cpp
  ridgeline/receive_cmd.cpp
  ridgeline/grid_cmd.cpp)
# Issue 14: stereo-calibrate and stereo-board-pairs (status 2 without Eigen, as calibrate).
target_sources(ridgeline_cli PRIVATE ridgeline/stereo_calib_cmd.cpp)
# Issue 15: photometric (status 2 without Eigen).
target_sources(ridgeline_cli PRIVATE ridgeline/photometric_cmd.cpp)
# Issue 15: separate (laser separation of a sweep's colour frames).
target_sources(ridgeline_cli PRIVATE ridgeline/separate_cmd.cpp)
# Issue 15: sweep-calibrate and simulate-sweep-boards (status 2 without Eigen, as calibrate).
target_sources(ridgeline_cli PRIVATE ridgeline/sweep_calib_cmd.cpp)
# Issue 15: simulate-sweep (status 2 without Eigen).
target_sources(ridgeline_cli PRIVATE ridgeline/sweep_sim_cmd.cpp)
set_target_properties(ridgeline_cli PROPERTIES OUTPUT_NAME ridgeline)
target_link_libraries(ridgeline_cli PRIVATE ridgeline::io)
target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_VERSION="${PROJECT_VERSION}")
target_compile_options(ridgeline_cli PRIVATE ${RIDGELINE_TOOL_WARNINGS})

# The calibration file (JSON and flash blob, in ridgeline::io only with Eigen) and the
# calibrate / map / simulate --calib commands need Eigen: only with ridgeline::calib. Without it
# those commands exit with status 2 ("not available in this build").
if(TARGET ridgeline::calib)
  target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_HAS_CALIB=1)
endif()

# `ridgeline receive` talks to a head through the port layer's tcp_client and uart; without
# it the command says "not available".
if(TARGET ridgeline_port_linux)
  target_link_libraries(ridgeline_cli PRIVATE ridgeline_port_linux)
  target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_HAS_PORT=1)
endif()

# Issue 15: `ridgeline fuse` (the whole laser-sweep chain) on the host library (FFTW); without
# ridgeline::host the command says it is not available (status 2).
target_sources(ridgeline_cli PRIVATE ridgeline/fuse_cmd.cpp ridgeline/depth_picture.cpp)
if(TARGET ridgeline::host)
  target_link_libraries(ridgeline_cli PRIVATE ridgeline::host)
  target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_HAS_HOST=1)
endif()

if(RIDGELINE_INSTALL)
  # A component of its own, so that installing the library (ridgeline_development) leaves it out.
  install(TARGETS ridgeline_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ridgeline_tools)
endif()
