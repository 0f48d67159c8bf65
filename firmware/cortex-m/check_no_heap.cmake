# cmake -DNM=<arm-none-eabi-nm> -DFILES=<elf or objects, ;-separated> -P check_no_heap.cmake
cmake_minimum_required(VERSION 3.16)
#
# Fails when any of the files defines or references a heap or exception-throwing symbol: the
# firmware promises to run without a heap and with -fno-exceptions, and a linked ELF that
# holds one of these has broken that promise, whatever the tests say.
set(forbidden
  malloc free calloc realloc memalign aligned_alloc posix_memalign
  _malloc_r _free_r _calloc_r _realloc_r _memalign_r _sbrk _sbrk_r
  __cxa_throw __cxa_allocate_exception __cxa_rethrow __cxa_begin_catch)
string(REPLACE ";" "|" alternatives "${forbidden}")
# The demangled C++ operators: operator new(unsigned int), operator delete[](void*), ...
set(pattern "^(${alternatives}|operator new.*|operator delete.*)$")

set(check no-heap)
include(${CMAKE_CURRENT_LIST_DIR}/find_symbols.cmake)
if(found)
  message(FATAL_ERROR "no-heap check: FAILED: ${found} in ${FILES}")
endif()
message(STATUS "no-heap check: OK, no heap or exception symbol in ${count} file(s)")
