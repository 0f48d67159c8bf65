# Tests of the Linux port layer: tests/port/*_test.cpp in one doctest executable (plus an
# ASan/UBSan variant) linked with ridgeline_port_linux; real pseudo-terminals and loopback
# sockets. The kernel-driver tests (V4L2 vivid, gpio-sim) run inside a QEMU VM: vm/.
file(GLOB RIDGELINE_PORT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(RIDGELINE_PORT_TEST_SOURCES)
  ridgeline_add_doctest_executable(ridgeline_port_tests SOURCES ${RIDGELINE_PORT_TEST_SOURCES} LABELS port)
  target_link_libraries(ridgeline_port_tests PRIVATE ridgeline_port_linux)
  ridgeline_add_doctest_executable(ridgeline_port_tests_asan
    SOURCES ${RIDGELINE_PORT_TEST_SOURCES}
    COMPILE_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
    LINK_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
    LABELS port sanitizer)
  target_link_libraries(ridgeline_port_tests_asan PRIVATE ridgeline_port_linux)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vm/CMakeLists.txt)
  add_subdirectory(vm)
endif()
