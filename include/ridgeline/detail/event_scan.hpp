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

/// The name of the path block_events and pair_has_event take on this build ("sse2", "neon",
/// "dsp" or "scalar"): the baseline; the line scan (scan_events below) may take a wider one.
constexpr const char* event_scan_path() noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_DSP)
  return "dsp";  // 8-bit pixels only (event_scan_dsp.hpp); 16-bit ones take the scalar form
#else
  return simd_path();
#endif
}

#if defined(RIDGELINE_DETAIL_SIMD_NEON)
/// The bit masks of two vectors of 16 all-ones / all-zeros lanes (NEON has no movemask): each
/// lane ANDed with its bit's weight (1 .. 128 in each half), then three pairwise adds sum each
/// half of each into one byte (at most 255: exact): bytes r0-7, r8-15, f0-7, f8-15 of lane 0.
inline event_masks neon_masks(uint8x16_t up, uint8x16_t down) noexcept {
  static constexpr std::uint8_t weights[16] = {1, 2, 4, 8, 16, 32, 64, 128, 1, 2, 4, 8, 16, 32, 64, 128};
  const uint8x16_t w = vld1q_u8(weights);
  uint8x16_t s = vpaddq_u8(vandq_u8(up, w), vandq_u8(down, w));
  s = vpaddq_u8(s, s);
  s = vpaddq_u8(s, s);
  const std::uint32_t v = vgetq_lane_u32(vreinterpretq_u32_u8(s), 0);
  event_masks m;
  m.rising = v & 0xFFFFu;
  m.falling = v >> 16;
  return m;
}
#endif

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
  return neon_masks(vcgeq_u8(vqsubq_u8(a, b), k), vcgeq_u8(vqsubq_u8(b, a), k));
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
  const uint16x8_t a0 = vld1q_u16(hi), b0 = vld1q_u16(lo), a1 = vld1q_u16(hi + 8), b1 = vld1q_u16(lo + 8);
  // Lanes all-ones or all-zeros: narrowing to bytes keeps them.
  const uint8x16_t up = vcombine_u8(vmovn_u16(vcgeq_u16(vqsubq_u16(a0, b0), k)), vmovn_u16(vcgeq_u16(vqsubq_u16(a1, b1), k)));
  const uint8x16_t down = vcombine_u8(vmovn_u16(vcgeq_u16(vqsubq_u16(b0, a0), k)), vmovn_u16(vcgeq_u16(vqsubq_u16(b1, a1), k)));
  return neon_masks(up, down);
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


// ---------------------------------------------------------------------------------------------
// The scan of a whole line: scan_events(hi, lo, count, kw, f) calls f(j, rising, falling) for
// every word of samples that holds a step, in increasing j: bit k of the masks (std::uint32_t or
// std::uint64_t, by the path) is sample j + k, the words' bits never overlap, so the events come
// out in x order exactly as block_events_scalar defines them, whatever path runs.
//
// Paths (scan_path): scalar (block_events_scalar), sse2 / neon (block_events, pair_has_event:
// the baseline vector ISA), avx2 (64 samples a word), avx512 (AVX-512BW: 128 samples a test,
// 64-bit words). Which runs: the widest the compiler targets (-march: __AVX2__, __AVX512BW__),
// or, when RIDGELINE_ENABLE_DISPATCH is 1 on x86-64 GCC/Clang, the widest the CPU has, chosen
// once (__builtin_cpu_supports) and cached; set_scan_path forces one (tests, benchmarks). The
// AVX2 and AVX-512 scans of a dispatching build are whole-line functions compiled with
// __attribute__((target(...))), called once per line (per 4096 samples), that write their
// words to a small buffer on the stack; the caller's decode stays default-target code.
// ---------------------------------------------------------------------------------------------

/// The vector paths of the line scan, narrowest first.
enum class scan_path : std::uint8_t { scalar, sse2, neon, avx2, avx512 };

constexpr const char* scan_path_name(scan_path p) noexcept {
  switch (p) {
    case scan_path::scalar: return "scalar";
    case scan_path::sse2: return "sse2";
    case scan_path::neon: return "neon";
    case scan_path::avx2: return "avx2";
    case scan_path::avx512: return "avx512";
  }
  return "?";
}

