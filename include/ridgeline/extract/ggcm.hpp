// ridgeline: the grey-level centre of gravity (GGCM) over a whole line, the textbook baseline
// the DWMF extractor is compared against.
//
// x = sum((I - T)+ * x) / sum((I - T)+) over every pixel of the line. No candidate selection,
// no window: one bright reflection anywhere in the line pulls the result towards it, and an
// unsubtracted background pulls it towards the middle of the line. That is the point of a
// baseline; use it to measure what the main extractor gains.
#ifndef RIDGELINE_EXTRACT_GGCM_HPP
#define RIDGELINE_EXTRACT_GGCM_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/simd.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {

/// The longest line ggcm_line and ggcm_frame accept, in pixels. The overflow bounds below are
/// proved for this length; it also keeps the support width in stripe_point::width_px (16 bits).
constexpr std::int32_t ggcm_max_line_px = 65535;

/// Configuration of the grey-level centre of gravity.
struct ggcm_config {
  /// T in DN (grey levels, the same units as the pixels): each pixel weighs max(I - T, 0).
  /// The default 0 is the textbook method (weights are the raw grey levels, nothing is
  /// subtracted), which is biased towards the middle of the line by any background. Set it to
  /// the background level (or a little above the background's noise) to remove that bias.
  std::uint16_t threshold_dn = 0;
};

namespace detail {

/// The pixels per block of the inner loop. Within a block the first moment is taken relative to
/// the block start, so every per-block sum fits 32 bits:
///   sum w      <= 256 * 65535                 < 2^24
///   sum w * i  <= 65535 * (0 + 1 + ... + 255) = 65535 * 32640 < 2^31
/// The blocks are combined in 64 bits: S1 = sum(block S1 + block_start * block S0).
constexpr std::int32_t ggcm_block_px = 256;

struct ggcm_sums {
  std::uint64_t s1 = 0;    ///< sum w * x, x in whole pixels from the line start
  std::uint32_t s0 = 0;    ///< sum w; <= 65535 * 65535 < 2^32 for lines of ggcm_max_line_px
  std::uint32_t count = 0; ///< pixels with I > T
  std::uint32_t peak = 0;  ///< brightest pixel value
};

/// One block's sums, first moment relative to the block start (see ggcm_block_px).
struct ggcm_block {
  std::uint32_t b0 = 0, b1 = 0, count = 0, peak = 0;
};

/// Adds pixels i = first .. len - 1 of a block read at q[i * step] to `b`. The loop has no
/// branches (the clamp is a compare turned into a mask) so that, with step known to be 1 after
/// inlining, compilers vectorise it where the target has a 32-bit multiply.
template <typename Pixel>
inline void ggcm_block_scalar(const Pixel* q, std::ptrdiff_t step, std::int32_t first, std::int32_t len,
                              std::uint32_t threshold, ggcm_block& b) noexcept {
  for (std::int32_t i = first; i < len; ++i) {
    const std::uint32_t v = q[static_cast<std::ptrdiff_t>(i) * step];
    const std::uint32_t above = static_cast<std::uint32_t>(v > threshold);  // 0 or 1
    const std::uint32_t w = (v - threshold) & (0u - above);                 // max(v - T, 0)
    b.b0 += w;
    b.b1 += w * static_cast<std::uint32_t>(i);
    b.count += above;
    b.peak = v > b.peak ? v : b.peak;
  }
}

/// Folds a block starting at pixel `start` into the line's sums (64-bit first moment).
inline void ggcm_add_block(ggcm_sums& out, const ggcm_block& b, std::int32_t start) noexcept {
  out.s0 += b.b0;
  out.s1 += static_cast<std::uint64_t>(b.b1) + static_cast<std::uint64_t>(start) * static_cast<std::uint64_t>(b.b0);
  out.count += b.count;
  out.peak = b.peak;
}

/// Accumulates one line of n pixels read at p[0], p[step], p[2 step], ... The inner loop has no
/// branches (the clamp is a compare turned into a mask) so that, with step known to be 1 after
/// inlining, compilers vectorise it.
template <typename Pixel>
inline ggcm_sums ggcm_accumulate(const Pixel* p, std::int32_t n, std::ptrdiff_t step,
                                 std::uint32_t threshold) noexcept {
  ggcm_sums out;
  for (std::int32_t start = 0; start < n; start += ggcm_block_px) {
    const std::int32_t len = (n - start) < ggcm_block_px ? (n - start) : ggcm_block_px;
    ggcm_block b{};
    b.peak = out.peak;
    ggcm_block_scalar(p + static_cast<std::ptrdiff_t>(start) * step, step, 0, len, threshold, b);
    ggcm_add_block(out, b, start);
  }
  return out;
}

/// The same sums for contiguous 8-bit pixels with SSE2 or NEON: a fair baseline needs the
/// vector unit as much as the extractor does (SSE2 has no 32-bit multiply, so the scalar loop's
/// w * i does not vectorise there). Exactly equal to ggcm_accumulate(p, n, 1, threshold).
inline ggcm_sums ggcm_accumulate_u8(const std::uint8_t* p, std::int32_t n, std::uint32_t threshold) noexcept {
#if defined(RIDGELINE_DETAIL_SIMD_SSE2) || defined(RIDGELINE_DETAIL_SIMD_NEON)
  if (threshold > 255) return ggcm_accumulate(p, n, 1, threshold);  // every weight is 0
  ggcm_sums out;
  for (std::int32_t start = 0; start < n; start += ggcm_block_px) {
    const std::int32_t len = (n - start) < ggcm_block_px ? (n - start) : ggcm_block_px;
    const std::int32_t vec_len = len & ~15;
    const std::uint8_t* q = p + start;
    std::uint32_t b0 = 0, b1 = 0, cnt = 0, pk = out.peak;
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
    const __m128i t = _mm_set1_epi8(static_cast<char>(threshold));
    const __m128i zero = _mm_setzero_si128();
    __m128i s0 = zero, s1 = zero, zeros = zero, mx = zero;
    __m128i idx_lo = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7);
    __m128i idx_hi = _mm_setr_epi16(8, 9, 10, 11, 12, 13, 14, 15);
    const __m128i sixteen = _mm_set1_epi16(16);
    for (std::int32_t i = 0; i < vec_len; i += 16) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(q + i));
      const __m128i wv = _mm_subs_epu8(v, t);  // max(v - T, 0)
      s0 = _mm_add_epi64(s0, _mm_sad_epu8(wv, zero));
      // w <= 255 and i <= 255: the 16-bit products and their pair sums fit madd's int32.
      s1 = _mm_add_epi32(s1, _mm_madd_epi16(_mm_unpacklo_epi8(wv, zero), idx_lo));
      s1 = _mm_add_epi32(s1, _mm_madd_epi16(_mm_unpackhi_epi8(wv, zero), idx_hi));
      zeros = _mm_sub_epi8(zeros, _mm_cmpeq_epi8(wv, zero));  // <= 16 per lane per block
      mx = _mm_max_epu8(mx, v);
      idx_lo = _mm_add_epi16(idx_lo, sixteen);
      idx_hi = _mm_add_epi16(idx_hi, sixteen);
    }
    alignas(16) std::uint32_t s1v[4];
    alignas(16) std::uint8_t mxv[16];
    _mm_store_si128(reinterpret_cast<__m128i*>(s1v), s1);
    _mm_store_si128(reinterpret_cast<__m128i*>(mxv), mx);
    b0 = static_cast<std::uint32_t>(_mm_cvtsi128_si32(s0)) +
         static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_unpackhi_epi64(s0, s0)));
    b1 = s1v[0] + s1v[1] + s1v[2] + s1v[3];
    const __m128i zsum = _mm_sad_epu8(zeros, zero);
    cnt = static_cast<std::uint32_t>(vec_len) -
          (static_cast<std::uint32_t>(_mm_cvtsi128_si32(zsum)) +
           static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_unpackhi_epi64(zsum, zsum))));
    for (int k = 0; k < 16; ++k) pk = mxv[k] > pk ? mxv[k] : pk;
