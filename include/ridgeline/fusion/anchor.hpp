// ridgeline: anchoring the integrated photometric surface to the laser points (issue 15 item 5,
// seed section 3.4, "a weighted method ... leveraging the distance between points from point
// clouds and laser line information").
//
// The laser points (triangulated: accurate, but sparse, one per image row per frame) give the
// residual r = ln Z_laser - ln Z_photometric at their sub-pixel positions. Along each row the
// residual is interpolated between the nearest laser point on the left (distance d_l) and on the
// right (d_r) with the weights d_r / (d_l + d_r) and d_l / (d_l + d_r): weight 1 on a line,
// falling linearly with the distance to it, and the fused depth
//   ln Z = ln Z_photometric + r_interpolated
// equals the laser on every line and keeps the photometric shape between them. Rows where no
// line is close enough are filled along the columns the same way. Beyond the outermost lines the
// nearest residual is held for at most max_extrapolation_px; gaps wider than max_gap_px stay
// unknown (NaN).
//
// No heap; caller storage. Float: this runs once per pixel of the dense map on the host, after
// the host's integration (host/normal_integration.hpp), not in the head's per-row path.
#ifndef RIDGELINE_FUSION_ANCHOR_HPP
#define RIDGELINE_FUSION_ANCHOR_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace fusion {

/// One laser point of a row: its sub-pixel column and the value carried (the log-depth
/// residual).
struct row_sample {
  float x_px = 0.0f;
  float value = 0.0f;
  /// The region (connected part of the surface, host/depth_fusion.hpp's label_regions) the
  /// sample lies in; only interpolate_row_regions reads it.
  std::int32_t region = 0;
};

/// The interpolation weights of the two nearest lines at distances d_left and d_right (px, >= 0):
/// {d_right, d_left} / (d_left + d_right); {1, 0} on the left line itself.
struct pair_weights {
  float left = 1.0f;
  float right = 0.0f;
};
constexpr pair_weights line_weights(float d_left_px, float d_right_px) noexcept {
  const float sum = d_left_px + d_right_px;
  if (!(sum > 0.0f)) return pair_weights{1.0f, 0.0f};
  return pair_weights{d_right_px / sum, d_left_px / sum};
}

struct anchor_limits {
  float max_gap_px = 64.0f;             ///< farther apart than this, two lines are not bridged
  /// Beyond the outermost line, hold its value this far (bench_fusion's methods table: since
  /// the region fill takes each region's median residual where no line reaches, the limit
  /// rarely matters; 16 px instead of 400 px keeps 99 % coverage on the default scene).
  float max_extrapolation_px = 400.0f;
};

/// Sorts `samples` by x_px in place (insertion sort: a row holds one sample per frame, tens).
inline void sort_row_samples(row_sample* samples, std::size_t count) noexcept {
  for (std::size_t i = 1; i < count; ++i) {
    const row_sample s = samples[i];
    std::size_t j = i;
    while (j > 0 && samples[j - 1].x_px > s.x_px) {
      samples[j] = samples[j - 1];
      --j;
    }
    samples[j] = s;
  }
}

/// Interpolates one row: out[u] (u = 0..width-1, pixel centres at integers) from `samples`
/// sorted by x_px (sort_row_samples), with the weights of line_weights and the limits above;
/// NaN where no sample is close enough. Samples with a non-finite x or value are skipped.
/// Returns ok, or invalid_argument (nothing written) for a null out, width < 1, or negative limits.
inline status interpolate_row(const row_sample* samples, std::size_t count, std::int32_t width_px, float* out,
                              const anchor_limits& lim = anchor_limits{}) noexcept {
  if (out == nullptr || width_px < 1 || (count > 0 && samples == nullptr) || !(lim.max_gap_px >= 0.0f) ||
      !(lim.max_extrapolation_px >= 0.0f))
    return status::invalid_argument;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::size_t next = 0;      // the first sample with x > u
  std::size_t left = count;  // the last valid sample with x <= u (count: none)
  for (std::int32_t u = 0; u < width_px; ++u) {
    const float x = static_cast<float>(u);
    while (next < count && !(samples[next].x_px > x)) {
      if (std::isfinite(samples[next].x_px) && std::isfinite(samples[next].value)) left = next;
      ++next;
    }
    std::size_t right = next;
    while (right < count && !(std::isfinite(samples[right].x_px) && std::isfinite(samples[right].value))) ++right;
    const bool has_l = left < count, has_r = right < count;
    float v = nan;
    if (has_l && has_r) {
      const float dl = x - samples[left].x_px, dr = samples[right].x_px - x;
      if (dl + dr <= lim.max_gap_px) {
        const pair_weights wt = line_weights(dl, dr);
        v = wt.left * samples[left].value + wt.right * samples[right].value;
      } else if (dl <= lim.max_extrapolation_px) {
        v = samples[left].value;
      } else if (dr <= lim.max_extrapolation_px) {
        v = samples[right].value;
      }
    } else if (has_l) {
      if (x - samples[left].x_px <= lim.max_extrapolation_px) v = samples[left].value;
    } else if (has_r) {
      if (samples[right].x_px - x <= lim.max_extrapolation_px) v = samples[right].value;
    }
    out[u] = v;
  }
  return status::ok;
}

