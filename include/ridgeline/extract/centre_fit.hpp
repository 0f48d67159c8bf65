// ridgeline: centre estimators beside equation 8's centre of gravity (issue 12): a Gaussian peak
// fit on the log intensity, and a half-level crossing centre against one-sided halos.
#ifndef RIDGELINE_EXTRACT_CENTRE_FIT_HPP
#define RIDGELINE_EXTRACT_CENTRE_FIT_HPP

#include <array>
#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"

namespace ridgeline {

/// Pixels each side of the brightest pixel that the peak fit may use (its sums are proven for
/// this; a Gaussian of sigma 3 px falls below 1/16 of its height 7.1 px from its centre).
constexpr std::int32_t peak_fit_half_window_px = 8;
/// The peak fit uses the pixels next to the brightest one, outwards, while they stay at or above
/// 1/peak_fit_cut_ratio of the brightest pixel (all measured from the fit's floor). Measured
/// in bench_extract_accuracy against 1/16 and 1/32: equal with the default weights, better with
/// the speckle weights under speckle (0.087 px against 0.090 px at 1/32).
constexpr std::uint32_t peak_fit_cut_ratio = 64;

namespace detail {

/// log2 fractional bits of log2_q10.
constexpr int log2_fraction_bits = 10;

/// round(2^16 * log2(1 + i / 256)), i = 0..255: the mantissa table of log2_q10 (log2(2), the
/// end of the last step, is 2^16 and not stored, so that the entries fit 16 bits).
constexpr std::array<std::uint16_t, 256> make_log2_mantissa_table() noexcept {
  // log2(m) for m = 1 + i / 256 in [1, 2] bit by bit (integers only): squaring m doubles its
  // log; each time the square reaches 2 the next bit is 1 and the square is halved. m is held in
  // 30 fractional bits (m^2 < 2^62); 18 bits are formed and rounded to 16.
  std::array<std::uint16_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint64_t m = (std::uint64_t{256} + i) << 22;  // (1 + i/256) * 2^30
    std::uint32_t bits = 0;
    for (int k = 0; k < 18; ++k) {
      m = (m * m) >> 30;
      bits <<= 1;
      if (m >= (std::uint64_t{2} << 30)) {
        bits |= 1u;
        m >>= 1;
      }
    }
    t[i] = static_cast<std::uint16_t>((bits + 2u) >> 2);  // < 2^16: log2(1 + 255/256) < 1 - 2^-9
  }
  return t;
}
/// The table itself (512 bytes of constants).
inline constexpr std::array<std::uint16_t, 256> log2_mantissa_q16 = make_log2_mantissa_table();

/// log2(v) in 1/1024 units for v >= 1 (0 for v = 0, which callers exclude). The mantissa's top
/// 8 bits index the table, the next 8 interpolate linearly: error < 2^-10 (a table step is at
/// most 2^16 / 177 < 371 units of 2^-16; the interpolation error of log2 over a step of 1/256 is
/// below (1/256)^2 / (8 ln 2) = 2.8e-6), so the result is within one unit of round(1024 log2 v).
constexpr std::int32_t log2_q10(std::uint32_t v) noexcept {
  if (v == 0) return 0;
  const int msb = 31 - __builtin_clz(v);
  // The mantissa in 16 fractional bits: m = v / 2^msb in [1, 2), as (v << 16) >> msb.
  const std::uint32_t m16 = msb >= 16 ? (v >> (msb - 16)) & 0xFFFFu : (v << (16 - msb)) & 0xFFFFu;
  const std::uint32_t i = m16 >> 8, f = m16 & 0xFFu;
  const std::uint32_t lo = log2_mantissa_q16[i], hi = i < 255 ? log2_mantissa_q16[i + 1] : (1u << 16);
  const std::uint32_t frac16 = lo + (((hi - lo) * f + 128u) >> 8);  // <= 65536, (hi-lo)*f < 2^17
  return static_cast<std::int32_t>((static_cast<std::uint32_t>(msb) << log2_fraction_bits) +
                                   ((frac16 + 32u) >> (16 - log2_fraction_bits)));
}

/// |v| >> s with v's sign (no implementation-defined shift of a negative number).
constexpr std::int64_t shift_magnitude(std::int64_t v, int s) noexcept {
  return v >= 0 ? static_cast<std::int64_t>(static_cast<std::uint64_t>(v) >> s)
                : -static_cast<std::int64_t>(static_cast<std::uint64_t>(-v) >> s);
}

/// The number of bits to shift right so that |a| and |b| are both below 2^bits.
constexpr int shift_to_fit(std::int64_t a, std::int64_t b, int bits) noexcept {
  std::uint64_t m = static_cast<std::uint64_t>(a >= 0 ? a : -a) | static_cast<std::uint64_t>(b >= 0 ? b : -b);
  int s = 0;
  while ((m >> s) >= (std::uint64_t{1} << bits)) ++s;
  return s;
}

/// round(num / den) for den > 0.
constexpr std::int64_t div_round_s64(std::int64_t num, std::int64_t den) noexcept {
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

/// The floor of region [first, last] of `line` as region_centroid takes it: the brighter of the
/// two pixels just outside (the region's own end pixels at the line's ends).
template <typename Pixel>
constexpr std::uint32_t region_floor_dn(const Pixel* line, std::int32_t size_px, std::int32_t first_px,
                                        std::int32_t last_px) noexcept {
  const std::uint32_t left_dn = first_px > 0 ? line[first_px - 1] : line[first_px];
  const std::uint32_t right_dn = last_px + 1 < size_px ? line[last_px + 1] : line[last_px];
  return left_dn > right_dn ? left_dn : right_dn;
}

/// The first brightest pixel of [first, last].
template <typename Pixel>
constexpr std::int32_t brightest_px(const Pixel* line, std::int32_t first_px, std::int32_t last_px) noexcept {
  std::int32_t p = first_px;
  for (std::int32_t x = first_px + 1; x <= last_px; ++x)
    if (line[x] > line[p]) p = x;
  return p;
}

}  // namespace detail

/// The centre of region [first_px, last_px] by a Gaussian fit on the log intensity: the vertex
/// of the weighted least-squares parabola through ln(I - T) over the brightest pixel p and its
/// neighbours in the region, outwards while they stay at or above 1/64 of I_p - T and within
/// peak_fit_half_window_px of p. T, the floor, is the dimmer of the two pixels just outside the
/// region (region_centroid takes the brighter: a centre of gravity needs its weights to reach
/// zero at both ends, a log fit only needs I - T > 0 and loses less by a floor a little low than
/// by one above a flank's tail; measured in bench_extract_accuracy against the brighter floor:
/// 0.0153 against 0.0156 px on clean stripes, 0.103 against 0.107 px under speckle with the
/// linear weights, and 0.346 against 0.336 px beside the one-sided halo). For a
/// Gaussian stripe ln I is exactly a parabola whose vertex is the centre (Caruana's fit; the
/// three-point form, offset = (l_- - l_+) / (2 (l_- - 2 l_0 + l_+)), is the case of three pixels).
///
/// Weights (per pixel, of its log): `linear_weight` false (centroid_weight::density, the
/// default), w = a^2 with a = (I - T) / (I_p - T): the inverse variance of ln a under additive
/// noise, so the fit is the efficient one there (1.0x the Cramer-Rao bound on clean stripes).
/// `linear_weight` true (centroid_weight::linear, for speckle): w = a^2 / (a^2 + (1/16)^2),
/// the inverse variance of ln a when speckle of contrast c and additive noise s add, c^2 + s^2 /
/// (a I_p)^2, with s / c = I_p / 16 (2 DN against 15 % of a 200 DN peak: 13 DN): nearly equal
/// weights over the stripe's core, where multiplicative noise gives ln a a constant variance,
/// falling as a^2 in the tails, where additive noise takes over. Measured against 1/8: 0.087
/// against 0.090 px under speckle, 0.031 against 0.024 px on clean stripes.
///
/// Where the log is undefined (fewer than three pixels above the floor: a stripe narrower than
/// a pixel) the centre is the vertex of the parabola through I - T of p and its two neighbours.
/// A fit without a maximum (the parabola opens upwards, which noise on a flat top can do) or
/// with its vertex outside [first, last] falls back to region_centroid. Saturated regions (two
/// or more pixels at or above `saturation_dn`) keep region_centroid's flank midpoint. A region
/// with one clipped pixel, its brightest (a speckle peak above full scale, or a stripe just
/// reaching it), is fitted without that pixel when the fit has pixels on both sides of it
/// (interpolation, not extrapolation), with a_p taken at the clipping level; else it falls
/// back too. Under speckle of contrast 0.15 about 7 % of the lines of a 200 DN stripe clip one
/// pixel; fitting them rather than taking the flank midpoint brings the speckle weights from
/// 0.103 to 0.087 px (bench_extract_accuracy).
///
/// Integer only (64-bit sums, per region, not per pixel). With u = x - p in [-8, 8], w in
/// [0, 256] (2^8), y = log2(a) - log2(a_p) in 1/1024 in [-6144 - 2, 0] (a >= a_p / 64):
///   S_k = sum w u^k: S0 <= 17 * 256 < 2^13, |S1| <= 72 * 256, S2 <= 408 * 256 < 2^17,
///   |S3| <= 2592 * 256 < 2^20, S4 <= 17544 * 256 < 2^23;
///   T_k = sum w u^k y: |T0| < 2^13 * 2^12.6 < 2^26, |T1| < 72 * 2^8 * 2^12.6 < 2^27,
///   |T2| < 408 * 2^8 * 2^12.6 < 2^30;
/// eliminating the constant term (S0 times each row less S_k times the first):
///   A11 = S0 S2 - S1^2, A12 = S0 S3 - S1 S2, A22 = S0 S4 - S2^2, all < 2^36;
///   B1 = S0 T1 - S1 T0, B2 = S0 T2 - S2 T0, both < 2^44;
/// the vertex is -b / (2 c) = -(B1 A22 - B2 A12) / (2 (A11 B2 - A12 B1)). The A's and the B's
/// are each shifted right by a common count to below 2^30 before the products (< 2^61, their
/// differences < 2^62); the ratio is homogeneous in each group, and the shift costs at most
/// 2^-29 of the largest term, far below the 2^-8 px of the output.
///
/// Returns false (out unchanged) when the region has no structure above its floor; `*peak_out`
/// as region_centroid.
template <typename Pixel>
constexpr bool region_peak_fit(const Pixel* line, std::int32_t line_size_px, std::int32_t first_px,
                               std::int32_t last_px, density_weight<Pixel> weight, bool linear_weight,
                               std::uint32_t saturation_dn, subpixel& out,
                               std::uint32_t* peak_out = nullptr) noexcept {
  const std::uint32_t left_dn = first_px > 0 ? line[first_px - 1] : line[first_px];
  const std::uint32_t right_dn = last_px + 1 < line_size_px ? line[last_px + 1] : line[last_px];
  const std::int32_t p = detail::brightest_px(line, first_px, last_px);
  const std::uint32_t floor_dn = left_dn < right_dn ? left_dn : right_dn;
  const std::uint32_t peak_dn = line[p];
  if (peak_dn <= floor_dn || floor_dn >= saturation_dn)
    return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
  // One clipped pixel (a speckle peak or a stripe just reaching full scale) is left out of the
  // fit, which then interpolates between the pixels on both sides of it; a stripe clipped over
  // two or more pixels keeps region_centroid's flank midpoint.
  bool clipped = false;
  if (peak_dn >= saturation_dn) {
    for (std::int32_t x = first_px; x <= last_px; ++x)
      if (x != p && line[x] >= saturation_dn)
        return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
    clipped = true;
  }
  // a_p: the brightest pixel over the floor; for a clipped one, the clipping level's.
  const std::uint32_t ap = (clipped ? saturation_dn : peak_dn) - floor_dn;
  auto above = [&](std::int32_t x) noexcept -> std::uint32_t {
    const std::uint32_t v = line[x];
    return v > floor_dn ? v - floor_dn : 0u;
  };
  // The fit's pixels: outwards from p while a >= ap / 64 (a * 64 >= ap, exact in integers).
  const std::int32_t lo_limit = p - peak_fit_half_window_px > first_px ? p - peak_fit_half_window_px : first_px;
  const std::int32_t hi_limit = p + peak_fit_half_window_px < last_px ? p + peak_fit_half_window_px : last_px;
  std::int32_t lo = p, hi = p;
  while (lo > lo_limit && above(lo - 1) * peak_fit_cut_ratio >= ap) --lo;
  while (hi < hi_limit && above(hi + 1) * peak_fit_cut_ratio >= ap) ++hi;
  std::int32_t centre_q8 = 0;
  if (clipped && (lo == p || hi == p))  // not a pixel of the fit on one side: no interpolation
    return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
  if (hi - lo + 1 < 3 && !clipped) {
    // Parabola through a of p - 1, p, p + 1 (0 outside the line): vertex (r - l) / (2 (2c - l - r)).
    // 2c - l - r > 0 inside the region (a_p is its maximum, and l = c = r would have made both
    // neighbours fit pixels); only a neighbour outside [first, last] brighter than p can make it
    // <= 0 or put the vertex outside, and both fall back.
    const std::int32_t l = p > 0 ? static_cast<std::int32_t>(above(p - 1)) : 0;
    const std::int32_t r = p + 1 < line_size_px ? static_cast<std::int32_t>(above(p + 1)) : 0;
    const std::int32_t c = static_cast<std::int32_t>(ap);
    const std::int64_t den = 2 * c - l - r;  // <= 2^17
    if (den <= 0)
      return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
    centre_q8 = p * subpixel::one_px_q8 +
                static_cast<std::int32_t>(detail::div_round_s64(std::int64_t{r - l} * 128, den));
  } else {
    const std::int32_t yp = detail::log2_q10(ap);
    std::int64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, t0 = 0, t1 = 0, t2 = 0;
    for (std::int32_t x = lo; x <= hi; ++x) {
      if (clipped && x == p) continue;
      const std::uint32_t a = above(x);
      // r = a / ap in 1/256 (4..256); w = r^2 / 256 (density) or 256 r^2 / (r^2 + 16^2).
      const std::uint32_t r = div_round_u32(a << 8, ap);  // a < 2^16: a << 8 < 2^24
      const std::uint32_t w = linear_weight ? div_round_u32((r * r) << 8, r * r + 256u) : (r * r + 128u) >> 8;
      const std::int64_t y = detail::log2_q10(a) - yp;
      const std::int64_t u = x - p;
      s0 += w;
      s1 += w * u;
      s2 += w * u * u;
      s3 += w * u * u * u;
      s4 += w * u * u * u * u;
      t0 += w * y;
      t1 += w * u * y;
      t2 += w * u * u * y;
    }
    std::int64_t a11 = s0 * s2 - s1 * s1, a12 = s0 * s3 - s1 * s2, a22 = s0 * s4 - s2 * s2;
    std::int64_t b1 = s0 * t1 - s1 * t0, b2 = s0 * t2 - s2 * t0;
    const int sa1 = detail::shift_to_fit(a11, a12, 30), sa2 = detail::shift_to_fit(a22, 0, 30);
    const int sa = sa1 > sa2 ? sa1 : sa2;
    const int sb = detail::shift_to_fit(b1, b2, 30);
    a11 = detail::shift_magnitude(a11, sa);
    a12 = detail::shift_magnitude(a12, sa);
    a22 = detail::shift_magnitude(a22, sa);
    b1 = detail::shift_magnitude(b1, sb);
    b2 = detail::shift_magnitude(b2, sb);
    std::int64_t num = -(b1 * a22 - b2 * a12);  // = 2 c * offset * (common factor)
    std::int64_t den = 2 * (a11 * b2 - a12 * b1);  // the fit's 2 c (times the same factor) < 0 at a maximum
    if (den >= 0)
      return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
    num = -num;
    den = -den;
    // offset = num / den px; bring den below 2^40 (num with it: |offset| is checked below) so
    // that num * 256 fits.
    const int sd = detail::shift_to_fit(den, 0, 40);
    den = detail::shift_magnitude(den, sd);
    num = detail::shift_magnitude(num, sd);
    if (den == 0 || num >= den * (hi - p + 1) || -num >= den * (p - lo + 1))
      return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
    centre_q8 = p * subpixel::one_px_q8 + static_cast<std::int32_t>(detail::div_round_s64(num * 256, den));
  }
  const std::int32_t first_q8 = first_px * subpixel::one_px_q8, last_q8 = last_px * subpixel::one_px_q8;
  if (centre_q8 < first_q8 || centre_q8 > last_q8)
    return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
  out = subpixel::from_q8(centre_q8);
  if (peak_out != nullptr) *peak_out = peak_dn;
  return true;
}

/// The centre of region [first_px, last_px] robust against a one-sided halo: the midpoint of
/// the two crossings of the level halfway between the region's floor T and its brightest pixel,
/// each by linear interpolation between the two pixels around it (the flank midpoint that
/// region_centroid uses on saturated stripes, here at half of the peak). A halo adds light on
/// one flank only; the half level is where a Gaussian flank is steepest against its own height
/// (the shift of a crossing is the halo's level there over the flank's slope), so it moves
/// least there: +0.29 px against the centre of gravity's +0.36 px for a halo of 25 % of the peak
/// with a 6 px decay beside a stripe of sigma 2 px. The crossings are searched outwards from the
/// brightest pixel, so a second peak in the region beyond a dip below the level is ignored.
/// Saturated regions keep region_centroid's flank midpoint (at the level halfway to saturation).
///
/// Integer only: levels and differences < 2^16, (level - I) << 8 < 2^24.
/// Returns false (out unchanged) when the region has no structure above its floor. When
/// `crossings_q8` is given, it receives the left and right crossings (1/256 px) and `*crossed`
/// (if given) is set true when the centre is their midpoint (false: region_centroid's).
template <typename Pixel>
constexpr bool region_half_level_centre(const Pixel* line, std::int32_t line_size_px, std::int32_t first_px,
                                        std::int32_t last_px, density_weight<Pixel> weight,
                                        std::uint32_t saturation_dn, subpixel& out,
                                        std::uint32_t* peak_out = nullptr, std::int32_t* crossings_q8 = nullptr,
                                        bool* crossed = nullptr) noexcept {
  if (crossed != nullptr) *crossed = false;
  const std::uint32_t floor_dn = detail::region_floor_dn(line, line_size_px, first_px, last_px);
  const std::int32_t p = detail::brightest_px(line, first_px, last_px);
  const std::uint32_t peak_dn = line[p];
  if (peak_dn <= floor_dn || peak_dn >= saturation_dn)
    return region_centroid(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out);
  // level in (floor, peak]: the crossings exist. Pixels outside the line count as 0 (< level).
  const std::uint32_t level = (floor_dn + peak_dn + 1) / 2;
  auto at = [&](std::int32_t x) noexcept -> std::uint32_t {
    return x < 0 ? 0u : (x >= line_size_px ? 0u : static_cast<std::uint32_t>(line[x]));
  };
  std::int32_t xl = p;
  while (at(xl - 1) >= level) --xl;  // stops at the latest at first_px: line[first - 1] <= floor < level
  std::int32_t xr = p;
  while (at(xr + 1) >= level) ++xr;
  const std::uint32_t dl = at(xl) - at(xl - 1);  // > 0: at(xl) >= level > at(xl - 1)
  const std::uint32_t dr = at(xr) - at(xr + 1);
  const std::int32_t left_q8 = (xl - 1) * subpixel::one_px_q8 +
                               static_cast<std::int32_t>(div_round_u32((level - at(xl - 1)) << 8, dl));
  const std::int32_t right_q8 = xr * subpixel::one_px_q8 +
                                static_cast<std::int32_t>(div_round_u32((at(xr) - level) << 8, dr));
  const std::int32_t sum_q8 = left_q8 + right_q8;
  out = subpixel::from_q8(sum_q8 >= 0 ? (sum_q8 + 1) / 2 : -((-sum_q8 + 1) / 2));
  if (crossings_q8 != nullptr) {
    crossings_q8[0] = left_q8;
    crossings_q8[1] = right_q8;
  }
  if (crossed != nullptr) *crossed = true;
  if (peak_out != nullptr) *peak_out = peak_dn;
  return true;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CENTRE_FIT_HPP