#else
    const uint8x16_t t = vdupq_n_u8(static_cast<std::uint8_t>(threshold));
    uint32x4_t s0 = vdupq_n_u32(0), s1 = vdupq_n_u32(0), above = vdupq_n_u32(0);
    uint8x16_t mx = vdupq_n_u8(0);
    static const std::uint16_t lane_lo[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    uint16x8_t idx_lo = vld1q_u16(lane_lo);
    uint16x8_t idx_hi = vaddq_u16(idx_lo, vdupq_n_u16(8));
    const uint16x8_t sixteen = vdupq_n_u16(16);
    for (std::int32_t i = 0; i < vec_len; i += 16) {
      const uint8x16_t v = vld1q_u8(q + i);
      const uint8x16_t wv = vqsubq_u8(v, t);
      s0 = vpadalq_u16(s0, vpaddlq_u8(wv));
      const uint16x8_t wl = vmovl_u8(vget_low_u8(wv));
      const uint16x8_t wh = vmovl_u8(vget_high_u8(wv));
      s1 = vmlal_u16(s1, vget_low_u16(wl), vget_low_u16(idx_lo));
      s1 = vmlal_u16(s1, vget_high_u16(wl), vget_high_u16(idx_lo));
      s1 = vmlal_u16(s1, vget_low_u16(wh), vget_low_u16(idx_hi));
      s1 = vmlal_u16(s1, vget_high_u16(wh), vget_high_u16(idx_hi));
      above = vpadalq_u16(above, vpaddlq_u8(vshrq_n_u8(vtstq_u8(wv, wv), 7)));
      mx = vmaxq_u8(mx, v);
      idx_lo = vaddq_u16(idx_lo, sixteen);
      idx_hi = vaddq_u16(idx_hi, sixteen);
    }
    b0 = vaddvq_u32(s0);
    b1 = vaddvq_u32(s1);
    cnt = vaddvq_u32(above);
    const std::uint32_t m = vmaxvq_u8(mx);
    pk = m > pk ? m : pk;
#endif
    ggcm_block blk{b0, b1, cnt, pk};
    ggcm_block_scalar(q, 1, vec_len, len, threshold, blk);
    ggcm_add_block(out, blk, start);
  }
  return out;