/// interpolate_row within regions: out[u] is interpolated as interpolate_row does, but only
/// from the samples whose region equals region_row[u] (the region label of pixel u; <= 0: no
/// region, out[u] = NaN), so no value crosses a region's edge: a depth discontinuity. Within a
/// region the nearest valid sample of the same region on each side is used, bridging other
/// regions between them (within max_gap_px); with samples on one side only, that side's value
/// is held (within max_extrapolation_px); a region the row's samples miss stays NaN. `samples`
/// sorted by x_px. Returns ok, or invalid_argument (nothing written) as interpolate_row, or for
/// a null region_row.
inline status interpolate_row_regions(const row_sample* samples, std::size_t count, const std::int32_t* region_row,
                                      std::int32_t width_px, float* out, const anchor_limits& lim = anchor_limits{}) noexcept {
  if (out == nullptr || region_row == nullptr || width_px < 1 || (count > 0 && samples == nullptr) ||
      !(lim.max_gap_px >= 0.0f) || !(lim.max_extrapolation_px >= 0.0f))
    return status::invalid_argument;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto usable = [&](std::size_t k, std::int32_t r) {
    return samples[k].region == r && std::isfinite(samples[k].x_px) && std::isfinite(samples[k].value);
  };
  std::int32_t a = 0;
  while (a < width_px) {
    const std::int32_t r = region_row[a];
    std::int32_t b = a + 1;  // the run [a, b) of region r
    while (b < width_px && region_row[b] == r) ++b;
    if (r <= 0) {
      for (std::int32_t u = a; u < b; ++u) out[u] = nan;
      a = b;
      continue;
    }
    std::size_t next = 0;      // the first sample with x > u
    std::size_t left = count;  // the last usable sample of r with x <= u
    for (std::int32_t u = a; u < b; ++u) {
      const float x = static_cast<float>(u);
      while (next < count && !(samples[next].x_px > x)) {
        if (usable(next, r)) left = next;
        ++next;
      }
      std::size_t right = next;
      while (right < count && !usable(right, r)) ++right;
      const bool has_l = left < count, has_r = right < count;
      float v = nan;
      if (has_l && has_r) {
        const float dl = x - samples[left].x_px, dr = samples[right].x_px - x;
        if (dl + dr <= lim.max_gap_px) {
          const pair_weights wt = line_weights(dl, dr);
          v = wt.left * samples[left].value + wt.right * samples[right].value;
        } else if (dl <= dr && dl <= lim.max_extrapolation_px) {
          v = samples[left].value;
        } else if (dr <= lim.max_extrapolation_px) {
          v = samples[right].value;
        } else if (dl <= lim.max_extrapolation_px) {
          v = samples[left].value;
        }
      } else if (has_l) {
        if (x - samples[left].x_px <= lim.max_extrapolation_px) v = samples[left].value;
      } else if (has_r) {
        if (samples[right].x_px - x <= lim.max_extrapolation_px) v = samples[right].value;
      }
      out[u] = v;
    }
    a = b;
  }
  return status::ok;
}

