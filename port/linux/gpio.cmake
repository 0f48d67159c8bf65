# GPIO for ridgeline_port_linux (included by port/linux/CMakeLists.txt): libgpiod through
# pkg-config. libgpiod < 2.0 (Debian 12 ships 1.6) builds src/gpio/gpiod_v1.cpp, 2.x builds
# src/gpio/gpiod_v2.cpp; RIDGELINE_GPIOD_API=1 or 2 is a public compile definition, so code
# using ridgeline/port/gpio.hpp sees which. Without pkg-config or libgpiod the GPIO classes are
# absent (gpio.hpp then offers only the pure decoders) and a STATUS message says so.
#
# Sets RIDGELINE_GPIOD_API (0 when absent) and RIDGELINE_GPIOD_VERSION for the parent scope's
# later users (tests/port/vm).
set(RIDGELINE_GPIOD_API 0)
set(RIDGELINE_GPIOD_VERSION "")
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(RIDGELINE_GPIOD QUIET IMPORTED_TARGET libgpiod)
endif()
if(RIDGELINE_GPIOD_FOUND)
  set(RIDGELINE_GPIOD_VERSION ${RIDGELINE_GPIOD_VERSION})
  if(RIDGELINE_GPIOD_VERSION VERSION_LESS 2.0)
    set(RIDGELINE_GPIOD_API 1)
  else()
    set(RIDGELINE_GPIOD_API 2)
  endif()
  target_sources(ridgeline_port_linux PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/src/gpio/gpiod_v${RIDGELINE_GPIOD_API}.cpp)
  target_compile_definitions(ridgeline_port_linux PUBLIC RIDGELINE_GPIOD_API=${RIDGELINE_GPIOD_API})
  target_link_libraries(ridgeline_port_linux PUBLIC PkgConfig::RIDGELINE_GPIOD)
  message(STATUS "ridgeline: GPIO with libgpiod ${RIDGELINE_GPIOD_VERSION} (API ${RIDGELINE_GPIOD_API}, src/gpio/gpiod_v${RIDGELINE_GPIOD_API}.cpp)")
else()
  message(STATUS "ridgeline: libgpiod not found (pkg-config libgpiod; Debian: libgpiod-dev), so the GPIO classes of ridgeline/port/gpio.hpp are left out")
endif()
set(RIDGELINE_GPIOD_API ${RIDGELINE_GPIOD_API} PARENT_SCOPE)
set(RIDGELINE_GPIOD_VERSION "${RIDGELINE_GPIOD_VERSION}" PARENT_SCOPE)