#else
  return ggcm_accumulate(p, n, 1, threshold);
#endif
}

template <typename Pixel>
inline ggcm_sums ggcm_line_sums(const Pixel* p, std::int32_t n, std::uint32_t threshold) noexcept {
  return ggcm_accumulate(p, n, 1, threshold);
}
inline ggcm_sums ggcm_line_sums(const std::uint8_t* p, std::int32_t n, std::uint32_t threshold) noexcept {
  return ggcm_accumulate_u8(p, n, threshold);
}

/// Turns the sums into a point: x_q8 = round(256 * S1 / S0). 256 * S1 <= 256 * 65535 *
/// (65534 * 65535 / 2) < 2^56, so the numerator fits 64 bits; a 32-bit division is used when it
/// fits (the common case on a microcontroller, which has no 64-bit divide instruction).
inline stripe_point ggcm_finish(const ggcm_sums& s) noexcept {
  stripe_point pt;
  if (s.s0 == 0) return pt;
  const std::uint64_t num = (s.s1 << 8) + (s.s0 >> 1);
  const std::uint64_t q = num <= 0xFFFFFFFFu
                              ? static_cast<std::uint64_t>(static_cast<std::uint32_t>(num) / s.s0)
                              : num / s.s0;
  pt.x = subpixel::from_q8(static_cast<std::int32_t>(q));
  pt.peak = static_cast<std::uint16_t>(s.peak);
  pt.width_px = static_cast<std::uint16_t>(s.count);
  pt.source = point_source::measured;
  return pt;
}

}  // namespace detail

/// The grey-level centre of gravity of one line.
///
/// Returns x in 1/256 px (pixel centres at integers, 0 = first pixel), peak = the brightest pixel
/// of the line in DN, width_px = the number of pixels brighter than cfg.threshold_dn, source =
/// measured. Returns a point with source none when the sum of weights is 0 (an empty line, or
/// no pixel above the threshold) or when the line is longer than ggcm_max_line_px.
/// Cost: one pass, no division per pixel; 32-bit accumulators per 256-pixel block, 64-bit once
/// per block (see detail::ggcm_block_px for the bounds).
template <typename Pixel>
inline stripe_point ggcm_line(line_view<Pixel> line, const ggcm_config& cfg) noexcept {
  if (line.size_px <= 0 || line.size_px > ggcm_max_line_px || line.data == nullptr)
    return stripe_point{};
  return detail::ggcm_finish(detail::ggcm_line_sums(line.data, line.size_px, std::uint32_t{cfg.threshold_dn}));
}

/// The grey-level centre of gravity of every line of a frame.
///
/// axis rows: out[y] is the centre of row y along x (img.height_px() points). axis cols:
/// out[x] is the centre of column x along y (img.width_px() points), computed by strided reads
/// down each column: no scratch memory and no heap, at the price of a cache-unfriendly access
/// pattern on large frames (each column touches one pixel per row).
/// Returns ok (every out[i] for i < number of lines written, source none where a line has no
/// weight); invalid_argument when out_count is smaller than the number of lines, or out is null
/// with lines to write (nothing written); too_large when a line is longer than
/// ggcm_max_line_px (nothing written).
template <typename Pixel>
inline status ggcm_frame(image_view<Pixel> img, stripe_axis axis, const ggcm_config& cfg,
                         stripe_point* out, std::size_t out_count) noexcept {
  const bool rows = axis == stripe_axis::rows;
  const std::int32_t lines = rows ? img.height_px() : img.width_px();
  const std::int32_t length = rows ? img.width_px() : img.height_px();
  if (lines <= 0) return status::ok;
  if (out == nullptr || out_count < static_cast<std::size_t>(lines)) return status::invalid_argument;
  if (length > ggcm_max_line_px) return status::too_large;
  const std::uint32_t t = cfg.threshold_dn;
  if (rows) {
    for (std::int32_t y = 0; y < lines; ++y) out[y] = ggcm_line(img.row(y), cfg);
  } else {
    for (std::int32_t x = 0; x < lines; ++x) {
      out[x] = length == 0 ? stripe_point{}
                           : detail::ggcm_finish(detail::ggcm_accumulate(
                                 img.data() + x, length, img.stride_px(), t));
    }
  }
  return status::ok;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_GGCM_HPP
