# Host tools: the ridgeline_host library (PGM and CSV I/O, namespace ridgeline::host) and the
# `ridgeline` command-line program. Host code: the full C++17 standard library is allowed here,
# unlike in include/.

set(RIDGELINE_TOOL_WARNINGS -Wall -Wextra -Wpedantic -Werror)

add_library(ridgeline_host STATIC
  common/src/pgm.cpp
  common/src/csv.cpp)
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
  ridgeline/demo_cmd.cpp)
set_target_properties(ridgeline_cli PROPERTIES OUTPUT_NAME ridgeline)
target_link_libraries(ridgeline_cli PRIVATE ridgeline_host)
target_compile_definitions(ridgeline_cli PRIVATE RIDGELINE_TOOL_VERSION="${PROJECT_VERSION}")
target_compile_options(ridgeline_cli PRIVATE ${RIDGELINE_TOOL_WARNINGS})

if(RIDGELINE_INSTALL)
  # A component of its own, so that installing the library (ridgeline_development) leaves it out.
  install(TARGETS ridgeline_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ridgeline_tools)
endif()
