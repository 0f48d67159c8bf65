# Short programs a newcomer copies from; each builds against the header-only core alone.
add_executable(example_stream_rows stream_rows.cpp)
target_link_libraries(example_stream_rows PRIVATE ridgeline::ridgeline)
target_compile_options(example_stream_rows PRIVATE -Wall -Wextra -Werror)
if(RIDGELINE_BUILD_TESTS)
  add_test(NAME example_stream_rows COMMAND example_stream_rows)
  set_tests_properties(example_stream_rows PROPERTIES LABELS example)
endif()
