# ridgeline-head: the Linux sensor head firmware (issue #6). A static library (the head class,
# used by the benchmark) and the executable. Needs the port layer and the calibration (Eigen),
# and the io library (ridgeline::io) for PGM frames and calibration files.
set(RIDGELINE_HEAD_WARNINGS -Wall -Wextra -Wpedantic -Werror)

add_library(ridgeline_head_lib STATIC src/head.cpp src/options.cpp src/scan_session.cpp
  src/trigger.cpp src/commands.cpp src/links.cpp)
# Issue 16: the per-scan preview pictures (--preview-dir), drawn on a thread of their own.
find_package(Threads REQUIRED)
target_sources(ridgeline_head_lib PRIVATE src/preview_writer.cpp)
target_link_libraries(ridgeline_head_lib PUBLIC Threads::Threads)
target_include_directories(ridgeline_head_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ridgeline_head_lib PUBLIC ridgeline_port_linux ridgeline::calib ridgeline::io)
target_compile_options(ridgeline_head_lib PRIVATE ${RIDGELINE_HEAD_WARNINGS})

add_executable(ridgeline_head src/main.cpp)
set_target_properties(ridgeline_head PROPERTIES OUTPUT_NAME ridgeline-head)
target_link_libraries(ridgeline_head PRIVATE ridgeline_head_lib)
target_compile_options(ridgeline_head PRIVATE ${RIDGELINE_HEAD_WARNINGS})

if(RIDGELINE_INSTALL)
  install(TARGETS ridgeline_head RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT ridgeline_tools)
endif()
