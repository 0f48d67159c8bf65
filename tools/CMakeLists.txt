# Host tools: the ridgeline_host library (PGM and CSV I/O, namespace ridgeline::host) and the
# `ridgeline` command-line program. Host code: the full C++17 standard library is allowed here,
# unlike in include/.

set(RIDGELINE_TOOL_WARNINGS -Wall -Wextra -Wpedantic -Werror)

add_library(ridgeline_host STATIC
  common/src/pgm.cpp
  common/src/csv.cpp
  common/src/depth_io.cpp
  common/src/json_writer.cpp
  common/src/volume_report.cpp)
add_library(ridgeline::host ALIAS ridgeline_host)
target_include_directories(ridgeline_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common/include)
target_link_libraries(ridgeline_host PUBLIC ridgeline::ridgeline)
target_compile_features(ridgeline_host PUBLIC cxx_std_17)
target_compile_options(ridgeline_host PRIVATE ${RIDGELINE_TOOL_WARNINGS})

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
  ridgeline/receive_cmd.cpp)
set_target_properties(ridgeline_cli PROPERTIES OUTPUT_NAME ridgeline)
target_link_libraries(ridgeline_cli PRIVATE ridgeline_host)
target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_VERSION="${PROJECT_VERSION}")
target_compile_options(ridgeline_cli PRIVATE ${RIDGELINE_TOOL_WARNINGS})

# The calibration file (JSON and flash blob) and the calibrate / map / simulate --calib
# commands need Eigen: only with ridgeline::calib. Without it those commands exit with status 2
# ("not available in this build").
if(TARGET ridgeline::calib)
  add_library(ridgeline_host_calib STATIC common/src/calib_file.cpp)
  add_library(ridgeline::host_calib ALIAS ridgeline_host_calib)
  target_link_libraries(ridgeline_host_calib PUBLIC ridgeline_host ridgeline::calib)
  target_compile_options(ridgeline_host_calib PRIVATE ${RIDGELINE_TOOL_WARNINGS})
  target_link_libraries(ridgeline_cli PRIVATE ridgeline_host_calib)
  target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_HAS_CALIB=1)
endif()

# `ridgeline receive` talks to a head through the port layer's tcp_client and uart; without
# it the command says "not available".
if(TARGET ridgeline_port_linux)
  target_link_libraries(ridgeline_cli PRIVATE ridgeline_port_linux)
  target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_HAS_PORT=1)
endif()

if(RIDGELINE_INSTALL)
  # A component of its own, so that installing the library (ridgeline_development) leaves it out.
  install(TARGETS ridgeline_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ridgeline_tools)
endif()
