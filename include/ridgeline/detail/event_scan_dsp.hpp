// ridgeline detail: the event scan of 8-bit pixels four samples per 32-bit word, with the
// ARMv7E-M DSP (SIMD32) instructions of the Cortex-M4 and M7.
//
// A Cortex-M4F has no vector unit, and the scalar scan costs about 29 instructions per sample
// (7300 of a 256-px row's 8800). Its SIMD32 instructions work on the four bytes of a register:
// UQSUB8 is a saturating byte subtraction, UQADD8 a saturating byte addition. With them
// a - b >= kw for each byte is (a -sat b) -sat (kw - 1) != 0, as in the SSE2 form, so a word of
// four samples costs two loads and a handful of instructions. The masks are exactly those of
// block_events_scalar (event_scan.hpp): the functions here are the definition's arithmetic on
// bytes, and a host test runs them, with the byte operations emulated, against the scalar form
// on random data; under qemu the firmware's profile is compared with the host's.
//
// RIDGELINE_DETAIL_SIMD_DSP is defined to 1 where the compiler offers the instructions
// (__ARM_FEATURE_SIMD32: ARMv7E-M, also ARMv7-A/R in 32-bit state) and RIDGELINE_ENABLE_SIMD
// is 1; event_scan.hpp then takes these forms. Elsewhere the same functions compile with
// portable byte loops in place of the instructions (for the tests; no path uses them).
#ifndef RIDGELINE_DETAIL_EVENT_SCAN_DSP_HPP
#define RIDGELINE_DETAIL_EVENT_SCAN_DSP_HPP

#include <cstdint>
#include <cstring>

#include "ridgeline/config.hpp"

#if RIDGELINE_ENABLE_SIMD && defined(__ARM_FEATURE_SIMD32) && __ARM_FEATURE_SIMD32 && !defined(__aarch64__)
#include <arm_acle.h>
#define RIDGELINE_DETAIL_SIMD_DSP 1
#endif

// Unrolled even at -Os (as firmware builds): the loops are short and the loop counter, the
// address increments and a spilled constant otherwise cost as much as the work (11 instead
// of 7 instructions per word).
#if defined(__clang__)
#define RIDGELINE_DSP_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define RIDGELINE_DSP_UNROLL _Pragma("GCC unroll 8")
#else
#define RIDGELINE_DSP_UNROLL
#endif

namespace ridgeline {
namespace detail {
namespace dsp {

/// Four pixels as one little-endian word (byte k = p[k]); an unaligned load on ARMv7E-M.
inline std::uint32_t load_word(const std::uint8_t* p) noexcept {
  std::uint32_t w;
  std::memcpy(&w, p, sizeof w);
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
  w = __builtin_bswap32(w);
#endif
  return w;
}

/// Byte-wise saturating a - b (UQSUB8).
inline std::uint32_t uqsub8(std::uint32_t a, std::uint32_t b) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_DSP)
  return __uqsub8(a, b);
#else
  std::uint32_t r = 0;
  for (int s = 0; s < 32; s += 8) {
    const std::uint32_t x = (a >> s) & 0xFFu, y = (b >> s) & 0xFFu;
    r |= (x > y ? x - y : 0u) << s;
  }
  return r;
#endif
}

/// Byte-wise saturating a + b (UQADD8).
inline std::uint32_t uqadd8(std::uint32_t a, std::uint32_t b) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_DSP)
  return __uqadd8(a, b);
#else
  std::uint32_t r = 0;
  for (int s = 0; s < 32; s += 8) {
    const std::uint32_t t = ((a >> s) & 0xFFu) + ((b >> s) & 0xFFu);
    r |= (t > 0xFFu ? 0xFFu : t) << s;
  }
  return r;
#endif
}

/// Bits 0..3: which bytes of `e` are non-zero. UQADD8 with 0x7F lifts every non-zero byte to
/// >= 0x80; the four top bits (7, 15, 23, 31), multiplied by 2^21 + 2^14 + 2^7 + 1, land on bits
/// 28..31 without carries (every partial product takes a bit position of its own).
inline std::uint32_t nonzero_bytes(std::uint32_t e) noexcept {
  const std::uint32_t top = uqadd8(e, 0x7F7F7F7Fu) & 0x80808080u;
  return (top * 0x00204081u) >> 28;
}

/// The masks of block_events_scalar over 16 samples: bit k of `rising` when hi[k] - lo[k] >=
/// kw, of `falling` when lo[k] - hi[k] >= kw. Precondition: 1 <= kw <= 255.
inline void block_events(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw, std::uint32_t& rising,
                         std::uint32_t& falling) noexcept {
  const std::uint32_t k1 = 0x01010101u * static_cast<std::uint32_t>(kw - 1);
  std::uint32_t up = 0, down = 0;
  RIDGELINE_DSP_UNROLL
  for (int i = 0; i < 4; ++i) {
    const std::uint32_t a = load_word(hi + 4 * i);
    const std::uint32_t b = load_word(lo + 4 * i);
    // a - b >= kw  <=>  (a -sat b) -sat (kw - 1) != 0 (as the SSE2 form).
    up |= nonzero_bytes(uqsub8(uqsub8(a, b), k1)) << (4 * i);
    down |= nonzero_bytes(uqsub8(uqsub8(b, a), k1)) << (4 * i);
  }
  rising = up;
  falling = down;
}

/// True when any of the 2 * 16 samples from hi, lo holds a step of magnitude >= kw (the
/// pair test of event_scan.hpp; exact). |a - b| per byte is (a -sat b) | (b -sat a); their
/// excess over kw - 1, OR-ed over the eight words, is non-zero exactly when one reaches kw.
inline bool pair_has_event(const std::uint8_t* hi, const std::uint8_t* lo, std::int32_t kw) noexcept {
  const std::uint32_t k1 = 0x01010101u * static_cast<std::uint32_t>(kw - 1);
  std::uint32_t excess = 0;
  RIDGELINE_DSP_UNROLL
  for (int i = 0; i < 8; ++i) {
    const std::uint32_t a = load_word(hi + 4 * i);
    const std::uint32_t b = load_word(lo + 4 * i);
    excess |= uqsub8(uqsub8(a, b) | uqsub8(b, a), k1);
  }
  return excess != 0;
}

}  // namespace dsp
}  // namespace detail
}  // namespace ridgeline

#undef RIDGELINE_DSP_UNROLL

#endif  // RIDGELINE_DETAIL_EVENT_SCAN_DSP_HPP
