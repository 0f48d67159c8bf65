// ridgeline: a summed-area table (integral image) of a band of rows in uint32 with wrap-around
// arithmetic, the store SURF's box filters read (seed section 2.2.1; Viola-Jones, Bay et al.).
//
// Entry (x, y) of a band that starts at image row y0 holds the sum of the pixels of columns
// [0, x) and rows [y0, y0 + y), modulo 2^32. A box sum is four such entries added and subtracted
// modulo 2^32, and is exact whenever the true sum of the box is below 2^32: for 16-bit pixels any
// box of at most 65537 pixels, for 8-bit any box of at most 16843009 pixels. So the table never
// needs more than 32 bits however large the band is, and a band's table gives the same box sums
// as a whole frame's.
#ifndef RIDGELINE_GRID_INTEGRAL_IMAGE_HPP
#define RIDGELINE_GRID_INTEGRAL_IMAGE_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/detail/simd.hpp"

namespace ridgeline {
namespace grid {

/// A view of an integral image: (rows_px + 1) x (width_px + 1) uint32 entries, row stride
/// width_px + 1, in caller storage. first_row is the image row of its first pixel row.
struct integral_view {
  const std::uint32_t* data = nullptr;
  std::int32_t width_px = 0;   ///< pixel columns covered (the table has one entry more per row)
  std::int32_t rows_px = 0;    ///< pixel rows covered
  std::int32_t first_row = 0;  ///< image row of the first covered pixel row

  constexpr std::int32_t stride() const noexcept { return width_px + 1; }
  /// The sum of pixels x0 <= x < x1, y0 <= y < y1 (image rows), modulo 2^32. Precondition:
  /// 0 <= x0 <= x1 <= width_px, first_row <= y0 <= y1 <= first_row + rows_px.
  constexpr std::uint32_t box(std::int32_t x0, std::int32_t y0, std::int32_t x1, std::int32_t y1) const noexcept {
    RIDGELINE_ASSERT(x0 >= 0 && x0 <= x1 && x1 <= width_px);
    RIDGELINE_ASSERT(y0 >= first_row && y0 <= y1 && y1 <= first_row + rows_px);
    const std::uint32_t* a = data + static_cast<std::ptrdiff_t>(y0 - first_row) * stride();
    const std::uint32_t* b = data + static_cast<std::ptrdiff_t>(y1 - first_row) * stride();
    return b[x1] - b[x0] - a[x1] + a[x0];  // unsigned: wraps modulo 2^32 by definition
  }
  /// Row pointer of table row (image row y, i.e. the sums of rows [first_row, y)); unchecked,
  /// for hot loops that have checked their range once.
  constexpr const std::uint32_t* table_row(std::int32_t y) const noexcept {
    return data + static_cast<std::ptrdiff_t>(y - first_row) * stride();
  }
};

/// The number of uint32 entries an integral image of width_px x rows_px needs.
constexpr std::size_t integral_words(std::int32_t width_px, std::int32_t rows_px) noexcept {
  return width_px < 0 || rows_px < 0
             ? 0
             : static_cast<std::size_t>(width_px + 1) * static_cast<std::size_t>(rows_px + 1);
}

namespace detail {

/// One table row: cur[x + 1] = prev[x + 1] + p[0] + ... + p[x], cur[0] = 0 (modulo 2^32): the
/// scalar form, the definition.
template <typename Pixel>
inline void integral_row_scalar(const Pixel* p, std::int32_t w, const std::uint32_t* prev, std::uint32_t* cur,
                                std::int32_t x0 = 0, std::uint32_t run = 0) noexcept {
  if (x0 == 0) cur[0] = 0;
  for (std::int32_t x = x0; x < w; ++x) {
    run += p[x];
    cur[x + 1] = prev[x + 1] + run;
  }
}

#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
// Prefix sums of 16 pixels per step: in 16-bit lanes for 8-bit pixels (8 x 255 fits), then
// widened; in 32-bit lanes for 16-bit pixels. Only additions modulo 2^32, so every entry equals
// the scalar form's.
inline void integral_row(const std::uint8_t* p, std::int32_t w, const std::uint32_t* prev, std::uint32_t* cur) noexcept {
  cur[0] = 0;
  const __m128i zero = _mm_setzero_si128();
  __m128i carry = zero;
  std::int32_t x = 0;
  for (; x + 16 <= w; x += 16) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x));
    __m128i lo = _mm_unpacklo_epi8(v, zero), hi = _mm_unpackhi_epi8(v, zero);
    lo = _mm_add_epi16(lo, _mm_slli_si128(lo, 2));
    hi = _mm_add_epi16(hi, _mm_slli_si128(hi, 2));
    lo = _mm_add_epi16(lo, _mm_slli_si128(lo, 4));
    hi = _mm_add_epi16(hi, _mm_slli_si128(hi, 4));
    lo = _mm_add_epi16(lo, _mm_slli_si128(lo, 8));
    hi = _mm_add_epi16(hi, _mm_slli_si128(hi, 8));
    __m128i a0 = _mm_add_epi32(_mm_unpacklo_epi16(lo, zero), carry);
    __m128i a1 = _mm_add_epi32(_mm_unpackhi_epi16(lo, zero), carry);
    carry = _mm_shuffle_epi32(a1, 0xff);
    __m128i b0 = _mm_add_epi32(_mm_unpacklo_epi16(hi, zero), carry);
    __m128i b1 = _mm_add_epi32(_mm_unpackhi_epi16(hi, zero), carry);
    carry = _mm_shuffle_epi32(b1, 0xff);
    const __m128i* q = reinterpret_cast<const __m128i*>(prev + x + 1);
    __m128i* o = reinterpret_cast<__m128i*>(cur + x + 1);
    _mm_storeu_si128(o, _mm_add_epi32(a0, _mm_loadu_si128(q)));
    _mm_storeu_si128(o + 1, _mm_add_epi32(a1, _mm_loadu_si128(q + 1)));
    _mm_storeu_si128(o + 2, _mm_add_epi32(b0, _mm_loadu_si128(q + 2)));
    _mm_storeu_si128(o + 3, _mm_add_epi32(b1, _mm_loadu_si128(q + 3)));
  }
  if (x < w) integral_row_scalar(p, w, prev, cur, x, static_cast<std::uint32_t>(_mm_cvtsi128_si32(carry)));
}

