# The kernel-driver tests: two statically linked programs that run inside a QEMU VM booting
# Debian's own kernel (vivid for V4L2, gpio-sim for GPIO), and the CTest test that runs
# scripts/vm-test with them. See scripts/vm-test for what it downloads and builds (under
# build/vm-cache, never committed).
#
# The programs are built from the port sources directly (not from ridgeline_port_linux, which
# links the shared libgpiod): the initramfs has no dynamic loader or libraries.
set(RIDGELINE_VM_PORT_DIR ${PROJECT_SOURCE_DIR}/port/linux)
set(RIDGELINE_VM_FLAGS -Wall -Wextra -Wpedantic -Werror)

add_executable(ridgeline_vm_v4l2_test vm_v4l2_test.cpp
  ${RIDGELINE_VM_PORT_DIR}/src/v4l2_capture.cpp ${RIDGELINE_VM_PORT_DIR}/src/errno_text.cpp)
# io/include for io::outcome (header-only), the return of the setup calls.
target_include_directories(ridgeline_vm_v4l2_test PRIVATE ${RIDGELINE_VM_PORT_DIR}/include ${PROJECT_SOURCE_DIR}/io/include)
target_link_libraries(ridgeline_vm_v4l2_test PRIVATE ridgeline::ridgeline)
target_compile_options(ridgeline_vm_v4l2_test PRIVATE ${RIDGELINE_VM_FLAGS})
target_link_options(ridgeline_vm_v4l2_test PRIVATE -static)
set(RIDGELINE_VM_TARGETS ridgeline_vm_v4l2_test)

# The GPIO program needs libgpiod as a static library (Debian's libgpiod-dev ships libgpiod.a).
find_library(RIDGELINE_GPIOD_STATIC NAMES libgpiod.a)
if(RIDGELINE_GPIOD_API GREATER 0 AND RIDGELINE_GPIOD_STATIC)
  add_executable(ridgeline_vm_gpio_test vm_gpio_test.cpp
    ${RIDGELINE_VM_PORT_DIR}/src/gpio/gpiod_v${RIDGELINE_GPIOD_API}.cpp
    ${RIDGELINE_VM_PORT_DIR}/src/errno_text.cpp)
  target_include_directories(ridgeline_vm_gpio_test PRIVATE ${RIDGELINE_VM_PORT_DIR}/include ${PROJECT_SOURCE_DIR}/io/include)
  target_compile_definitions(ridgeline_vm_gpio_test PRIVATE RIDGELINE_GPIOD_API=${RIDGELINE_GPIOD_API})
  target_link_libraries(ridgeline_vm_gpio_test PRIVATE ridgeline::ridgeline ${RIDGELINE_GPIOD_STATIC})
  target_compile_options(ridgeline_vm_gpio_test PRIVATE ${RIDGELINE_VM_FLAGS})
  target_link_options(ridgeline_vm_gpio_test PRIVATE -static)
  list(APPEND RIDGELINE_VM_TARGETS ridgeline_vm_gpio_test)
  set(RIDGELINE_VM_GPIO_ARGS --gpio-test $<TARGET_FILE:ridgeline_vm_gpio_test>)

  # The head end to end (vivid + gpio-sim through ridgeline::head::head): the head's sources
  # (firmware/linux/src without main.cpp) and the port layer's, compiled here into one static
  # program (the head library links the shared libgpiod).
  if(TARGET ridgeline_head_lib)
    file(GLOB RIDGELINE_VM_HEAD_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/firmware/linux/src/*.cpp)
    # Without the web page (no static libmicrohttpd): its stand-in, as RIDGELINE_HEAD_WEB=OFF builds it.
    list(FILTER RIDGELINE_VM_HEAD_SOURCES EXCLUDE REGEX "/web_server\\.cpp$")
    list(REMOVE_ITEM RIDGELINE_VM_HEAD_SOURCES ${PROJECT_SOURCE_DIR}/firmware/linux/src/main.cpp)
    file(GLOB RIDGELINE_VM_PORT_SOURCES CONFIGURE_DEPENDS ${RIDGELINE_VM_PORT_DIR}/src/*.cpp)
    add_executable(ridgeline_vm_head_test vm_head_test.cpp ${RIDGELINE_VM_HEAD_SOURCES} ${RIDGELINE_VM_PORT_SOURCES}
      ${RIDGELINE_VM_PORT_DIR}/src/gpio/gpiod_v${RIDGELINE_GPIOD_API}.cpp)
    target_include_directories(ridgeline_vm_head_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware/linux/include
      ${RIDGELINE_VM_PORT_DIR}/include)
    target_compile_definitions(ridgeline_vm_head_test PRIVATE RIDGELINE_GPIOD_API=${RIDGELINE_GPIOD_API})
    find_package(Threads REQUIRED)
    target_link_libraries(ridgeline_vm_head_test PRIVATE ridgeline_io ridgeline::calib ${RIDGELINE_GPIOD_STATIC}
      Threads::Threads)
    target_compile_options(ridgeline_vm_head_test PRIVATE ${RIDGELINE_VM_FLAGS})
    target_link_options(ridgeline_vm_head_test PRIVATE -static)
    list(APPEND RIDGELINE_VM_TARGETS ridgeline_vm_head_test)
    list(APPEND RIDGELINE_VM_GPIO_ARGS --head-test $<TARGET_FILE:ridgeline_vm_head_test>)
  endif()
else()
  message(STATUS "ridgeline: no static libgpiod (libgpiod.a, Debian: libgpiod-dev), so the VM test runs without the GPIO part")
  set(RIDGELINE_VM_GPIO_ARGS --no-gpio)
endif()

# The cache is build/vm-cache of the source tree, or $RIDGELINE_VM_CACHE (share one between
# clones to download the kernel once). scripts/vm-test exits 77 when it cannot get what it needs (no root for apt-get, a download
# failed): CTest reports that as skipped, with the reason in the output.
add_test(NAME ridgeline_vm_kernel_drivers
  COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/vm-test
          --v4l2-test $<TARGET_FILE:ridgeline_vm_v4l2_test> ${RIDGELINE_VM_GPIO_ARGS})
set_tests_properties(ridgeline_vm_kernel_drivers PROPERTIES
  LABELS vm
  SKIP_RETURN_CODE 77
  TIMEOUT 900
  # One VM at a time: two runs would share the cache folder.
  RESOURCE_LOCK ridgeline_vm
  # Among the longest (a VM boot and the head in it): started first (see tests/firmware's COST).
  COST 90)
