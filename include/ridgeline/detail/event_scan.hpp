// ridgeline detail: where in a block of 16 gradient samples are the steps of at least K?
//
// The gradient test of equation 7 only acts where |I[x+h] - I[x-1-h]| >= K*w (the difference of
// neighbouring box sums of width w = 2h+1). Most of a line is background, so a block test that
// classifies 16 samples at once, as bit masks, lets the extractor run close to the speed of
// reading the frame. The SIMD forms return exactly the scalar form's masks (a test checks it on
// every build), so results never depend on the path taken.
#ifndef RIDGELINE_DETAIL_EVENT_SCAN_HPP
#define RIDGELINE_DETAIL_EVENT_SCAN_HPP

#include <cstdint>

#include "ridgeline/detail/event_scan_dsp.hpp"
#include "ridgeline/detail/simd.hpp"

namespace ridgeline {
namespace detail {

constexpr int event_block_px = 16;

/// The steps of one block: bit k of `rising` is set when hi[k] - lo[k] >= kw, bit k of
/// `falling` when lo[k] - hi[k] >= kw (k < 16).
struct event_masks {
  std::uint32_t rising = 0;
  std::uint32_t falling = 0;
  constexpr bool any() const noexcept { return (rising | falling) != 0; }
};

/// The scalar masks of the first n <= 16 samples: the definition the SIMD forms must match bit
/// for bit (n < 16 serves lines narrower than one block).
template <typename Pixel>
inline event_masks block_events_scalar_n(const Pixel* hi, const Pixel* lo, std::int32_t kw, std::int32_t n) noexcept {
  event_masks m;
  for (std::int32_t k = 0; k < n && k < event_block_px; ++k) {
    const std::int32_t d = static_cast<std::int32_t>(hi[k]) - static_cast<std::int32_t>(lo[k]);
    m.rising |= static_cast<std::uint32_t>(d >= kw) << k;
    m.falling |= static_cast<std::uint32_t>(d <= -kw) << k;
  }
  return m;
}

/// Scalar form of a whole block.
template <typename Pixel>
inline event_masks block_events_scalar(const Pixel* hi, const Pixel* lo, std::int32_t kw) noexcept {
  return block_events_scalar_n(hi, lo, kw, event_block_px);
}

/// The name of the path block_events takes on this build ("sse2", "neon", "dsp" or "scalar").
constexpr const char* event_scan_path() noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_DSP)
  return "dsp";  // 8-bit pixels only (event_scan_dsp.hpp); 16-bit ones take the scalar form
#else
  return simd_path();
#endif
}

/// 8-bit pixels. Precondition: 1 <= kw <= 255 (the caller skips lines where kw > 255, which
/// cannot hold a step).
inline event_masks block_events(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi));
  const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo));
  const __m128i k1 = _mm_set1_epi8(static_cast<char>(kw - 1));
  const __m128i zero = _mm_setzero_si128();
  // a - b >= kw  <=>  saturating (a -sat b) -sat (kw - 1) != 0.
  const __m128i up = _mm_subs_epu8(_mm_subs_epu8(a, b), k1);
  const __m128i down = _mm_subs_epu8(_mm_subs_epu8(b, a), k1);
  event_masks m;
  m.rising = ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(up, zero))) & 0xFFFFu;
  m.falling = ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(down, zero))) & 0xFFFFu;
  return m;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  const uint8x16_t a = vld1q_u8(hi);
  const uint8x16_t b = vld1q_u8(lo);
  const uint8x16_t k = vdupq_n_u8(static_cast<std::uint8_t>(kw));
  const uint8x16_t up = vcgeq_u8(vqsubq_u8(a, b), k);
  const uint8x16_t down = vcgeq_u8(vqsubq_u8(b, a), k);
  if (vmaxvq_u8(vorrq_u8(up, down)) == 0) return event_masks{};
  return block_events_scalar(hi, lo, kw);  // rare: a block that holds a step
#elif defined(RIDGELINE_DETAIL_SIMD_DSP)
  event_masks m;
  dsp::block_events(hi, lo, kw, m.rising, m.falling);
  return m;
#else
  return block_events_scalar(hi, lo, kw);
#endif
}

/// 16-bit pixels. Precondition: 1 <= kw <= 65535.
inline event_masks block_events(const std::uint16_t* hi, const std::uint16_t* lo, std::int32_t kw) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  const __m128i k1 = _mm_set1_epi16(static_cast<short>(kw - 1));
  const __m128i zero = _mm_setzero_si128();
  __m128i quiet_up[2], quiet_down[2];
  for (int half = 0; half < 2; ++half) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + 8 * half));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + 8 * half));
    quiet_up[half] = _mm_cmpeq_epi16(_mm_subs_epu16(_mm_subs_epu16(a, b), k1), zero);
    quiet_down[half] = _mm_cmpeq_epi16(_mm_subs_epu16(_mm_subs_epu16(b, a), k1), zero);
  }
  // Lanes are all-ones or all-zeros, so signed packing to bytes keeps them exact.
  event_masks m;
  m.rising = ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(quiet_up[0], quiet_up[1]))) & 0xFFFFu;
  m.falling = ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(quiet_down[0], quiet_down[1]))) & 0xFFFFu;
  return m;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  const uint16x8_t k = vdupq_n_u16(static_cast<std::uint16_t>(kw));
  const uint16x8_t h0 = vcgeq_u16(vabdq_u16(vld1q_u16(hi), vld1q_u16(lo)), k);
  const uint16x8_t h1 = vcgeq_u16(vabdq_u16(vld1q_u16(hi + 8), vld1q_u16(lo + 8)), k);
  if (vmaxvq_u16(vorrq_u16(h0, h1)) == 0) return event_masks{};
  return block_events_scalar(hi, lo, kw);
#else
  return block_events_scalar(hi, lo, kw);
#endif
}

/// True when any of the 2 * 16 samples from hi, lo holds a step of magnitude >= kw: a cheaper
/// test than block_events, run first on every pair of blocks; exact (same answer as the masks).
inline bool pair_has_event(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  const __m128i k1 = _mm_set1_epi8(static_cast<char>(kw - 1));
  const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi));
  const __m128i b0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo));
  const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + 16));
  const __m128i b1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + 16));
  const __m128i d0 = _mm_or_si128(_mm_subs_epu8(a0, b0), _mm_subs_epu8(b0, a0));
  const __m128i d1 = _mm_or_si128(_mm_subs_epu8(a1, b1), _mm_subs_epu8(b1, a1));
  const __m128i excess = _mm_subs_epu8(_mm_max_epu8(d0, d1), k1);
  return _mm_movemask_epi8(_mm_cmpeq_epi8(excess, _mm_setzero_si128())) != 0xFFFF;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  const uint8x16_t d0 = vabdq_u8(vld1q_u8(hi), vld1q_u8(lo));
  const uint8x16_t d1 = vabdq_u8(vld1q_u8(hi + 16), vld1q_u8(lo + 16));
  return vmaxvq_u8(vmaxq_u8(d0, d1)) >= static_cast<std::uint8_t>(kw);
#elif defined(RIDGELINE_DETAIL_SIMD_DSP)
  return dsp::pair_has_event(hi, lo, kw);
#else
  return block_events_scalar(hi, lo, kw).any() || block_events_scalar(hi + 16, lo + 16, kw).any();
#endif
}

inline bool pair_has_event(const std::uint16_t* hi, const std::uint16_t* lo, std::int32_t kw) noexcept {
  return block_events(hi, lo, kw).any() || block_events(hi + 16, lo + 16, kw).any();
}

}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_EVENT_SCAN_HPP