/// The index of the lowest set bit of a non-zero mask.
template <typename Mask>
inline int mask_ctz(Mask m) noexcept {
  if constexpr (sizeof(Mask) <= sizeof(unsigned)) return __builtin_ctz(static_cast<unsigned>(m));
  else return __builtin_ctzll(static_cast<unsigned long long>(m));
}

/// The scalar definition, two blocks (32 samples) a word.
struct scan_isa_scalar {
  template <typename Pixel>
  static constexpr std::int32_t word_px() noexcept { return 2 * event_block_px; }
  template <typename Pixel, typename F>
  static void word(const Pixel* hi, const Pixel* lo, std::int32_t kw, std::int32_t j, F& f) noexcept {
    const event_masks a = block_events_scalar(hi + j, lo + j, kw);
    const event_masks b = block_events_scalar(hi + j + event_block_px, lo + j + event_block_px, kw);
    if (a.any() || b.any()) f(j, a.rising | (b.rising << 16), a.falling | (b.falling << 16));
  }
};

/// The baseline vector ISA of the build (SSE2, NEON; scalar without one): pair_has_event over
/// 32 samples, then the two blocks' masks.
struct scan_isa_base {
  template <typename Pixel>
  static constexpr std::int32_t word_px() noexcept { return 2 * event_block_px; }
  template <typename Pixel, typename F>
  static void word(const Pixel* hi, const Pixel* lo, std::int32_t kw, std::int32_t j, F& f) noexcept {
    if (!pair_has_event(hi + j, lo + j, kw)) return;  // most of a line: background
    const event_masks a = block_events(hi + j, lo + j, kw);
    const event_masks b = block_events(hi + j + event_block_px, lo + j + event_block_px, kw);
    f(j, a.rising | (b.rising << 16), a.falling | (b.falling << 16));
  }
};

/// One block (16 samples) a word, by block_events: the tail of a line shorter than 32 samples.
struct scan_isa_block {
  template <typename Pixel>
  static constexpr std::int32_t word_px() noexcept { return event_block_px; }
  template <typename Pixel, typename F>
  static void word(const Pixel* hi, const Pixel* lo, std::int32_t kw, std::int32_t j, F& f) noexcept {
    const event_masks m = block_events(hi + j, lo + j, kw);
    if (m.any()) f(j, m.rising, m.falling);
  }
};

template <typename Isa> struct scan_narrower { using type = scan_isa_block; };

// The whole-line scan is forced inline, so that in a dispatched build it and the words of the
// ISA inline into the one target() function per line (scan_chunk_avx2, scan_chunk_avx512).
#define RIDGELINE_DETAIL_SCAN_INLINE RIDGELINE_ALWAYS_INLINE

/// scan_events on one ISA: whole words, then a last word that overlaps the one before (the
/// samples already seen masked off); a line shorter than one word goes to the next narrower ISA
/// (NARROW), one shorter than a block to block_events_scalar_n. A macro, as the body of
/// scan_line and of the target() scans of a dispatched build (GCC will not inline a target()
/// word into a default-target loop, even one that is itself inlined into a target() function).
#define RIDGELINE_DETAIL_SCAN_LINE_BODY(ISA, NARROW)                                  \
  constexpr std::int32_t wpx = ISA::template word_px<Pixel>();                       \
  if (count < wpx) {                                                                 \
    NARROW;                                                                          \
    return;                                                                          \
  }                                                                                  \
  std::int32_t j = 0;                                                                \
  for (; j + wpx <= count; j += wpx) ISA::word(hi, lo, kw, j, f);                    \
  if (j == count) return;                                                            \
  const std::int32_t seen = j;                                                       \
  auto fresh = [&f, seen](std::int32_t jb, auto rising, auto falling) noexcept {     \
    using mask = decltype(rising);                                                   \
    constexpr std::int32_t bits = static_cast<std::int32_t>(8 * sizeof(mask));       \
    if (jb + bits <= seen) return;                                                   \
    if (jb < seen) {                                                                 \
      const mask keep = static_cast<mask>(~((static_cast<mask>(1) << (seen - jb)) - 1u)); \
      rising &= keep;                                                                \
      falling &= keep;                                                               \
      if ((rising | falling) == 0) return;                                           \
    }                                                                                \
    f(jb, rising, falling);                                                          \
  };                                                                                 \
  ISA::word(hi, lo, kw, count - wpx, fresh)

