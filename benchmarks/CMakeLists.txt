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
ridgeline_add_benchmark(bench_two_component extract/two_component.cpp)
ridgeline_add_benchmark(bench_analysis measure/analysis.cpp)

# Calibration (needs Eigen). OpenCV, where installed (Debian: libopencv-calib3d-dev), is a
# comparison inside this benchmark only, never a dependency of the library.
if(TARGET ridgeline::calib)
  ridgeline_add_benchmark(bench_calibration calib/calibration.cpp)
  target_link_libraries(bench_calibration PRIVATE ridgeline::calib)
  # alloc_counter.hpp's operator delete frees what its operator new took from malloc.
  target_compile_options(bench_calibration PRIVATE -Wno-mismatched-new-delete)
  find_path(RIDGELINE_OPENCV_INCLUDE_DIR opencv2/calib3d.hpp PATH_SUFFIXES opencv4)
  find_library(RIDGELINE_OPENCV_CALIB3D_LIB opencv_calib3d)
  find_library(RIDGELINE_OPENCV_CORE_LIB opencv_core)
  if(RIDGELINE_OPENCV_INCLUDE_DIR AND RIDGELINE_OPENCV_CALIB3D_LIB AND RIDGELINE_OPENCV_CORE_LIB)
    message(STATUS "ridgeline: bench_calibration compares with OpenCV (${RIDGELINE_OPENCV_CALIB3D_LIB})")
    target_include_directories(bench_calibration SYSTEM PRIVATE ${RIDGELINE_OPENCV_INCLUDE_DIR})
    target_link_libraries(bench_calibration PRIVATE ${RIDGELINE_OPENCV_CALIB3D_LIB} ${RIDGELINE_OPENCV_CORE_LIB})
    target_compile_definitions(bench_calibration PRIVATE RIDGELINE_BENCH_HAS_OPENCV=1)
  else()
    message(STATUS "ridgeline: no OpenCV, so bench_calibration runs without its comparison")
  endif()
  # The whole chain on simulated scans (the scan simulator and the mapping need Eigen).
  ridgeline_add_benchmark(bench_volume measure/volume.cpp)
  target_link_libraries(bench_volume PRIVATE ridgeline::calib)
  target_compile_options(bench_volume PRIVATE -Wno-mismatched-new-delete)
  set_tests_properties(bench_volume_quick PROPERTIES COST 40)  # among the longest: started first
  # The head's per-profile chain against extraction alone, both mapping paths (issue 16).
  ridgeline_add_benchmark(bench_chain measure/chain.cpp)
  target_link_libraries(bench_chain PRIVATE ridgeline::calib)
  set(RIDGELINE_CALIB_BENCH_COMMAND COMMAND bench_calibration --json ${CMAKE_CURRENT_BINARY_DIR}/calibration.json
      COMMAND bench_volume --json ${CMAKE_CURRENT_BINARY_DIR}/volume.json)
  set(RIDGELINE_CALIB_BENCH_TARGET bench_calibration bench_volume)
endif()

# Laser grid (issue 14)
if(TARGET ridgeline::calib)
  # FLM on the laser-grid simulator's scenes (the simulator needs Eigen).
  ridgeline_add_benchmark(bench_grid_flm grid/flm.cpp)
  target_link_libraries(bench_grid_flm PRIVATE ridgeline::calib)
  # RCM (grid/rcm.hpp) on the simulator's scenes, against its truth and the Cramer-Rao bound;
  # OpenCV's cornerSubPix on the same candidates where installed (Debian: libopencv-imgproc-dev).
  ridgeline_add_benchmark(bench_grid_rcm grid/rcm.cpp)
  target_link_libraries(bench_grid_rcm PRIVATE ridgeline::calib)
  find_path(RIDGELINE_OPENCV_IMGPROC_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4)
  find_library(RIDGELINE_OPENCV_IMGPROC_LIB opencv_imgproc)
  find_library(RIDGELINE_OPENCV_CORE_LIB opencv_core)
  if(RIDGELINE_OPENCV_IMGPROC_INCLUDE_DIR AND RIDGELINE_OPENCV_IMGPROC_LIB AND RIDGELINE_OPENCV_CORE_LIB)
    target_include_directories(bench_grid_rcm SYSTEM PRIVATE ${RIDGELINE_OPENCV_IMGPROC_INCLUDE_DIR})
    target_link_libraries(bench_grid_rcm PRIVATE ${RIDGELINE_OPENCV_IMGPROC_LIB} ${RIDGELINE_OPENCV_CORE_LIB})
    target_compile_definitions(bench_grid_rcm PRIVATE RIDGELINE_BENCH_HAS_OPENCV=1)
  endif()
  # The whole pipeline per pair (stereo/grid_stereo.hpp) against the seed's tables; OpenCV's
  # triangulatePoints beside it where bench_calibration found OpenCV.
  ridgeline_add_benchmark(bench_grid_stereo grid/stereo.cpp)
  target_link_libraries(bench_grid_stereo PRIVATE ridgeline::calib)
  target_compile_options(bench_grid_stereo PRIVATE -Wno-mismatched-new-delete)
  if(RIDGELINE_OPENCV_INCLUDE_DIR AND RIDGELINE_OPENCV_CALIB3D_LIB AND RIDGELINE_OPENCV_CORE_LIB)
    target_include_directories(bench_grid_stereo SYSTEM PRIVATE ${RIDGELINE_OPENCV_INCLUDE_DIR})
    target_link_libraries(bench_grid_stereo PRIVATE ${RIDGELINE_OPENCV_CALIB3D_LIB} ${RIDGELINE_OPENCV_CORE_LIB})
    target_compile_definitions(bench_grid_stereo PRIVATE RIDGELINE_BENCH_HAS_OPENCV=1)
  endif()
