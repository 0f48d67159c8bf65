// ridgeline: the integer grey-level centre of gravity of equation 8 over one candidate region.
#ifndef RIDGELINE_EXTRACT_CENTROID_HPP
#define RIDGELINE_EXTRACT_CENTROID_HPP

#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"

namespace ridgeline {

namespace detail {

/// region_centroid's sums over a region's pixels, added one at a time in order (first pixel
/// first), with few operations per pixel, the same values:
/// - each pixel's weight above the floor, w(I) - w(T) clamped at 0, is w(max(I, T)) - w(T):
///   the weight does not fall as the pixel brightens (asserted below), so a pixel at or below T
///   weighs w(T) and one above at least w(T). The sum of w(max(I, T)) less n w(T) is sum_w.
/// - their moment about the first pixel, sum((w_i - w(T)) i), is n times the sum less the sum
///   of the running sums (pixel i of n counts n - i times in that) less w(T) n (n - 1) / 2: an
///   addition per pixel instead of a multiplication by its offset. Integer identities, exact
///   in unsigned 32-bit arithmetic (the true values are below 2^32, region_centroid's comment).
/// - the brightest of max(I, T), which is the region's brightest pixel whenever a weight is
///   above the floor (some pixel is then brighter than T): the only case that reads it.
/// `weight_of`: a pixel's weight (density_weight, or its table read directly).
template <typename WeightOf>
struct centroid_sums {
  WeightOf weight_of;
  std::uint32_t floor_dn;
  std::uint32_t floor_w;          // weight_of(floor_dn)
  std::uint32_t sum = 0;          // sum of w(max(I, T))
  std::uint32_t running = 0;      // sum over the pixels added of `sum` after each
  std::uint32_t raised_peak = 0;  // the brightest max(I, T)

