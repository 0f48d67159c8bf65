# One translation unit per public header, that includes only that header (twice, to check the
# include guard), built as C++17 and as C++20 with strict flags and without exceptions or RTTI.
# The objects are part of the default build, so a header that does not stand alone fails it.
#
# The firmware build (firmware/cortex-m) adds this folder too, to run the same check with the
# arm-none-eabi compiler; it sets, before add_subdirectory():
#   RIDGELINE_HEADER_CHECK_EXTRA_FLAGS  more flags, e.g. -ffreestanding
#   RIDGELINE_HEADER_CHECK_EXCLUDE      headers (ridgeline/...) that cannot build there, each
#                                       left out by name and reported
# ridgeline_SOURCE_DIR rather than PROJECT_SOURCE_DIR: the same in the top-level build, and
# still the ridgeline checkout when another project adds this folder.
file(GLOB_RECURSE RIDGELINE_PUBLIC_HEADERS CONFIGURE_DEPENDS
  RELATIVE ${ridgeline_SOURCE_DIR}/include
  ${ridgeline_SOURCE_DIR}/include/ridgeline/*.hpp)
list(SORT RIDGELINE_PUBLIC_HEADERS)
# Headers that include Eigen need ridgeline::calib (Eigen's include path); without it they are
# left out by name and reported.
if(NOT TARGET ridgeline::calib)
  foreach(h IN LISTS RIDGELINE_PUBLIC_HEADERS)
    file(STRINGS ${ridgeline_SOURCE_DIR}/include/${h} uses_eigen REGEX "#include <Eigen/")
    if(uses_eigen)
      list(APPEND RIDGELINE_HEADER_CHECK_EXCLUDE ${h})
    endif()
  endforeach()
endif()
foreach(excluded IN LISTS RIDGELINE_HEADER_CHECK_EXCLUDE)
  list(REMOVE_ITEM RIDGELINE_PUBLIC_HEADERS ${excluded})
  message(STATUS "ridgeline: header check leaves out ${excluded}")
endforeach()

set(RIDGELINE_HEADER_CHECK_SOURCES)
foreach(RIDGELINE_HEADER IN LISTS RIDGELINE_PUBLIC_HEADERS)
  # ridgeline/core/fixed_vector.hpp -> ridgeline__core__fixed_vector.cpp
  string(REGEX REPLACE "\\.hpp$" "" stem "${RIDGELINE_HEADER}")
  string(REPLACE "/" "__" stem "${stem}")
  set(generated ${CMAKE_CURRENT_BINARY_DIR}/generated/${stem}.cpp)
  # configure_file rewrites only on change, so a re-run of CMake recompiles nothing.
  configure_file(header_check.cpp.in ${generated} @ONLY)
  list(APPEND RIDGELINE_HEADER_CHECK_SOURCES ${generated})
endforeach()

set(RIDGELINE_HEADER_CHECK_FLAGS
  -Wall -Wextra -pedantic-errors -Werror -fno-exceptions -fno-rtti
  ${RIDGELINE_HEADER_CHECK_EXTRA_FLAGS})

foreach(std IN ITEMS 17 20)
  set(target ridgeline_header_check_cxx${std})
  add_library(${target} OBJECT ${RIDGELINE_HEADER_CHECK_SOURCES})
  target_link_libraries(${target} PRIVATE ridgeline::ridgeline)
  if(TARGET ridgeline::calib)
    # EIGEN_NO_MALLOC: any heap use by Eigen inside a header aborts at run time (and the
    # definition is checked to compile here).
    target_link_libraries(${target} PRIVATE ridgeline::calib)
    target_compile_definitions(${target} PRIVATE EIGEN_NO_MALLOC)
  endif()
  target_compile_options(${target} PRIVATE ${RIDGELINE_HEADER_CHECK_FLAGS})
  set_target_properties(${target} PROPERTIES
    CXX_STANDARD ${std} CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
endforeach()

list(LENGTH RIDGELINE_PUBLIC_HEADERS count)
message(STATUS "ridgeline: ${count} public headers checked to compile alone (C++17, C++20) "
               "with ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${RIDGELINE_HEADER_CHECK_EXTRA_FLAGS}")
