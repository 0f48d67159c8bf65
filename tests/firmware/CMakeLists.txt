# End-to-end tests of the head firmware (firmware/linux: ridgeline-head) run as a child process,
# over loopback TCP and real pseudo-terminals, and of `ridgeline receive` against it. Every wait
# has a hard timeout; the head is ended with SIGTERM and must exit 0. head_map_test.cpp runs the
# head class in-process against `ridgeline receive`; scan_session_test.cpp the scan session alone.
find_package(Threads REQUIRED)
ridgeline_add_doctest_executable(ridgeline_head_e2e_tests SOURCES head_e2e_test.cpp head_map_test.cpp
  scan_session_test.cpp LABELS firmware)
target_link_libraries(ridgeline_head_e2e_tests PRIVATE ridgeline_head_lib ridgeline_port_linux Threads::Threads)
# The preview pictures are read with zlib when there is one (tests/tools/preview_png.hpp).
find_package(ZLIB)
if(ZLIB_FOUND)
  target_link_libraries(ridgeline_head_e2e_tests PRIVATE ZLIB::ZLIB)
  target_compile_definitions(ridgeline_head_e2e_tests PRIVATE RIDGELINE_TEST_HAS_ZLIB=1)
endif()
# scan_session_test.cpp tests the head's stages from their own headers (firmware/linux/src).
target_include_directories(ridgeline_head_e2e_tests PRIVATE ${PROJECT_SOURCE_DIR}/firmware/linux/src)
target_compile_definitions(ridgeline_head_e2e_tests PRIVATE
  RIDGELINE_HEAD_PATH="$<TARGET_FILE:ridgeline_head>"
  RIDGELINE_HEAD_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work")
add_dependencies(ridgeline_head_e2e_tests ridgeline_head)
if(RIDGELINE_BUILD_TOOLS)
  target_compile_definitions(ridgeline_head_e2e_tests PRIVATE RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>")
  add_dependencies(ridgeline_head_e2e_tests ridgeline_cli)
endif()
set_tests_properties(ridgeline_head_e2e_tests PROPERTIES TIMEOUT 300)