inline void integral_row(const std::uint16_t* p, std::int32_t w, const std::uint32_t* prev, std::uint32_t* cur) noexcept {
  cur[0] = 0;
  const __m128i zero = _mm_setzero_si128();
  __m128i carry = zero;
  std::int32_t x = 0;
  for (; x + 8 <= w; x += 8) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x));
    __m128i a = _mm_unpacklo_epi16(v, zero), b = _mm_unpackhi_epi16(v, zero);
    a = _mm_add_epi32(a, _mm_slli_si128(a, 4));
    b = _mm_add_epi32(b, _mm_slli_si128(b, 4));
    a = _mm_add_epi32(a, _mm_slli_si128(a, 8));
    b = _mm_add_epi32(b, _mm_slli_si128(b, 8));
    a = _mm_add_epi32(a, carry);
    carry = _mm_shuffle_epi32(a, 0xff);
    b = _mm_add_epi32(b, carry);
    carry = _mm_shuffle_epi32(b, 0xff);
    const __m128i* q = reinterpret_cast<const __m128i*>(prev + x + 1);
    __m128i* o = reinterpret_cast<__m128i*>(cur + x + 1);
    _mm_storeu_si128(o, _mm_add_epi32(a, _mm_loadu_si128(q)));
    _mm_storeu_si128(o + 1, _mm_add_epi32(b, _mm_loadu_si128(q + 1)));
  }
  if (x < w) integral_row_scalar(p, w, prev, cur, x, static_cast<std::uint32_t>(_mm_cvtsi128_si32(carry)));
}
#else
template <typename Pixel>
inline void integral_row(const Pixel* p, std::int32_t w, const std::uint32_t* prev, std::uint32_t* cur) noexcept {
  integral_row_scalar(p, w, prev, cur);
}
#endif

}  // namespace detail

/// Builds the integral image of rows [0, rows.height_px()) of `rows` into `out` (at least
/// integral_words(rows.width_px(), rows.height_px()) entries) and returns its view with
/// first_row = `first_row` (the image row of rows' first row). Integer only; SSE2 where the
/// build has it (16 pixels per step), with entries identical to the scalar form's.
template <typename Pixel>
integral_view build_integral(const image_view<Pixel>& rows, std::int32_t first_row, std::uint32_t* out) noexcept {
  const std::int32_t w = rows.width_px();
  const std::int32_t h = rows.height_px();
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(w) + 1;
  for (std::int32_t x = 0; x <= w; ++x) out[x] = 0;
  for (std::int32_t y = 0; y < h; ++y)
    detail::integral_row(rows.row_ptr(y), w, out + y * stride, out + (y + 1) * stride);
  return integral_view{out, w, h, first_row};
}

}  // namespace grid
}  // namespace ridgeline

#endif  // RIDGELINE_GRID_INTEGRAL_IMAGE_HPP
