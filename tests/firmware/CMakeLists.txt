# End-to-end tests of the head firmware (firmware/linux: ridgeline-head) run as a child process,
# over loopback TCP and real pseudo-terminals, and of `ridgeline receive` against it. Every wait
# has a hard timeout; the head is ended with SIGTERM and must exit 0. head_map_test.cpp runs the
# head class in-process against `ridgeline receive`; scan_session_test.cpp the scan session alone.
find_package(Threads REQUIRED)
ridgeline_add_doctest_executable(ridgeline_head_e2e_tests SOURCES head_e2e_test.cpp head_map_test.cpp
  scan_session_test.cpp head_soak_test.cpp head_web_test.cpp head_trigger_test.cpp LABELS firmware)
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
# The soak (head_soak_test.cpp, skipped in the run above): a minute of the replayed simulator
# asked for 2 kHz under CTest (it runs beside other tests on CI's two cores; scripts/soak asks
# 5 kHz by default, which the head does not hold at 640 x 480 on this class of machine:
# README), streaming to a loopback client; no frame lost, resident memory constant.
# The rate reached is printed, not asserted (scripts/soak --min-rate does). Label soak.
add_test(NAME ridgeline_head_soak COMMAND ridgeline_head_e2e_tests "--test-case=head soak*" --no-skip)
# COST (seconds, roughly): CTest starts the longest tests first, so that none of them is the
# run's tail on CI's two cores (a clean clone has no timing record of its own).
set_tests_properties(ridgeline_head_soak PROPERTIES LABELS soak TIMEOUT 300 COST 70
  ENVIRONMENT "RIDGELINE_SOAK_RATE_HZ=2000;RIDGELINE_SOAK_SECONDS=60")

# The same tests under ASan/UBSan (RIDGELINE_SANITIZE_FLAGS: -O1, any report fails the run),
# against a head built the same way: ridgeline_head_lib_asan from the head library's own
# sources, include directories, definitions and libraries (so a source added to the head is
# sanitized too), the executable ridgeline-head-asan, which these tests spawn. Each is one unity
# translation unit, to keep the build cheap. The port layer, io and the CLI (`ridgeline receive`,
# `scan`) are linked as built: the port layer has its own sanitized tests (tests/port).
get_target_property(ridgeline_head_dir ridgeline_head_lib SOURCE_DIR)
get_target_property(ridgeline_head_srcs ridgeline_head_lib SOURCES)
set(ridgeline_head_asan_srcs)
foreach(src IN LISTS ridgeline_head_srcs)
  # Sources only: a generated header (the web page's assets) is made by the head library's
  # own rule, which the dependency below runs first.
  if(NOT src MATCHES "\\.(c|cc|cpp)$")
    continue()
  endif()
  if(IS_ABSOLUTE "${src}")
    list(APPEND ridgeline_head_asan_srcs ${src})
  else()
    list(APPEND ridgeline_head_asan_srcs ${ridgeline_head_dir}/${src})
  endif()
endforeach()
add_library(ridgeline_head_lib_asan STATIC ${ridgeline_head_asan_srcs})
add_dependencies(ridgeline_head_lib_asan ridgeline_head_lib)
foreach(prop INCLUDE_DIRECTORIES COMPILE_DEFINITIONS LINK_LIBRARIES)
  get_target_property(value ridgeline_head_lib ${prop})
  if(value)
    set_property(TARGET ridgeline_head_lib_asan PROPERTY ${prop} ${value})
  endif()
  get_target_property(value ridgeline_head_lib INTERFACE_${prop})
  if(value)
    set_property(TARGET ridgeline_head_lib_asan PROPERTY INTERFACE_${prop} ${value})
  endif()
endforeach()
target_compile_options(ridgeline_head_lib_asan PRIVATE ${RIDGELINE_SANITIZE_FLAGS})
target_link_options(ridgeline_head_lib_asan INTERFACE ${RIDGELINE_SANITIZE_FLAGS})
add_executable(ridgeline_head_asan ${ridgeline_head_dir}/src/main.cpp)
set_target_properties(ridgeline_head_asan PROPERTIES OUTPUT_NAME ridgeline-head-asan)
target_link_libraries(ridgeline_head_asan PRIVATE ridgeline_head_lib_asan)
target_compile_options(ridgeline_head_asan PRIVATE ${RIDGELINE_SANITIZE_FLAGS})

ridgeline_add_doctest_executable(ridgeline_head_e2e_tests_asan SOURCES head_e2e_test.cpp head_map_test.cpp
  scan_session_test.cpp head_trigger_test.cpp
  COMPILE_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LINK_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LABELS firmware sanitizer)
target_link_libraries(ridgeline_head_e2e_tests_asan PRIVATE ridgeline_head_lib_asan ridgeline_port_linux Threads::Threads)
target_include_directories(ridgeline_head_e2e_tests_asan PRIVATE ${ridgeline_head_dir}/src)
target_compile_definitions(ridgeline_head_e2e_tests_asan PRIVATE
  RIDGELINE_HEAD_PATH="$<TARGET_FILE:ridgeline_head_asan>"
  RIDGELINE_HEAD_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work_asan")
add_dependencies(ridgeline_head_e2e_tests_asan ridgeline_head_asan)
if(ZLIB_FOUND)  # the preview pictures, read as in the optimised tests
  target_link_libraries(ridgeline_head_e2e_tests_asan PRIVATE ZLIB::ZLIB)
  target_compile_definitions(ridgeline_head_e2e_tests_asan PRIVATE RIDGELINE_TEST_HAS_ZLIB=1)
endif()
if(RIDGELINE_BUILD_TOOLS)
  target_compile_definitions(ridgeline_head_e2e_tests_asan PRIVATE RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>")
  add_dependencies(ridgeline_head_e2e_tests_asan ridgeline_cli)
endif()
foreach(t ridgeline_head_lib_asan ridgeline_head_e2e_tests_asan)
  set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
endforeach()
set_tests_properties(ridgeline_head_e2e_tests_asan PROPERTIES TIMEOUT 600 COST 100
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")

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
