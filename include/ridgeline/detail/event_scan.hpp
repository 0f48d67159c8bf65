// ridgeline detail: does a block of 16 gradient samples hold a step of at least K?
//
// The gradient test of equation 7 only acts where |I[x+h] - I[x-1-h]| >= K*w (the difference of
// neighbouring box sums of width w = 2h+1). Most of a line is background, so a block test that
// rejects 16 samples at once lets the extractor run close to the speed of reading the frame.
// The SIMD and scalar forms answer exactly the same question; the caller decodes flagged blocks
// with one scalar routine, so results never depend on the path taken.
#ifndef RIDGELINE_DETAIL_EVENT_SCAN_HPP
#define RIDGELINE_DETAIL_EVENT_SCAN_HPP

#include <cstdint>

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

constexpr int event_block_px = 16;

/// Scalar form: true when any of hi[k] - lo[k], k < 16, has magnitude >= kw.
template <typename Pixel>
inline bool block_has_event_scalar(const Pixel* hi, const Pixel* lo, std::int32_t kw) noexcept {
  std::uint32_t any = 0;
  for (int k = 0; k < event_block_px; ++k) {
    const std::int32_t d = static_cast<std::int32_t>(hi[k]) - static_cast<std::int32_t>(lo[k]);
    any |= static_cast<std::uint32_t>(d >= kw) | static_cast<std::uint32_t>(d <= -kw);
  }
  return any != 0;
}

/// The name of the path block_has_event takes on this build ("sse2", "neon" or "scalar").
constexpr const char* event_scan_path() noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  return "sse2";
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  return "neon";
#else
  return "scalar";
#endif
}

/// 8-bit pixels. Precondition: 1 <= kw <= 255 (the caller skips lines where kw > 255, which
/// cannot hold a step).
inline bool block_has_event(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi));
  const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo));
  const __m128i absd = _mm_or_si128(_mm_subs_epu8(a, b), _mm_subs_epu8(b, a));
  // absd >= kw  <=>  saturating absd - (kw - 1) != 0; a lane is quiet when that difference is 0.
  const __m128i excess = _mm_subs_epu8(absd, _mm_set1_epi8(static_cast<char>(kw - 1)));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(excess, _mm_setzero_si128())) != 0xFFFF;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  const uint8x16_t absd = vabdq_u8(vld1q_u8(hi), vld1q_u8(lo));
  return vmaxvq_u8(vcgeq_u8(absd, vdupq_n_u8(static_cast<std::uint8_t>(kw)))) != 0;
#else
  return block_has_event_scalar(hi, lo, kw);
#endif
}

/// 16-bit pixels. Precondition: 1 <= kw <= 65535.
inline bool block_has_event(const std::uint16_t* hi, const std::uint16_t* lo, std::int32_t kw) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  const __m128i k1 = _mm_set1_epi16(static_cast<short>(kw - 1));
  const __m128i zero = _mm_setzero_si128();
  __m128i quiet = _mm_cmpeq_epi16(zero, zero);
  for (int half = 0; half < 2; ++half) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + 8 * half));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + 8 * half));
    const __m128i absd = _mm_or_si128(_mm_subs_epu16(a, b), _mm_subs_epu16(b, a));
    quiet = _mm_and_si128(quiet, _mm_cmpeq_epi16(_mm_subs_epu16(absd, k1), zero));
  }
  return _mm_movemask_epi8(quiet) != 0xFFFF;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  const uint16x8_t k = vdupq_n_u16(static_cast<std::uint16_t>(kw));
  const uint16x8_t h0 = vcgeq_u16(vabdq_u16(vld1q_u16(hi), vld1q_u16(lo)), k);
  const uint16x8_t h1 = vcgeq_u16(vabdq_u16(vld1q_u16(hi + 8), vld1q_u16(lo + 8)), k);
  return vmaxvq_u16(vorrq_u16(h0, h1)) != 0;
#else
  return block_has_event_scalar(hi, lo, kw);
#endif
}

}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_EVENT_SCAN_HPP
