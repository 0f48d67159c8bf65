# Tests of the io library (io/: ridgeline::io) from memory buffers and files (pgm_test.cpp,
# csv_test.cpp, depth_io_test.cpp, calib_file_test.cpp) and of the host tools (tools/): the
# `ridgeline` program run as a child process (cli_test.cpp, ...). Added by tests/CMakeLists.txt
# when the tools are built; ridgeline_io comes from io/CMakeLists.txt, ridgeline_cli from
# tools/CMakeLists.txt.

ridgeline_add_doctest_executable(ridgeline_tools_tests
  SOURCES pgm_test.cpp csv_test.cpp cli_test.cpp depth_io_test.cpp volume_cli_test.cpp outcome_test.cpp
  LABELS tools)
target_link_libraries(ridgeline_tools_tests PRIVATE ridgeline::io)
target_compile_definitions(ridgeline_tools_tests PRIVATE
  RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>"
  RIDGELINE_TOOLS_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work")
add_dependencies(ridgeline_tools_tests ridgeline_cli)

# The reader under AddressSanitizer and UndefinedBehaviorSanitizer: it parses untrusted
# headers, so every truncation and mutation in pgm_test.cpp also runs here.
ridgeline_add_doctest_executable(ridgeline_tools_tests_asan
  SOURCES pgm_test.cpp csv_test.cpp depth_io_test.cpp outcome_test.cpp
          ${PROJECT_SOURCE_DIR}/io/src/pgm.cpp
          ${PROJECT_SOURCE_DIR}/io/src/csv.cpp
          ${PROJECT_SOURCE_DIR}/io/src/depth_io.cpp
          ${PROJECT_SOURCE_DIR}/io/src/json_writer.cpp
          ${PROJECT_SOURCE_DIR}/io/src/volume_report.cpp
  COMPILE_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LINK_OPTIONS ${RIDGELINE_SANITIZE_FLAGS}
  LABELS tools sanitizer)
target_include_directories(ridgeline_tools_tests_asan PRIVATE ${PROJECT_SOURCE_DIR}/io/include)
target_compile_definitions(ridgeline_tools_tests_asan PRIVATE
  RIDGELINE_TOOLS_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work_asan")
set_tests_properties(ridgeline_tools_tests_asan PROPERTIES
  ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")
# Issue 15's colour and sweep file formats (PPM, PFM, the lights file, the laser planes file,
# the frame folder), in both executables: the readers parse untrusted input.
set(ridgeline_sweep_io_tests ppm_test.cpp pfm_test.cpp lights_file_test.cpp laser_planes_file_test.cpp
                             frame_folder_test.cpp)
target_sources(ridgeline_tools_tests PRIVATE ${ridgeline_sweep_io_tests})
target_sources(ridgeline_tools_tests_asan PRIVATE ${ridgeline_sweep_io_tests}
  ${PROJECT_SOURCE_DIR}/io/src/netpbm.cpp
  ${PROJECT_SOURCE_DIR}/io/src/ppm.cpp
  ${PROJECT_SOURCE_DIR}/io/src/pfm.cpp
  ${PROJECT_SOURCE_DIR}/io/src/lights_file.cpp
  ${PROJECT_SOURCE_DIR}/io/src/laser_planes_file.cpp
  ${PROJECT_SOURCE_DIR}/io/src/frame_folder.cpp)

# Issue 16's preview picture (io/height_preview.hpp), checked by its pixels; its PNG is read
# with zlib when there is one (preview_png.hpp), as the scan and receive tests read theirs.
find_package(ZLIB)
target_sources(ridgeline_tools_tests PRIVATE height_preview_test.cpp)
target_sources(ridgeline_tools_tests_asan PRIVATE height_preview_test.cpp
  ${PROJECT_SOURCE_DIR}/io/src/height_preview.cpp)
if(ZLIB_FOUND)
  foreach(t ridgeline_tools_tests ridgeline_tools_tests_asan)
    target_link_libraries(${t} PRIVATE ZLIB::ZLIB)
    target_compile_definitions(${t} PRIVATE RIDGELINE_TEST_HAS_ZLIB=1)
  endforeach()
  target_compile_definitions(ridgeline_tools_tests_asan PRIVATE RIDGELINE_IO_HAS_ZLIB=1)
endif()

# The calibration file (JSON and blob) and the calibrate / map / simulate --calib commands:
# only when Eigen is there (ridgeline::io has calib_file.cpp then; tools/ is
# added after tests/, so the condition is the same one tools/ tests).
if(TARGET ridgeline::calib)
  # Geometry B (tests/data/calib-geometry-b/README.md): its images and CSVs unpacked from the
  # archive into the build tree when the archive is new or changed (CMake alone: cmake -E tar).
  set(geometry_b_source ${PROJECT_SOURCE_DIR}/tests/data/calib-geometry-b)
  set(geometry_b_dir ${CMAKE_CURRENT_BINARY_DIR}/data/calib-geometry-b)
  set(geometry_b_archive ${geometry_b_source}/calib-geometry-b.tar.xz)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${geometry_b_archive})
  file(SHA256 ${geometry_b_archive} geometry_b_hash)
  set(geometry_b_stamp ${geometry_b_dir}/unpacked.sha256)
  set(geometry_b_unpacked "")
  if(EXISTS ${geometry_b_stamp})
    file(READ ${geometry_b_stamp} geometry_b_unpacked)
  endif()
  if(NOT geometry_b_unpacked STREQUAL geometry_b_hash)
    file(REMOVE_RECURSE ${geometry_b_dir})
    file(MAKE_DIRECTORY ${geometry_b_dir})
    execute_process(COMMAND ${CMAKE_COMMAND} -E tar xf ${geometry_b_archive}
                    WORKING_DIRECTORY ${geometry_b_dir} RESULT_VARIABLE geometry_b_rc)
    if(NOT geometry_b_rc EQUAL 0)
      message(FATAL_ERROR "tests/tools: cannot unpack ${geometry_b_archive}: ${geometry_b_rc}")
    endif()
    file(WRITE ${geometry_b_stamp} ${geometry_b_hash})
  endif()
  configure_file(${geometry_b_source}/truth.json ${geometry_b_dir}/truth.json COPYONLY)

  ridgeline_add_doctest_executable(ridgeline_tools_calib_tests
    SOURCES calib_file_test.cpp calib_cli_test.cpp scan_cli_test.cpp calib_geometry_b_test.cpp
            scan_analysis_io_test.cpp grid_cli_test.cpp
    LABELS tools)
  target_link_libraries(ridgeline_tools_calib_tests PRIVATE ridgeline::io)
  if(ZLIB_FOUND)
    target_link_libraries(ridgeline_tools_calib_tests PRIVATE ZLIB::ZLIB)
    target_compile_definitions(ridgeline_tools_calib_tests PRIVATE RIDGELINE_TEST_HAS_ZLIB=1)
  endif()
  target_compile_definitions(ridgeline_tools_calib_tests PRIVATE
    RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>"
    RIDGELINE_GEOMETRY_B_DIR="${geometry_b_dir}"
    RIDGELINE_TOOLS_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work_calib")
  add_dependencies(ridgeline_tools_calib_tests ridgeline_cli)
  # The stereo calibration file and `ridgeline stereo-calibrate` (issue 14).
  target_sources(ridgeline_tools_calib_tests PRIVATE stereo_file_test.cpp stereo_cli_test.cpp)
  # `ridgeline photometric` (issue 15).
  target_sources(ridgeline_tools_calib_tests PRIVATE photometric_cli_test.cpp)
  # `ridgeline sweep-calibrate` and `simulate-sweep-boards` (issue 15).
  target_sources(ridgeline_tools_calib_tests PRIVATE sweep_calib_cli_test.cpp)
  # `ridgeline simulate-sweep` (issue 15).
  target_sources(ridgeline_tools_calib_tests PRIVATE sweep_sim_cli_test.cpp)
endif()

# The host library (host/: ridgeline::host, normal integration with FFTW; issue 15 item 5).
if(TARGET ridgeline::host)
  ridgeline_add_doctest_executable(ridgeline_host_tests
    SOURCES normal_integration_test.cpp depth_fusion_test.cpp sweep_fusion_test.cpp fuse_cli_test.cpp
    LABELS tools)
  target_link_libraries(ridgeline_host_tests PRIVATE ridgeline::host)
  target_compile_definitions(ridgeline_host_tests PRIVATE
    RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>"
    RIDGELINE_TOOLS_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work_host")
  add_dependencies(ridgeline_host_tests ridgeline_cli)
endif()
# Issue 15: `ridgeline separate` on frame folders written by the test.
target_sources(ridgeline_tools_tests PRIVATE separate_cli_test.cpp)
