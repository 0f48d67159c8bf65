# Benchmarks print tables for people and write JSON (--json FILE) for tools. Speed and memory
# goals live here, not in timed tests. Each also runs once in --quick form under CTest (label
# bench) so that it keeps building and running; those runs assert nothing about time.
function(ridgeline_add_benchmark name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ridgeline::ridgeline)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Werror)
  if(RIDGELINE_BUILD_TESTS)
    add_test(NAME ${name}_quick COMMAND ${name} --quick --json ${CMAKE_CURRENT_BINARY_DIR}/${name}.json)
    set_tests_properties(${name}_quick PROPERTIES LABELS bench)
  endif()
endfunction()

ridgeline_add_benchmark(bench_extract_accuracy extract/accuracy.cpp)
ridgeline_add_benchmark(bench_extract_speed extract/speed.cpp)
ridgeline_add_benchmark(bench_extract_memory extract/memory.cpp)
ridgeline_add_benchmark(bench_centroid_variants extract/centroid_variants.cpp)

# All three at full length, tables to the console, JSON into the build tree.
add_custom_target(bench
  COMMAND bench_extract_accuracy --json ${CMAKE_CURRENT_BINARY_DIR}/extract_accuracy.json
  COMMAND bench_extract_speed --json ${CMAKE_CURRENT_BINARY_DIR}/extract_speed.json
  COMMAND bench_extract_memory --json ${CMAKE_CURRENT_BINARY_DIR}/extract_memory.json
  COMMAND bench_centroid_variants --json ${CMAKE_CURRENT_BINARY_DIR}/centroid_variants.json
  DEPENDS bench_extract_accuracy bench_extract_speed bench_extract_memory bench_centroid_variants
  USES_TERMINAL)
