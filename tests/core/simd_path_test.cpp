// The unit suites run the vector path the build targets, and the firmware-like build
// (ridgeline_tests_noexcept, RIDGELINE_TEST_EXPECT_SCALAR) the scalar one: a suite that passed on
// the wrong path would prove nothing about the one meant. The AArch64 build (scripts/cross-check)
// must take the NEON path, the x86-64 host builds the SSE2 one.
#include <doctest/doctest.h>

#include <string>

#include "ridgeline/detail/event_scan.hpp"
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
static_assert(!RIDGELINE_DETAIL_SCAN_DISPATCH, "the scalar build must not dispatch");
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

// The line scan's path (event_scan.hpp): the scalar build scalar, AArch64 NEON, an x86-64 GCC or
// Clang build the widest of SSE2, AVX2 and AVX-512BW that the CPU has (dispatch), or what -march
// gives when dispatch is off or the compiler already targets AVX-512BW.
TEST_CASE("simd: the line scan takes the widest path it may") {
  using ridgeline::detail::scan_path;
  const scan_path active = ridgeline::detail::active_scan_path();
  MESSAGE(doctest::String((std::string("line scan path: ") + ridgeline::detail::scan_path_name(active)).c_str()));
#if defined(RIDGELINE_TEST_EXPECT_SCALAR)
  CHECK(active == scan_path::scalar);
#elif defined(__aarch64__)
  CHECK(active == scan_path::neon);
#elif defined(__x86_64__) && RIDGELINE_DETAIL_SCAN_DISPATCH
  const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
#if defined(__AVX2__)
  const bool avx2 = true;
#else
  const bool avx2 = __builtin_cpu_supports("avx2");
#endif
  CHECK(active == (avx512 ? scan_path::avx512 : (avx2 ? scan_path::avx2 : scan_path::sse2)));
#elif defined(__x86_64__)
  CHECK(active == ridgeline::detail::compiled_scan_path());
#endif
}

// The checks are the #error lines above (a wrong path fails the build); this names the path in
// the test log.
TEST_CASE("simd: the build takes the path it is meant to test") {
  MESSAGE(doctest::String(simd_path));
}

}  // namespace ridgeline_test_simd_path
