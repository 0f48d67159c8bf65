# ridgeline_io (ridgeline::io): the host file formats, namespace ridgeline::io. Binary PGM
# (pgm.hpp), the CSV dialect of the tools (csv.hpp), depth-map files (depth_io.hpp), the
# volume report (volume_report.hpp) and, when ridgeline::calib (Eigen) exists, the calibration
# file (calib_file.hpp) and the stereo calibration file (stereo_file.hpp; both read with
# src/json_reader.hpp). Host code: the full C++17 standard library is allowed here, unlike in
# include/. One static library, compiled once and linked by the tools, the Linux head and
# (through the head) the benchmarks.
add_library(ridgeline_io STATIC
  src/pgm.cpp
  src/csv.cpp
  src/depth_io.cpp
  src/json_writer.cpp
  src/volume_report.cpp)
add_library(ridgeline::io ALIAS ridgeline_io)
target_include_directories(ridgeline_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ridgeline_io PUBLIC ridgeline::ridgeline)
target_compile_features(ridgeline_io PUBLIC cxx_std_17)
target_compile_options(ridgeline_io PRIVATE -Wall -Wextra -Wpedantic -Werror)
# Issue 15's colour and sweep formats: binary PPM (ppm.hpp; it shares the PGM reader's header
# tokenizer and byte sources, src/netpbm.cpp), the Portable Float Map (pfm.hpp), the lights file
# (lights_file.hpp; JSON without Eigen), the laser planes CSV (laser_planes_file.hpp),
# the frame folder of a sweep (frame_folder.hpp).
target_sources(ridgeline_io PRIVATE
  src/netpbm.cpp
  src/ppm.cpp
  src/pfm.cpp
  src/lights_file.cpp
  src/laser_planes_file.cpp
  src/frame_folder.cpp)
# Issue 16's preview picture of a scan (height_preview.hpp): its PNG is zlib-compressed when
# zlib is there (zlib1g-dev, scripts/setup-deps), else written in stored deflate blocks as the
# plain depth PNG (a cross build's sysroot may lack zlib).
find_package(ZLIB)
target_sources(ridgeline_io PRIVATE src/height_preview.cpp)
if(ZLIB_FOUND)
  # The static archive where there is one (Debian's libz.a is position-independent): the static
  # programs of the VM test (tests/port/vm) link the io library too, and a -static link cannot
  # take libz.so. Else the shared library.
  find_library(RIDGELINE_ZLIB_STATIC NAMES libz.a)
  if(RIDGELINE_ZLIB_STATIC)
    target_link_libraries(ridgeline_io PRIVATE ${RIDGELINE_ZLIB_STATIC})
    target_include_directories(ridgeline_io PRIVATE ${ZLIB_INCLUDE_DIRS})
  else()
    target_link_libraries(ridgeline_io PRIVATE ZLIB::ZLIB)
  endif()
  target_compile_definitions(ridgeline_io PRIVATE RIDGELINE_IO_HAS_ZLIB=1)
endif()
if(TARGET ridgeline::calib)
  target_sources(ridgeline_io PRIVATE src/calib_file.cpp src/stereo_file.cpp)
  target_link_libraries(ridgeline_io PUBLIC ridgeline::calib)
endif()