template <typename Isa, typename Pixel, typename F>
RIDGELINE_DETAIL_SCAN_INLINE void scan_line(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw,
                                            F& f) noexcept;

/// A line shorter than one word of Isa.
template <typename Isa, typename Pixel, typename F>
RIDGELINE_DETAIL_SCAN_INLINE void scan_short(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw,
                                             F& f) noexcept {
  if constexpr (Isa::template word_px<Pixel>() <= event_block_px) {
    if (count <= 0) return;
    const event_masks m = block_events_scalar_n(hi, lo, kw, count);
    if (m.any()) f(0, m.rising, m.falling);
  } else {
    scan_line<typename scan_narrower<Isa>::type>(hi, lo, count, kw, f);
  }
}

template <typename Isa, typename Pixel, typename F>
RIDGELINE_DETAIL_SCAN_INLINE void scan_line(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw,
                                            F& f) noexcept {
  RIDGELINE_DETAIL_SCAN_LINE_BODY(Isa, (scan_short<Isa>(hi, lo, count, kw, f)));
}

#if RIDGELINE_ENABLE_SIMD && defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define RIDGELINE_DETAIL_SCAN_X86 1
#if RIDGELINE_DETAIL_SCAN_DISPATCH
#define RIDGELINE_DETAIL_TARGET_AVX2 __attribute__((target("avx2")))
#define RIDGELINE_DETAIL_TARGET_AVX512 __attribute__((target("avx2,avx512f,avx512bw")))
#else
#define RIDGELINE_DETAIL_TARGET_AVX2
#define RIDGELINE_DETAIL_TARGET_AVX512
#endif
#endif

#if defined(RIDGELINE_DETAIL_SCAN_X86) && (RIDGELINE_DETAIL_SCAN_DISPATCH || defined(__AVX2__))
#define RIDGELINE_DETAIL_SCAN_AVX2 1
/// AVX2: 64 samples a word (two 32-byte vectors of 8-bit samples, four of 16-bit ones), one
/// test of all 64 (the larger of the two saturating differences against kw - 1), then the masks.
struct scan_isa_avx2 {
  template <typename Pixel>
  static constexpr std::int32_t word_px() noexcept { return 64; }
  // The lanes of 32 8-bit differences d with d -sat (kw - 1) != 0.
  RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_DETAIL_SCAN_INLINE static std::uint32_t bits8(__m256i d, __m256i k1) noexcept {
    return ~static_cast<std::uint32_t>(
        _mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_subs_epu8(d, k1), _mm256_setzero_si256())));
  }
  // The same of 2 x 16 16-bit differences: lanes all-ones or all-zeros, so signed packing to
  // bytes keeps them; packs works per 128-bit half, the permute puts the quarters in order.
  RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_DETAIL_SCAN_INLINE static std::uint32_t bits16(__m256i d0, __m256i d1, __m256i k1) noexcept {
    const __m256i zero = _mm256_setzero_si256();
    const __m256i q0 = _mm256_cmpeq_epi16(_mm256_subs_epu16(d0, k1), zero);
    const __m256i q1 = _mm256_cmpeq_epi16(_mm256_subs_epu16(d1, k1), zero);
    return ~static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_permute4x64_epi64(_mm256_packs_epi16(q0, q1), 0xD8)));
  }
  template <typename F>
  RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_DETAIL_SCAN_INLINE static void word(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw,
                                                std::int32_t j, F& f) noexcept {
    const __m256i k1 = _mm256_set1_epi8(static_cast<char>(kw - 1));
    const __m256i a0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(hi + j));
    const __m256i b0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lo + j));
    const __m256i a1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(hi + j + 32));
    const __m256i b1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lo + j + 32));
    const __m256i up0 = _mm256_subs_epu8(a0, b0), down0 = _mm256_subs_epu8(b0, a0);
    const __m256i up1 = _mm256_subs_epu8(a1, b1), down1 = _mm256_subs_epu8(b1, a1);
    // a - b >= kw  <=>  (a -sat b) -sat (kw - 1) != 0.
    const __m256i excess = _mm256_subs_epu8(_mm256_max_epu8(_mm256_or_si256(up0, down0), _mm256_or_si256(up1, down1)), k1);
    if (_mm256_testz_si256(excess, excess)) return;
    const std::uint64_t rising = bits8(up0, k1) | static_cast<std::uint64_t>(bits8(up1, k1)) << 32;
    const std::uint64_t falling = bits8(down0, k1) | static_cast<std::uint64_t>(bits8(down1, k1)) << 32;
    f(j, rising, falling);
  }
  template <typename F>
  RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_DETAIL_SCAN_INLINE static void word(const std::uint16_t* hi, const std::uint16_t* lo, std::int32_t kw,
                                                std::int32_t j, F& f) noexcept {
    const __m256i k1 = _mm256_set1_epi16(static_cast<short>(kw - 1));
    __m256i up[4], down[4];
    for (int i = 0; i < 4; ++i) {
      const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(hi + j + 16 * i));
      const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lo + j + 16 * i));
      up[i] = _mm256_subs_epu16(a, b);
      down[i] = _mm256_subs_epu16(b, a);
    }
    const __m256i d01 = _mm256_max_epu16(_mm256_or_si256(up[0], down[0]), _mm256_or_si256(up[1], down[1]));
    const __m256i d23 = _mm256_max_epu16(_mm256_or_si256(up[2], down[2]), _mm256_or_si256(up[3], down[3]));
    const __m256i excess = _mm256_subs_epu16(_mm256_max_epu16(d01, d23), k1);
    if (_mm256_testz_si256(excess, excess)) return;
    const std::uint64_t rising = bits16(up[0], up[1], k1) | static_cast<std::uint64_t>(bits16(up[2], up[3], k1)) << 32;
    const std::uint64_t falling =
        bits16(down[0], down[1], k1) | static_cast<std::uint64_t>(bits16(down[2], down[3], k1)) << 32;
    f(j, rising, falling);
  }
};
#endif