namespace detail {

// fill_columns on the rows [y0, y1) of column u only.
inline void fill_column_span(float* field, std::size_t stride, std::size_t u, std::size_t y0, std::size_t y1,
                             const anchor_limits& lim) noexcept {
  std::int64_t above = -1;  // the last finite row (of the original values) before y
  std::size_t y = y0;
  while (y < y1) {
    if (std::isfinite(field[y * stride + u])) {
      above = static_cast<std::int64_t>(y);
      ++y;
      continue;
    }
    std::size_t below = y;  // the run of NaNs [y, below)
    while (below < y1 && !std::isfinite(field[below * stride + u])) ++below;
    const bool has_a = above >= 0, has_b = below < y1;
    const float va = has_a ? field[static_cast<std::size_t>(above) * stride + u] : 0.0f;
    const float vb = has_b ? field[below * stride + u] : 0.0f;
    for (std::size_t t = y; t < below; ++t) {
      const float da = has_a ? static_cast<float>(static_cast<std::int64_t>(t) - above) : 0.0f;
      const float db = has_b ? static_cast<float>(below - t) : 0.0f;
      float v = field[t * stride + u];
      if (has_a && has_b && da + db <= lim.max_gap_px) {
        const pair_weights wt = line_weights(da, db);
        v = wt.left * va + wt.right * vb;
      } else if (has_a && da <= lim.max_extrapolation_px && (!has_b || da <= db)) {
        v = va;
      } else if (has_b && db <= lim.max_extrapolation_px) {
        v = vb;
      } else if (has_a && da <= lim.max_extrapolation_px) {
        v = va;
      }
      field[t * stride + u] = v;
    }
    y = below;
  }
}

}  // namespace detail

/// fill_columns within regions: each column is filled only inside its runs of one region
/// (`region`, row stride region_stride; <= 0: no region, left as it is), so no value crosses a
/// region's edge. Returns ok, or invalid_argument (nothing written) as fill_columns, or for a
/// null region or a region stride below the width.
inline status fill_columns_regions(float* field, const std::int32_t* region, std::int32_t width_px,
                                   std::int32_t height_px, std::size_t stride, std::size_t region_stride,
                                   const anchor_limits& lim = anchor_limits{}) noexcept {
  if (field == nullptr || region == nullptr || width_px < 1 || height_px < 1 || stride < static_cast<std::size_t>(width_px) ||
      region_stride < static_cast<std::size_t>(width_px))
    return status::invalid_argument;
  const std::size_t w = static_cast<std::size_t>(width_px), h = static_cast<std::size_t>(height_px);
  for (std::size_t u = 0; u < w; ++u) {
    std::size_t y = 0;
    while (y < h) {
      const std::int32_t r = region[y * region_stride + u];
      std::size_t end = y + 1;
      while (end < h && region[end * region_stride + u] == r) ++end;
      if (r > 0) detail::fill_column_span(field, stride, u, y, end, lim);
      y = end;
    }
  }
  return status::ok;
}

/// Fills the NaN entries of a width x height field (row stride `stride` floats) along its
/// columns: linearly between the nearest finite entries above and below when they are at most
/// max_gap_px apart, else the nearest one within max_extrapolation_px; entries that were finite
/// are left as they are. Returns ok, or invalid_argument (nothing written) for a null field,
/// a size < 1 or a stride below the width.
inline status fill_columns(float* field, std::int32_t width_px, std::int32_t height_px, std::size_t stride,
                           const anchor_limits& lim = anchor_limits{}) noexcept {
  if (field == nullptr || width_px < 1 || height_px < 1 || stride < static_cast<std::size_t>(width_px))
    return status::invalid_argument;
  const std::size_t w = static_cast<std::size_t>(width_px), h = static_cast<std::size_t>(height_px);
  for (std::size_t u = 0; u < w; ++u) {
    std::int64_t above = -1;  // the last finite row (of the original values) before y
    std::size_t y = 0;
    while (y < h) {
      if (std::isfinite(field[y * stride + u])) {
        above = static_cast<std::int64_t>(y);
        ++y;
        continue;
      }
      std::size_t below = y;  // the run of NaNs [y, below)
      while (below < h && !std::isfinite(field[below * stride + u])) ++below;
      const bool has_a = above >= 0, has_b = below < h;
      const float va = has_a ? field[static_cast<std::size_t>(above) * stride + u] : 0.0f;
      const float vb = has_b ? field[below * stride + u] : 0.0f;
      for (std::size_t t = y; t < below; ++t) {
        const float da = has_a ? static_cast<float>(static_cast<std::int64_t>(t) - above) : 0.0f;
        const float db = has_b ? static_cast<float>(below - t) : 0.0f;
        float v = field[t * stride + u];
        if (has_a && has_b && da + db <= lim.max_gap_px) {
          const pair_weights wt = line_weights(da, db);
          v = wt.left * va + wt.right * vb;
        } else if (has_a && da <= lim.max_extrapolation_px && (!has_b || da <= db)) {
          v = va;
        } else if (has_b && db <= lim.max_extrapolation_px) {
          v = vb;
        } else if (has_a && da <= lim.max_extrapolation_px) {
          v = va;
        }
        field[t * stride + u] = v;
      }
      y = below;
    }
  }
  return status::ok;
}

}  // namespace fusion
}  // namespace ridgeline

#endif  // RIDGELINE_FUSION_ANCHOR_HPP
