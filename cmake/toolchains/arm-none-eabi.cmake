# Bare-metal Cortex-M with Debian's arm-none-eabi GCC and newlib(-nano). Not used directly:
# the per-core files (arm-none-eabi-cortex-m4f.cmake, ...) set RIDGELINE_CORTEX_M_FLAGS first.
#
# Everything here is what a firmware build of ridgeline needs: no exceptions, no RTTI, no
# thread-safe statics (there are no threads and the guards would pull in __cxa_guard_*), one
# section per function and object so that --gc-sections drops what is not called, newlib-nano,
# and no system calls beyond the ones the firmware provides (nosys).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar CACHE FILEPATH "")
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "")
set(CMAKE_NM arm-none-eabi-nm CACHE FILEPATH "")
# A test executable cannot link without the firmware's start-up code and linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

if(NOT DEFINED RIDGELINE_CORTEX_M_FLAGS)
  message(FATAL_ERROR "arm-none-eabi.cmake: use one of the per-core toolchain files "
                      "(cmake/toolchains/arm-none-eabi-cortex-m4f.cmake, ...)")
endif()
# try_compile projects re-read this file; they must see the same core.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES RIDGELINE_CORTEX_M_FLAGS RIDGELINE_CORTEX_M_NAME)

string(JOIN " " ridgeline_cm_common ${RIDGELINE_CORTEX_M_FLAGS}
       -ffunction-sections -fdata-sections)
set(CMAKE_C_FLAGS_INIT "${ridgeline_cm_common}")
set(CMAKE_CXX_FLAGS_INIT "${ridgeline_cm_common} -fno-exceptions -fno-rtti -fno-threadsafe-statics")
set(CMAKE_ASM_FLAGS_INIT "${ridgeline_cm_common}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections --specs=nano.specs --specs=nosys.specs")

# Libraries and headers only from the cross toolchain; programs (cmake -E, python) from the
# host. Packages from both: header-only ones (Eigen, doctest) are installed once for the host
# and serve every architecture.
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
