# AArch64 Linux (a sensor head's application processor) with Debian's g++-aarch64-linux-gnu.
# Test executables run under qemu-user: binfmt_misc is not set up on the build machines, so
# CTest calls the emulator explicitly, with the cross sysroot for the dynamic loader.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64;-L;/usr/aarch64-linux-gnu)

set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
# BOTH: header-only packages (doctest, Eigen) are installed once for the host and serve every
# architecture; compiled libraries still come from the sysroot (LIBRARY ONLY above).
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