#if defined(RIDGELINE_DETAIL_SCAN_X86) && (RIDGELINE_DETAIL_SCAN_DISPATCH || defined(__AVX512BW__))
#define RIDGELINE_DETAIL_SCAN_AVX512 1
/// AVX-512BW: 8-bit samples 128 a test (two 64-byte vectors), 16-bit ones 64; the masks come
/// straight from the compares (vpcmpub into k registers), 64 samples a word.
struct scan_isa_avx512 {
  template <typename Pixel>
  static constexpr std::int32_t word_px() noexcept { return sizeof(Pixel) == 1 ? 128 : 64; }
  template <typename F>
  RIDGELINE_DETAIL_TARGET_AVX512 RIDGELINE_DETAIL_SCAN_INLINE static void word(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw,
                                                  std::int32_t j, F& f) noexcept {
    const __m512i k = _mm512_set1_epi8(static_cast<char>(kw));
    const __m512i a0 = _mm512_loadu_si512(hi + j), b0 = _mm512_loadu_si512(lo + j);
    const __m512i a1 = _mm512_loadu_si512(hi + j + 64), b1 = _mm512_loadu_si512(lo + j + 64);
    const __m512i up0 = _mm512_subs_epu8(a0, b0), down0 = _mm512_subs_epu8(b0, a0);
    const __m512i up1 = _mm512_subs_epu8(a1, b1), down1 = _mm512_subs_epu8(b1, a1);
    const __m512i d = _mm512_max_epu8(_mm512_or_si512(up0, down0), _mm512_or_si512(up1, down1));
    if (_mm512_cmpge_epu8_mask(d, k) == 0) return;
    const std::uint64_t r0 = _mm512_cmpge_epu8_mask(up0, k), f0 = _mm512_cmpge_epu8_mask(down0, k);
    const std::uint64_t r1 = _mm512_cmpge_epu8_mask(up1, k), f1 = _mm512_cmpge_epu8_mask(down1, k);
    if ((r0 | f0) != 0) f(j, r0, f0);
    if ((r1 | f1) != 0) f(j + 64, r1, f1);
  }
  template <typename F>
  RIDGELINE_DETAIL_TARGET_AVX512 RIDGELINE_DETAIL_SCAN_INLINE static void word(const std::uint16_t* hi, const std::uint16_t* lo, std::int32_t kw,
                                                  std::int32_t j, F& f) noexcept {
    const __m512i k = _mm512_set1_epi16(static_cast<short>(kw));
    const __m512i a0 = _mm512_loadu_si512(hi + j), b0 = _mm512_loadu_si512(lo + j);
    const __m512i a1 = _mm512_loadu_si512(hi + j + 32), b1 = _mm512_loadu_si512(lo + j + 32);
    const __m512i up0 = _mm512_subs_epu16(a0, b0), down0 = _mm512_subs_epu16(b0, a0);
    const __m512i up1 = _mm512_subs_epu16(a1, b1), down1 = _mm512_subs_epu16(b1, a1);
    const __m512i d = _mm512_max_epu16(_mm512_or_si512(up0, down0), _mm512_or_si512(up1, down1));
    if (_mm512_cmpge_epu16_mask(d, k) == 0) return;
    const std::uint64_t rising = static_cast<std::uint64_t>(_mm512_cmpge_epu16_mask(up0, k)) |
                                 static_cast<std::uint64_t>(_mm512_cmpge_epu16_mask(up1, k)) << 32;
    const std::uint64_t falling = static_cast<std::uint64_t>(_mm512_cmpge_epu16_mask(down0, k)) |
                                  static_cast<std::uint64_t>(_mm512_cmpge_epu16_mask(down1, k)) << 32;
    f(j, rising, falling);
  }
};
template <> struct scan_narrower<scan_isa_avx512> { using type = scan_isa_avx2; };
#endif

