// ridgeline: the distance of every pixel to the nearest laser point (issue 15 item 5, seed
// section 3.4: the fusion weights the laser and the photometric depth by the distance to the
// nearest laser line). An exact Euclidean distance transform in two passes over caller storage
// (Felzenszwalb and Huttenlocher's lower envelope of parabolas): along each row the distance to
// the nearest laser pixel of the row, then along each column the envelope of (dy^2 + row
// distance^2). Integer arithmetic only (squared distances in px^2, the envelope's breakpoints as
// exact fractions in 64 bits), no heap, so it can run on a head.
#ifndef RIDGELINE_FUSION_LASER_DISTANCE_HPP
#define RIDGELINE_FUSION_LASER_DISTANCE_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace fusion {

/// The squared distance of a pixel with no laser pixel anywhere in the image.
inline constexpr std::uint32_t no_laser_distance2 = 0xFFFFFFFFu;

/// The largest side the transform accepts, px (squared distances then fit in 31 bits).
inline constexpr std::int32_t laser_distance_max_side_px = 32767;

/// The number of std::int64_t the transform needs as scratch for a width x height image.
constexpr std::size_t laser_distance_scratch_count(std::int32_t width_px, std::int32_t height_px) noexcept {
  const std::int32_t n = width_px > height_px ? width_px : height_px;
  return n < 1 ? 0u : 4u * static_cast<std::size_t>(n) + 2u;
}

/// Squared Euclidean distances (px^2) from every pixel to the nearest pixel with a non-zero
/// `laser` mask value: `laser` is width x height bytes with row stride `laser_stride` (bytes),
/// `distance2_px2` width x height values with row stride `out_stride` (values). Pixels of an
/// image without any laser pixel get no_laser_distance2.
/// Returns ok; invalid_argument (nothing written) for a size outside 1..laser_distance_max_side_px,
/// a stride below the width, a null pointer, or scratch smaller than
/// laser_distance_scratch_count(width_px, height_px).
inline status squared_laser_distance(const std::uint8_t* laser, std::int32_t width_px, std::int32_t height_px,
                                     std::size_t laser_stride, std::uint32_t* distance2_px2, std::size_t out_stride,
                                     std::int64_t* scratch, std::size_t scratch_count) noexcept {
  if (laser == nullptr || distance2_px2 == nullptr || scratch == nullptr) return status::invalid_argument;
  if (width_px < 1 || height_px < 1 || width_px > laser_distance_max_side_px || height_px > laser_distance_max_side_px)
    return status::invalid_argument;
  const std::size_t w = static_cast<std::size_t>(width_px), h = static_cast<std::size_t>(height_px);
  if (laser_stride < w || out_stride < w) return status::invalid_argument;
  if (scratch_count < laser_distance_scratch_count(width_px, height_px)) return status::invalid_argument;

  // Pass 1, along rows: the squared distance to the nearest laser pixel of the same row.
  const std::uint32_t far = no_laser_distance2;
  for (std::size_t v = 0; v < h; ++v) {
    const std::uint8_t* m = laser + v * laser_stride;
    std::uint32_t* out = distance2_px2 + v * out_stride;
    std::int64_t last = -1;
    for (std::size_t u = 0; u < w; ++u) {
      if (m[u] != 0) last = static_cast<std::int64_t>(u);
      out[u] = last < 0 ? far : static_cast<std::uint32_t>(static_cast<std::int64_t>(u) - last);
    }
    last = -1;
    for (std::size_t u = w; u-- > 0;) {
      if (m[u] != 0) last = static_cast<std::int64_t>(u);
      if (last >= 0) {
        const std::uint32_t d = static_cast<std::uint32_t>(last - static_cast<std::int64_t>(u));
        if (d < out[u]) out[u] = d;
      }
    }
    for (std::size_t u = 0; u < w; ++u)
      if (out[u] != far) out[u] *= out[u];
  }

  // Pass 2, along columns: d2(y) = min over rows q with a finite f(q) of (y - q)^2 + f(q), the
  // lower envelope of parabolas. Site k's parabola is lowest from z[k] to z[k + 1] (exact
  // fractions num / den, den > 0).
  std::int64_t* f = scratch;               // h: the column's squared row distances
  std::int64_t* site = f + h;              // h: the envelope's rows
  std::int64_t* z_num = site + h;          // h + 1
  std::int64_t* z_den = z_num + (h + 1);   // h + 1
  for (std::size_t u = 0; u < w; ++u) {
    std::size_t count = 0;  // envelope size
    for (std::size_t q = 0; q < h; ++q) {
      const std::uint32_t fq = distance2_px2[q * out_stride + u];
      f[q] = fq == far ? -1 : static_cast<std::int64_t>(fq);
      if (f[q] < 0) continue;
      const std::int64_t qq = static_cast<std::int64_t>(q);
      for (;;) {
        if (count == 0) {
          site[0] = qq;
          count = 1;
          break;
        }
        const std::int64_t p = site[count - 1];
        // The abscissa where q's parabola meets p's: ((f_q + q^2) - (f_p + p^2)) / (2 (q - p)).
        const std::int64_t num = (f[q] + qq * qq) - (f[p] + p * p);
        const std::int64_t den = 2 * (qq - p);
        // Pop p while the intersection lies at or before p's own start (p is never lowest).
        if (count > 1 && num * z_den[count - 1] <= z_num[count - 1] * den) {
          --count;
          continue;
        }
        z_num[count] = num;
        z_den[count] = den;
        site[count] = qq;
        ++count;
        break;
      }
    }
    if (count == 0) {
      for (std::size_t y = 0; y < h; ++y) distance2_px2[y * out_stride + u] = far;
      continue;
    }
    std::size_t k = 0;
    for (std::size_t y = 0; y < h; ++y) {
      const std::int64_t yy = static_cast<std::int64_t>(y);
      // Move on while the next site's interval starts before y (z[k + 1] < y).
      while (k + 1 < count && z_num[k + 1] < yy * z_den[k + 1]) ++k;
      const std::int64_t dy = yy - site[k];
      distance2_px2[y * out_stride + u] = static_cast<std::uint32_t>(dy * dy + f[site[k]]);
    }
  }
  return status::ok;
}

}  // namespace fusion
}  // namespace ridgeline

#endif  // RIDGELINE_FUSION_LASER_DISTANCE_HPP
