find_package(doctest REQUIRED)

# Every tests/<stage>/*_test.cpp joins the one suite.
file(GLOB_RECURSE RIDGELINE_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/extract/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp)

add_executable(ridgeline_tests doctest_main.cpp ${RIDGELINE_TEST_SOURCES})
target_link_libraries(ridgeline_tests PRIVATE ridgeline::ridgeline doctest::doctest)
target_compile_options(ridgeline_tests PRIVATE -Wall -Wextra -Wpedantic -Werror)
add_test(NAME ridgeline_tests COMMAND ridgeline_tests)