  constexpr void add(std::uint32_t v) noexcept {
    const std::uint32_t u = v > floor_dn ? v : floor_dn;
    sum += weight_of(u);
    running += sum;
    raised_peak = u > raised_peak ? u : raised_peak;
  }
  /// Once the region's `count` pixels are added: sum(w_i - w(T)), clamped at 0 each.
  constexpr std::uint32_t sum_w(std::uint32_t count) const noexcept { return sum - count * floor_w; }
  /// ... and sum((w_i - w(T)) (x_i - first)), clamped the same way.
  constexpr std::uint32_t moment(std::uint32_t count) const noexcept {
    return count * sum - running - floor_w * (count * (count - 1u) / 2u);
  }
  /// ... and the brightest pixel, when sum_w(count) > 0.
  constexpr std::uint32_t peak_dn() const noexcept { return raised_peak; }
};

template <int IndexBits>
constexpr bool weight_table_rises() noexcept {
  for (std::uint32_t i = 1; i < density_weight_table<IndexBits>::size; ++i)
    if (density_weight_table<IndexBits>::values[i] < density_weight_table<IndexBits>::values[i - 1]) return false;
  return true;
}
// centroid_sums's first identity: the weight (the table, and so density_weight's shifts and
// clamp, and the linear weight) does not fall as the pixel brightens.
static_assert(weight_table_rises<8>() && weight_table_rises<12>(), "the density weight must not fall as I rises");

/// Calls f(weight_of) with the weight of `weight` as a callable: for 8-bit data the table read
/// directly (the same weights, without operator()'s per-pixel shifts, clamp and choice of
/// weight), else `weight` itself.
template <typename Pixel, typename F>
constexpr void with_weight_of(density_weight<Pixel> weight, F&& f) noexcept {
  if (const std::uint16_t* table = weight.direct_table())
    f([table](std::uint32_t v) noexcept { return static_cast<std::uint32_t>(table[v]); });
  else
    f(weight);
}

/// The centre of gravity of an unsaturated region from its sums (equation 8), 1/256 px.
constexpr subpixel centroid_from_sums(std::int32_t first_px, std::uint32_t sum_w, std::uint32_t moment) noexcept {
  return subpixel::from_q8(first_px * subpixel::one_px_q8 +
                           static_cast<std::int32_t>(div_round_u32(moment << 8, sum_w)));
}

}  // namespace detail

/// The centre of candidate region [first_px, last_px] of `line`, in 1/256 px.
///
/// Unsaturated regions: equation 8 with the density weight of equation 9 (density_weight.hpp),
/// measured from a floor: each weight is w(I) - w(T), clamped at 0, where T is the brighter of
/// the two pixels just outside the region (a and e of equation 7; the region's own end pixels at
/// the line's ends). Why the floor: the region's ends fall on whole pixels while the stripe
/// centre does not, so a plain sum gains or loses a tail pixel of weight w(T) on one side and is
/// biased by up to (region half-width * w(T) / total weight), about 0.05 px for a 2 px stripe;
/// measured from T the weights reach zero at the ends and the bias goes.
///
/// Saturated regions (a pixel at or above `saturation_dn`): equation 8 has no meaning on clipped
/// pixels, whose true levels are unknown, and their equal weights lock the centre to the pixel
/// grid (0.04-0.07 px RMS measured). The centre is instead the midpoint of the two flank
/// crossings of the level halfway between T and saturation, each by linear interpolation between
/// the two pixels around it (0.01-0.02 px RMS for stripes clipped over 2 to 8 px).
///
/// Integer only. Preconditions (the candidate finder guarantees them): 0 <= first_px <= last_px
/// < line_size_px, last_px - first_px < max_region_width_limit_px. Bound: weights <= 4096 and
/// sum(w * (x - first)) * 256 <= 4096 * (64 * 63 / 2) * 256 < 2^32.
///
/// Returns false (and leaves `out` unchanged) when the region has no structure above its edges
/// (every weight zero), which is not a stripe. On success `*peak_out`, when given, receives the
/// region's brightest pixel in DN.
template <typename Pixel>
constexpr bool region_centroid(const Pixel* line, std::int32_t line_size_px, std::int32_t first_px,
                               std::int32_t last_px, density_weight<Pixel> weight,
                               std::uint32_t saturation_dn, subpixel& out,
                               std::uint32_t* peak_out = nullptr) noexcept {
  const std::uint32_t left_dn = first_px > 0 ? line[first_px - 1] : line[first_px];
  const std::uint32_t right_dn = last_px + 1 < line_size_px ? line[last_px + 1] : line[last_px];
  const std::uint32_t floor_dn = left_dn > right_dn ? left_dn : right_dn;
  const std::uint32_t floor_w = weight(floor_dn);
  std::uint32_t sum_w = 0;
  std::uint32_t sum_wx = 0;
  std::uint32_t peak_dn = 0;
  detail::with_weight_of(weight, [&](auto weight_of) noexcept {
    detail::centroid_sums<decltype(weight_of)> sums{weight_of, floor_dn, floor_w};
    for (std::int32_t x = first_px; x <= last_px; ++x) sums.add(line[x]);
    const std::uint32_t n = static_cast<std::uint32_t>(last_px - first_px + 1);
    sum_w = sums.sum_w(n);
    sum_wx = sums.moment(n);
    peak_dn = sums.peak_dn();
  });
  if (sum_w == 0) return false;
  if (peak_out != nullptr) *peak_out = peak_dn;
  if (peak_dn < saturation_dn || floor_dn >= saturation_dn) {
    out = detail::centroid_from_sums(first_px, sum_w, sum_wx);
    return true;
  }
  // Half-level crossings. Every pixel outside [first, last] is <= floor < level, and the peak is
  // >= level, so both searches end inside the region and both denominators are positive.
  const std::uint32_t level = (floor_dn + saturation_dn + 1) / 2;
  auto at = [&](std::int32_t x) noexcept -> std::uint32_t {
    return x < 0 ? 0u : (x >= line_size_px ? 0u : static_cast<std::uint32_t>(line[x]));
  };
  std::int32_t xl = first_px;
  while (at(xl) < level) ++xl;
  std::int32_t xr = last_px;
  while (at(xr) < level) --xr;
  const std::uint32_t dl = at(xl) - at(xl - 1);
  const std::uint32_t dr = at(xr) - at(xr + 1);
  const std::int32_t left_q8 = (xl - 1) * subpixel::one_px_q8 +
                               static_cast<std::int32_t>(div_round_u32((level - at(xl - 1)) << 8, dl));
  const std::int32_t right_q8 = xr * subpixel::one_px_q8 +
                                static_cast<std::int32_t>(div_round_u32((at(xr) - level) << 8, dr));
  const std::int32_t sum_q8 = left_q8 + right_q8;
  out = subpixel::from_q8(sum_q8 >= 0 ? (sum_q8 + 1) / 2 : -((-sum_q8 + 1) / 2));
  return true;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CENTROID_HPP
