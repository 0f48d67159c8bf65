// The unit suites run the vector path the build targets, and the firmware-like build
// (ridgeline_tests_noexcept, RIDGELINE_TEST_EXPECT_SCALAR) the scalar one: a suite that passed on
// the wrong path would prove nothing about the one meant. The AArch64 build (scripts/cross-check)
// must take the NEON path, the x86-64 host builds the SSE2 one.
#include <doctest/doctest.h>

#include "ridgeline/detail/simd.hpp"

namespace ridgeline_test_simd_path {

#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
constexpr const char* simd_path = "vector path: sse2";
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
constexpr const char* simd_path = "vector path: neon";
#else
constexpr const char* simd_path = "vector path: scalar";
#endif

#if defined(RIDGELINE_TEST_EXPECT_SCALAR)
static_assert(!RIDGELINE_ENABLE_SIMD, "the scalar build must have RIDGELINE_ENABLE_SIMD=0");
#if defined(RIDGELINE_DETAIL_SIMD_SSE2) || defined(RIDGELINE_DETAIL_SIMD_NEON)
#error "the scalar build takes a SIMD path"
#endif
#elif defined(__aarch64__)
#if !defined(RIDGELINE_DETAIL_SIMD_NEON)
#error "the AArch64 build does not take the NEON path"
#endif
#elif defined(__x86_64__)
#if !defined(RIDGELINE_DETAIL_SIMD_SSE2)
#error "the x86-64 build does not take the SSE2 path"
#endif
#endif

// The checks are the #error lines above (a wrong path fails the build); this names the path in
// the test log.
TEST_CASE("simd: the build takes the path it is meant to test") {
  MESSAGE(doctest::String(simd_path));
}

}  // namespace ridgeline_test_simd_path
