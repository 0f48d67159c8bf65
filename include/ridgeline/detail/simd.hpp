// ridgeline detail: which vector instruction set hot loops may use on this build.
//
// RIDGELINE_DETAIL_SIMD_SSE2 or RIDGELINE_DETAIL_SIMD_NEON is defined to 1 when the compiler
// targets that instruction set and RIDGELINE_ENABLE_SIMD is 1; otherwise neither is, and every
// loop takes its portable scalar form. Each SIMD form returns exactly what its scalar form does.
#ifndef RIDGELINE_DETAIL_SIMD_HPP
#define RIDGELINE_DETAIL_SIMD_HPP

#include <cstddef>

#include "ridgeline/config.hpp"

#if RIDGELINE_ENABLE_SIMD && (defined(__SSE2__) || defined(_M_X64))
#include <emmintrin.h>
#define RIDGELINE_DETAIL_SIMD_SSE2 1
#elif RIDGELINE_ENABLE_SIMD && defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#define RIDGELINE_DETAIL_SIMD_NEON 1
#endif

// RIDGELINE_DETAIL_SCAN_DISPATCH: 1 when the line scan (event_scan.hpp) chooses AVX2 or
// AVX-512 at run time (x86-64, GCC or Clang, RIDGELINE_ENABLE_DISPATCH, and the compiler does not
// already target AVX-512BW); immintrin.h then gives the wider intrinsics to target() functions.
#if defined(RIDGELINE_DETAIL_SIMD_SSE2) && RIDGELINE_ENABLE_DISPATCH && defined(__x86_64__) && \
    (defined(__GNUC__) || defined(__clang__)) && !defined(__AVX512BW__)
#define RIDGELINE_DETAIL_SCAN_DISPATCH 1
#else
#define RIDGELINE_DETAIL_SCAN_DISPATCH 0
#endif
#if defined(RIDGELINE_DETAIL_SIMD_SSE2) && (RIDGELINE_DETAIL_SCAN_DISPATCH || defined(__AVX2__))
#include <immintrin.h>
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

/// Asks for the cache lines of [p, p + bytes) to be read ahead (GCC and Clang; a no-op
/// elsewhere and where the core has no cache to fill). For rows of a frame fresh from memory
/// that a pass will read a few rows later: a pass that works on each row before it reads the
/// next one leaves the hardware prefetcher too little lead, and misses on every row.
inline void prefetch_bytes(const void* p, std::size_t bytes) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  const char* c = static_cast<const char*>(p);
  for (std::size_t b = 0; b < bytes; b += 64) __builtin_prefetch(c + b);
#else
  (void)p, (void)bytes;
#endif
}
}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_SIMD_HPP
