# ridgeline_noalloc_tests: every tests/noalloc/*_test.cpp in one executable whose global
# operator new/delete and (on glibc) malloc family are replaced by counting versions
# (alloc_guard.cpp). Not sanitized: the sanitizers replace malloc themselves.
file(GLOB RIDGELINE_NOALLOC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(NOT TARGET ridgeline::calib)
  list(FILTER RIDGELINE_NOALLOC_TEST_SOURCES EXCLUDE REGEX "calib_noalloc_test")
endif()
list(SORT RIDGELINE_NOALLOC_TEST_SOURCES)

ridgeline_add_doctest_executable(ridgeline_noalloc_tests
  SOURCES alloc_guard.cpp ${RIDGELINE_NOALLOC_TEST_SOURCES}
  LABELS noalloc)
target_include_directories(ridgeline_noalloc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(TARGET ridgeline::calib)
  target_link_libraries(ridgeline_noalloc_tests PRIVATE ridgeline::calib)
  target_compile_definitions(ridgeline_noalloc_tests PRIVATE EIGEN_NO_MALLOC)
endif()
