# ridgeline_host (ridgeline::host): host-side processing of whole images that the head does not
# run (issue 15 item 5): normal integration with FFTW's DCT (normal_integration.hpp). Host code:
# the standard library and FFTW are allowed here. Needs ridgeline::calib (the camera model) and
# FFTW 3 (Debian: libfftw3-dev, found with pkg-config); without either there is no
# ridgeline::host and `ridgeline fuse` says it is not available.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(RIDGELINE_FFTW3 IMPORTED_TARGET fftw3)
endif()
if(TARGET ridgeline::calib AND TARGET PkgConfig::RIDGELINE_FFTW3)
  add_library(ridgeline_host STATIC src/normal_integration.cpp src/depth_fusion.cpp src/sweep_fusion.cpp src/sweep_separation.cpp)
  add_library(ridgeline::host ALIAS ridgeline_host)
  target_include_directories(ridgeline_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ridgeline_host PUBLIC ridgeline::io ridgeline::calib PRIVATE PkgConfig::RIDGELINE_FFTW3)
  target_compile_features(ridgeline_host PUBLIC cxx_std_17)
  target_compile_options(ridgeline_host PRIVATE -Wall -Wextra -Wpedantic -Werror)
else()
  message(STATUS "ridgeline: no FFTW 3 (pkg-config fftw3) or no Eigen, so no ridgeline::host")
endif()
