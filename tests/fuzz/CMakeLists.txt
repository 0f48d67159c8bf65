# libFuzzer targets for the wire protocol (include/ridgeline/proto/): the frame decoder with every
# message decoder behind it, and the command parser. Built only with a clang whose
# -fsanitize=fuzzer links (Debian: package libclang-rt-<version>-dev, e.g. libclang-rt-14-dev);
# otherwise this folder adds nothing and says why.
#
# Each target is also a CTest test (label `fuzz`) that runs for RIDGELINE_FUZZ_SECONDS with a
# fixed seed, under AddressSanitizer and UndefinedBehaviorSanitizer; any crash, sanitizer report
# or broken invariant fails it. To fuzz longer by hand, keeping a corpus between runs:
#   build/fuzz/tests/fuzz/ridgeline_fuzz_frame_decoder -max_total_time=3600 -jobs=2 \
#       build/fuzz/tests/fuzz/corpus/fuzz_frame_decoder
# (or scripts/fuzz 3600). A crash leaves crash-<hash> in the working directory; run the target
# with that file as its only argument to reproduce it.
include(CheckCXXSourceCompiles)

set(RIDGELINE_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzz target runs as a CTest test")

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(STATUS "ridgeline: fuzz targets need clang (configure with -DCMAKE_CXX_COMPILER=clang++); left out")
  return()
endif()

set(RIDGELINE_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer,address,undefined")
check_cxx_source_compiles([=[
#include <cstddef>
#include <cstdint>
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }
]=] RIDGELINE_HAVE_LIBFUZZER)
unset(CMAKE_REQUIRED_FLAGS)
if(NOT RIDGELINE_HAVE_LIBFUZZER)
  message(STATUS "ridgeline: ${CMAKE_CXX_COMPILER} cannot link -fsanitize=fuzzer (Debian: install "
                 "libclang-rt-${CMAKE_CXX_COMPILER_VERSION_MAJOR}-dev); fuzz targets left out")
  return()
endif()

foreach(name IN ITEMS fuzz_frame_decoder fuzz_command_parser)
  set(target ridgeline_${name})
  add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${target} PRIVATE ridgeline::ridgeline)
  target_compile_options(${target} PRIVATE ${RIDGELINE_FUZZ_FLAGS} -g -O1 -Wall -Wextra -Werror
                                           -fno-exceptions -fno-rtti)
  target_link_options(${target} PRIVATE ${RIDGELINE_FUZZ_FLAGS})
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  # A corpus per target in the build tree: it grows over runs and is never committed.
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME ${target}
           COMMAND ${target} -max_total_time=${RIDGELINE_FUZZ_SECONDS} -seed=1 -print_final_stats=1 ${corpus})
  set_tests_properties(${target} PROPERTIES
    LABELS fuzz
    TIMEOUT 600
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1")
endforeach()
message(STATUS "ridgeline: fuzz targets built; each runs ${RIDGELINE_FUZZ_SECONDS} s under CTest (label fuzz)")
