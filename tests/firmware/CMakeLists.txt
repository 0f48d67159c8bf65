# End-to-end tests of the head firmware (firmware/linux: ridgeline-head) run as a child process,
# over loopback TCP and real pseudo-terminals, and of `ridgeline receive` against it. Every wait
# has a hard timeout; the head is ended with SIGTERM and must exit 0. head_map_test.cpp runs the
# head class in-process against `ridgeline receive`; scan_session_test.cpp the scan session alone.
find_package(Threads REQUIRED)
ridgeline_add_doctest_executable(ridgeline_head_e2e_tests SOURCES head_e2e_test.cpp head_map_test.cpp
  scan_session_test.cpp head_web_test.cpp LABELS firmware)
target_link_libraries(ridgeline_head_e2e_tests PRIVATE ridgeline_head_lib ridgeline_port_linux Threads::Threads)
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

# The web page (--http): head_web_test.cpp over plain HTTP, and the page in a real headless
# browser (web_page_test.py: one chromium run; skipped without chromium, failed in CI).
if(RIDGELINE_HEAD_WEB)
  target_compile_definitions(ridgeline_head_e2e_tests PRIVATE RIDGELINE_HEAD_WEB=1)
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    add_test(NAME ridgeline_head_web_page
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/web_page_test.py $<TARGET_FILE:ridgeline_head>
              ${CMAKE_CURRENT_BINARY_DIR}/work/web_page)
    set_tests_properties(ridgeline_head_web_page PROPERTIES LABELS "firmware;web" TIMEOUT 180 SKIP_RETURN_CODE 77)
  endif()
endif()