#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
template <> struct scan_narrower<scan_isa_avx2> { using type = scan_isa_base; };
#endif

/// The path the compiler targets (no dispatch): the widest of avx512, avx2, then the baseline.
constexpr scan_path compiled_scan_path() noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2) && defined(__AVX512BW__)
  return scan_path::avx512;
#elif defined(RIDGELINE_DETAIL_SIMD_SSE2) && defined(__AVX2__)
  return scan_path::avx2;
#elif defined(RIDGELINE_DETAIL_SIMD_SSE2)
  return scan_path::sse2;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  return scan_path::neon;
#else
  return scan_path::scalar;
#endif
}

/// Whether path p can run here: compiled in, and (dispatching builds) present on this CPU.
inline bool scan_path_available(scan_path p) noexcept {
  switch (p) {
    case scan_path::scalar: return true;
    case scan_path::sse2: return compiled_scan_path() >= scan_path::sse2 && compiled_scan_path() != scan_path::neon;
    case scan_path::neon: return compiled_scan_path() == scan_path::neon;
    case scan_path::avx2:
    case scan_path::avx512:
      if (compiled_scan_path() >= p) return true;
#if RIDGELINE_DETAIL_SCAN_DISPATCH
      return p == scan_path::avx2 ? __builtin_cpu_supports("avx2") != 0
                                  : (__builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512bw") != 0);
#else
      return false;
#endif
  }
  return false;
}

/// The widest path available here.
inline scan_path best_scan_path() noexcept {
#if RIDGELINE_DETAIL_SCAN_DISPATCH
  if (scan_path_available(scan_path::avx512)) return scan_path::avx512;
  if (scan_path_available(scan_path::avx2)) return scan_path::avx2;
#endif
  return compiled_scan_path();
}

inline scan_path& scan_path_ref() noexcept {
#if RIDGELINE_DETAIL_SCAN_DISPATCH
  static scan_path p = best_scan_path();  // chosen once (cpuid), then a load per line
#else
  static scan_path p = compiled_scan_path();  // a constant: no guard, no cpuid
#endif
  return p;
}

/// The path scan_events takes.
inline scan_path active_scan_path() noexcept { return scan_path_ref(); }

/// Forces the path scan_events takes (tests, benchmarks; not while another thread scans).
/// False, and nothing changed, when p cannot run here.
inline bool set_scan_path(scan_path p) noexcept {
  if (!scan_path_available(p)) return false;
  scan_path_ref() = p;
  return true;
}

/// The words of a dispatched scan: bit k of the masks is sample j + k.
struct event_word {
  std::int32_t j;
  std::uint64_t rising;
  std::uint64_t falling;
};
/// Samples per call of a dispatched whole-line scan, and the words it can return: 64 whole
/// words, two of an overlapping last word.
constexpr std::int32_t event_chunk_px = 4096;
constexpr std::int32_t event_chunk_words = event_chunk_px / 64 + 2;

#if RIDGELINE_DETAIL_SCAN_DISPATCH
struct scan_chunk_sink {
  event_word* out;
  std::int32_t n;
  template <typename M>
  void operator()(std::int32_t j, M rising, M falling) noexcept { out[n++] = event_word{j, rising, falling}; }
};
// The whole-line scans of a dispatched build, one target() function per ISA and pixel type.
template <typename Pixel, typename F>
RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_DETAIL_SCAN_INLINE void scan_line_avx2(const Pixel* hi, const Pixel* lo,
                                                                              std::int32_t count, std::int32_t kw,
                                                                              F& f) noexcept {
  RIDGELINE_DETAIL_SCAN_LINE_BODY(scan_isa_avx2, (scan_line<scan_isa_base>(hi, lo, count, kw, f)));
}
template <typename Pixel, typename F>
RIDGELINE_DETAIL_TARGET_AVX512 RIDGELINE_DETAIL_SCAN_INLINE void scan_line_avx512(const Pixel* hi, const Pixel* lo,
                                                                                  std::int32_t count, std::int32_t kw,
                                                                                  F& f) noexcept {
  RIDGELINE_DETAIL_SCAN_LINE_BODY(scan_isa_avx512, (scan_line_avx2(hi, lo, count, kw, f)));
}
template <typename Pixel>
RIDGELINE_DETAIL_TARGET_AVX2 inline std::int32_t scan_chunk_avx2(const Pixel* hi, const Pixel* lo, std::int32_t count,
                                                                 std::int32_t kw, event_word* out) noexcept {
  scan_chunk_sink sink{out, 0};
  scan_line_avx2(hi, lo, count, kw, sink);
  return sink.n;
}
template <typename Pixel>
RIDGELINE_DETAIL_TARGET_AVX512 inline std::int32_t scan_chunk_avx512(const Pixel* hi, const Pixel* lo,
                                                                     std::int32_t count, std::int32_t kw,
                                                                     event_word* out) noexcept {
  scan_chunk_sink sink{out, 0};
  scan_line_avx512(hi, lo, count, kw, sink);
  return sink.n;
}
#endif
#undef RIDGELINE_DETAIL_SCAN_LINE_BODY

/// The line scan (see above) on `path` (one that scan_path_available allows): the samples
/// j < count of hi, lo, kw as block_events asks; f(j, rising, falling) for every word that holds
/// a step, in increasing j. One branch on the path per call, none per word.
template <typename Pixel, typename F>
inline void scan_events(scan_path path, const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw,
                        F&& f) noexcept {
#if RIDGELINE_DETAIL_SCAN_DISPATCH
  if (path >= scan_path::avx2) {
    event_word words[event_chunk_words];
    for (std::int32_t c = 0; c < count; c += event_chunk_px) {
      const std::int32_t n = count - c < event_chunk_px ? count - c : event_chunk_px;
      const std::int32_t got = path == scan_path::avx512 ? scan_chunk_avx512(hi + c, lo + c, n, kw, words)
                                                         : scan_chunk_avx2(hi + c, lo + c, n, kw, words);
      for (std::int32_t i = 0; i < got; ++i) f(c + words[i].j, words[i].rising, words[i].falling);
    }
    return;
  }
#else
#if defined(RIDGELINE_DETAIL_SCAN_AVX512)
  if (path == scan_path::avx512) return scan_line<scan_isa_avx512>(hi, lo, count, kw, f);
#endif
#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
  if (path == scan_path::avx2) return scan_line<scan_isa_avx2>(hi, lo, count, kw, f);
#endif
#endif
  // A build without a vector ISA has only the baseline (which an ARMv7E-M build may give DSP code).
  if (compiled_scan_path() != scan_path::scalar && path == scan_path::scalar)
    return scan_line<scan_isa_scalar>(hi, lo, count, kw, f);
  scan_line<scan_isa_base>(hi, lo, count, kw, f);
}

/// The line scan on the active path.
template <typename Pixel, typename F>
inline void scan_events(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw, F&& f) noexcept {
  scan_events(active_scan_path(), hi, lo, count, kw, f);
}

}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_EVENT_SCAN_HPP