endif()

# Laser sweep (issue 15): the whole chain on the sweep simulator, fused depth and its time
# (host/: ridgeline::host, FFTW).
if(TARGET ridgeline::host)
  ridgeline_add_benchmark(bench_fusion fusion/bench_fusion.cpp)
  target_link_libraries(bench_fusion PRIVATE ridgeline::host)
endif()

# The whole head in-process on the simulator (firmware/linux).
if(TARGET ridgeline_head_lib)
  ridgeline_add_benchmark(bench_head head/throughput.cpp)
  target_link_libraries(bench_head PRIVATE ridgeline_head_lib)
  target_compile_options(bench_head PRIVATE -Wno-mismatched-new-delete)
  if(RIDGELINE_BUILD_TOOLS)  # the 5 kHz case through `ridgeline receive` as a process
    target_compile_definitions(bench_head PRIVATE RIDGELINE_CLI_PATH="$<TARGET_FILE:ridgeline_cli>")
    add_dependencies(bench_head ridgeline_cli)
  endif()
endif()

# All three at full length, tables to the console, JSON into the build tree.
add_custom_target(bench
  COMMAND bench_extract_accuracy --json ${CMAKE_CURRENT_BINARY_DIR}/extract_accuracy.json
  COMMAND bench_extract_speed --json ${CMAKE_CURRENT_BINARY_DIR}/extract_speed.json
  COMMAND bench_extract_memory --json ${CMAKE_CURRENT_BINARY_DIR}/extract_memory.json
  COMMAND bench_centroid_variants --json ${CMAKE_CURRENT_BINARY_DIR}/centroid_variants.json
  ${RIDGELINE_CALIB_BENCH_COMMAND}
  DEPENDS bench_extract_accuracy bench_extract_speed bench_extract_memory bench_centroid_variants
          ${RIDGELINE_CALIB_BENCH_TARGET}
  USES_TERMINAL)

# Photometric normals (issue 15) on the laser-sweep simulator's scenes (the simulator needs Eigen).
if(TARGET ridgeline::calib)
  ridgeline_add_benchmark(bench_photometric photometric/bench_photometric.cpp)
  target_link_libraries(bench_photometric PRIVATE ridgeline::calib)
endif()

# Laser separation (issue 15): the keyframe ring, laser-off subtraction and spectral unmixing,
# with extraction, on the sweep simulator (which needs Eigen).
if(TARGET ridgeline::calib)
  ridgeline_add_benchmark(bench_sweep_separation sweep/bench_sweep_separation.cpp)
  target_link_libraries(bench_sweep_separation PRIVATE ridgeline::calib)
endif()

# Laser sweep (issue 15): the rotating-laser calibration on rendered board frames, two board
# layouts, uniform and per-frame angles, with and without the board line fit.
if(TARGET ridgeline::calib)
  ridgeline_add_benchmark(bench_sweep_calib sweep/bench_sweep_calib.cpp)
  target_link_libraries(bench_sweep_calib PRIVATE ridgeline::calib)
endif()
