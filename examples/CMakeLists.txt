# Short programs a newcomer copies from; each builds against the header-only core alone.
add_executable(example_stream_rows stream_rows.cpp)
target_link_libraries(example_stream_rows PRIVATE ridgeline::ridgeline)
target_compile_options(example_stream_rows PRIVATE -Wall -Wextra -Werror)
if(RIDGELINE_BUILD_TESTS)
  add_test(NAME example_stream_rows COMMAND example_stream_rows)
  set_tests_properties(example_stream_rows PROPERTIES LABELS example)
endif()

# The laser-grid stereo pipeline in one call, on a simulated pair (the stereo maths and the
# simulator need Eigen: only with ridgeline::calib).
if(TARGET ridgeline::calib)
  add_executable(example_grid_stereo grid_stereo.cpp)
  target_link_libraries(example_grid_stereo PRIVATE ridgeline::calib)
  target_compile_options(example_grid_stereo PRIVATE -Wall -Wextra -Werror)
  if(RIDGELINE_BUILD_TESTS)
    add_test(NAME example_grid_stereo COMMAND example_grid_stereo)
    set_tests_properties(example_grid_stereo PROPERTIES LABELS example)
  endif()
endif()

# The laser sweep with photometric stereo (issue 15): simulate, separate, fuse, compare (the host
# library: FFTW; only with ridgeline::host).
if(TARGET ridgeline::host)
  add_executable(example_sweep_fusion sweep_fusion.cpp)
  target_link_libraries(example_sweep_fusion PRIVATE ridgeline::host)
  target_compile_options(example_sweep_fusion PRIVATE -Wall -Wextra -Werror)
  if(RIDGELINE_BUILD_TESTS)
    add_test(NAME example_sweep_fusion COMMAND example_sweep_fusion)
    set_tests_properties(example_sweep_fusion PROPERTIES LABELS example)
  endif()
endif()
