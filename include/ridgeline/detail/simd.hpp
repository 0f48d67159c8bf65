// ridgeline detail: which vector instruction set hot loops may use on this build.
//
// RIDGELINE_DETAIL_SIMD_SSE2 or RIDGELINE_DETAIL_SIMD_NEON is defined to 1 when the compiler
// targets that instruction set and RIDGELINE_ENABLE_SIMD is 1; otherwise neither is, and every
// loop takes its portable scalar form. Each SIMD form returns exactly what its scalar form does.
#ifndef RIDGELINE_DETAIL_SIMD_HPP
#define RIDGELINE_DETAIL_SIMD_HPP

#include "ridgeline/config.hpp"

#if RIDGELINE_ENABLE_SIMD && (defined(__SSE2__) || defined(_M_X64))
#include <emmintrin.h>
#define RIDGELINE_DETAIL_SIMD_SSE2 1
#elif RIDGELINE_ENABLE_SIMD && defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#define RIDGELINE_DETAIL_SIMD_NEON 1
#endif

namespace ridgeline {
namespace detail {
/// The name of the vector path this build takes ("sse2", "neon" or "scalar").
constexpr const char* simd_path() noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  return "sse2";
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  return "neon";
#else
  return "scalar";
#endif
}
}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_SIMD_HPP
