// ridgeline: the laser-distorted area of a frame of the sweep (seed section 3.3, first step:
// "threshold segmentation is performed on each channel, and their intersection is exploited to
// find the area where the pixel grayscale value is distorted").
//
// The scene is textured and lit by three coloured lights, so one absolute threshold per channel
// cannot tell the laser from a bright patch of the scene. The default reference is per pixel:
// the per-pixel minimum of the frames seen so far in the sweep (the scene is static and the laser
// moves, so the minimum is the laser-free background wherever the laser has moved on). A pixel
// is distorted where, for the laser's channels, frame - reference exceeds the channel's
// threshold. The threshold is fixed (per channel, DN) or measured per frame from the noise of
// the difference (its 90th percentile on a sample of pixels, times a factor, at least a floor).
// The channels are combined by union (any laser channel over its threshold: the default, for a
// laser that shows in one or two channels) or by intersection (all of them: the seed's wording,
// for a white laser).
//
// The area is kept compact: per row at most MaxSpans sorted, disjoint spans [x0, x1), widened by
// a margin (the laser's tails below the threshold). A row with more runs than spans merges the
// last ones into one larger span: the area only grows, which keeps the separation conservative.
// Integer arithmetic per pixel; no heap.
#ifndef RIDGELINE_SWEEP_DISTORTION_AREA_HPP
#define RIDGELINE_SWEEP_DISTORTION_AREA_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace sweep {

/// What the distortion threshold compares a frame with.
enum class distortion_reference : std::uint8_t {
  /// The per-pixel minimum of the sweep's frames so far (from the first ring fill on): for a
  /// textured, lit scene. The default.
  running_minimum = 0,
  /// Zero: the frame's own value against the threshold (a dark scene, or the seed's literal
  /// binarisation).
  absolute,
};

/// How the threshold of each channel is set.
enum class threshold_source : std::uint8_t {
  fixed = 0,  ///< separation_thresholds::fixed_dn per channel
  automatic,  ///< per frame from the measured noise of frame - reference (see below)
};

/// How the channels' tests are combined into one distorted mask.
enum class channel_combine : std::uint8_t {
  any = 0,  ///< union over the laser's channels (a red or green laser: one or two channels)
  all,      ///< intersection over the laser's channels (the seed's wording; a white laser)
};

/// The threshold settings.
struct separation_thresholds {
  distortion_reference reference = distortion_reference::running_minimum;
  threshold_source source = threshold_source::automatic;
  channel_combine combine = channel_combine::any;
  /// The channels in which the laser shows, bit c for rgb_channel c (1 = r, 2 = g, 4 = b).
  std::uint8_t laser_channels = 7;
  /// Fixed thresholds per channel in DN of the frame (source fixed), >= 1.
  std::int32_t fixed_dn[3] = {24, 24, 24};
  /// Automatic: the threshold is factor x the 90th percentile of frame - reference over a
  /// sample of pixels (most of them background: noise and the reference's bias), in per-mille.
  std::int32_t noise_factor_permille = 2500;
  /// Automatic: the threshold is at least this, DN of an 8-bit frame (scaled by the bit depth).
  std::int32_t min_dn_8bit = 6;
  /// Every n-th row and every n-th pixel of it are sampled for the automatic threshold, >= 1.
  std::int32_t sample_step = 4;
  /// Each run of distorted pixels is widened by this many pixels on each side, 0..255.
  std::int32_t margin_px = 3;
};

/// invalid_argument for a value outside its documented range, ok otherwise.
constexpr status validate(const separation_thresholds& t) noexcept {
  if ((t.laser_channels & 7) == 0 || t.laser_channels > 7) return status::invalid_argument;
  for (int c = 0; c < 3; ++c)
    if (t.fixed_dn[c] < 1 || t.fixed_dn[c] > 65535) return status::invalid_argument;
  if (t.noise_factor_permille < 1 || t.noise_factor_permille > 100000) return status::invalid_argument;
  if (t.min_dn_8bit < 1 || t.min_dn_8bit > 255) return status::invalid_argument;
  if (t.sample_step < 1 || t.sample_step > 64) return status::invalid_argument;
  if (t.margin_px < 0 || t.margin_px > 255) return status::invalid_argument;
  return status::ok;
}

/// One run of distorted pixels in a row: [x0, x1).
struct row_span {
  std::uint16_t x0 = 0;
  std::uint16_t x1 = 0;
};

/// True when the sorted span lists a[0..na) and b[0..nb) share a pixel (two-pointer walk).
inline bool spans_intersect(const row_span* a, std::size_t na, const row_span* b, std::size_t nb) noexcept {
  std::size_t i = 0, k = 0;
  while (i < na && k < nb) {
    if (a[i].x1 <= b[k].x0) {
      ++i;
    } else if (b[k].x1 <= a[i].x0) {
      ++k;
    } else {
      return true;
    }
  }
  return false;
}

/// Saturating difference a - b (0 when b >= a).
template <typename Pixel>
constexpr std::int32_t sat_sub(Pixel a, Pixel b) noexcept {
  return a > b ? static_cast<std::int32_t>(a) - static_cast<std::int32_t>(b) : 0;
}

/// The per-frame thresholds of the three channels, DN (a channel not in the laser's set is
/// ignored by the mask).
struct channel_levels {
  std::int32_t dn[3] = {0, 0, 0};
};

/// Collects the runs of a row's mask (one byte per pixel, non-zero = distorted) into at most
/// MaxSpans spans, each widened by margin_px and clipped to the row, overlapping spans merged.
/// Returns the number of spans; `merged` is set when the row had more runs than spans (the last
/// span then covers the rest).
template <std::size_t MaxSpans>
inline std::size_t spans_from_mask(const std::uint8_t* mask, std::int32_t width_px, std::int32_t margin_px,
                                   row_span* out, bool& merged) noexcept {
  static_assert(MaxSpans >= 1, "a row needs room for one span at least");
  std::size_t n = 0;
  merged = false;
  std::int32_t x = 0;
  while (x < width_px) {
    // Skip clean pixels eight at a time: most of a row is clean.
    while (x + 8 <= width_px) {
      std::uint64_t w = 0;
      std::memcpy(&w, mask + x, 8);
      if (w != 0) break;
      x += 8;
    }
    while (x < width_px && mask[x] == 0) ++x;
    if (x >= width_px) break;
    const std::int32_t start = x;
    while (x < width_px && mask[x] != 0) ++x;
    const std::int32_t a = start - margin_px < 0 ? 0 : start - margin_px;
    const std::int32_t b = x + margin_px > width_px ? width_px : x + margin_px;
    if (n > 0 && a <= static_cast<std::int32_t>(out[n - 1].x1)) {
      out[n - 1].x1 = static_cast<std::uint16_t>(b);
    } else if (n < MaxSpans) {
      out[n++] = row_span{static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b)};
    } else {
      out[n - 1].x1 = static_cast<std::uint16_t>(b);
      merged = true;
    }
  }
  return n;
}

/// The mask of one row: mask[x] = 1 where the laser's channels of `row` (interleaved RGB) exceed
/// `ref` (the reference row, same layout; null = absolute) by their levels, combined as asked.
/// Plain loops the compiler vectorises.
template <typename Pixel>
inline void distortion_mask_row(const Pixel* row, const Pixel* ref, std::int32_t width_px, const channel_levels& t,
                                std::uint8_t channels, channel_combine combine, std::uint8_t* mask) noexcept {
  // Channels outside the laser's set pass "any" as false and "all" as true.
  const bool all = combine == channel_combine::all;
  const std::int32_t big = 1 << 30;
  const std::int32_t t0 = (channels & 1) ? t.dn[0] : (all ? -1 : big);
  const std::int32_t t1 = (channels & 2) ? t.dn[1] : (all ? -1 : big);
  const std::int32_t t2 = (channels & 4) ? t.dn[2] : (all ? -1 : big);
  if (ref == nullptr) {
    for (std::int32_t x = 0; x < width_px; ++x) {
      const bool a = row[3 * x] > t0, b = row[3 * x + 1] > t1, c = row[3 * x + 2] > t2;
      mask[x] = static_cast<std::uint8_t>(all ? (a & b & c) : (a | b | c));
    }
    return;
  }
  for (std::int32_t x = 0; x < width_px; ++x) {
    const std::int32_t d0 = static_cast<std::int32_t>(row[3 * x]) - ref[3 * x];
    const std::int32_t d1 = static_cast<std::int32_t>(row[3 * x + 1]) - ref[3 * x + 1];
    const std::int32_t d2 = static_cast<std::int32_t>(row[3 * x + 2]) - ref[3 * x + 2];
    const bool a = d0 > t0, b = d1 > t1, c = d2 > t2;
    mask[x] = static_cast<std::uint8_t>(all ? (a & b & c) : (a | b | c));
  }
}

/// The automatic levels: per channel, factor x the 90th percentile of max(frame - ref, 0) over
/// every sample_step-th pixel of every sample_step-th row (ref null: of the frame itself), at
/// least min_dn_8bit scaled to the bit depth. `frame` and `ref` are interleaved RGB with
/// `stride` samples per row. Differences are binned at 2^(bit_depth - 10) DN for deep frames.
template <typename Pixel>
inline channel_levels automatic_levels(const Pixel* frame, const Pixel* ref, std::int32_t width_px,
                                       std::int32_t height_px, std::ptrdiff_t stride, int bit_depth,
                                       const separation_thresholds& t) noexcept {
  constexpr std::int32_t bins = 1024;
  std::uint32_t hist[3][bins] = {};
  const int shift = bit_depth > 10 ? bit_depth - 10 : 0;
  std::uint32_t count = 0;
  for (std::int32_t y = 0; y < height_px; y += t.sample_step) {
    const Pixel* f = frame + y * stride;
    const Pixel* r = ref == nullptr ? nullptr : ref + y * stride;
    for (std::int32_t x = 0; x < width_px; x += t.sample_step) {
      for (int c = 0; c < 3; ++c) {
        std::int32_t d = r == nullptr ? static_cast<std::int32_t>(f[3 * x + c]) : sat_sub(f[3 * x + c], r[3 * x + c]);
        d >>= shift;
        ++hist[c][d >= bins ? bins - 1 : d];
      }
      ++count;
    }
  }
  channel_levels out;
  const std::int32_t floor_dn = t.min_dn_8bit << (bit_depth > 8 ? bit_depth - 8 : 0);
  const std::uint32_t rank = count - count / 10;  // the 90th percentile
  for (int c = 0; c < 3; ++c) {
    std::uint32_t acc = 0;
    std::int32_t b = 0;
    for (; b < bins - 1; ++b) {
      acc += hist[c][b];
      if (acc >= rank) break;
    }
    // The bin's upper edge, in DN.
    const std::int64_t p90 = (static_cast<std::int64_t>(b + 1) << shift) - 1;
    const std::int64_t level = p90 * t.noise_factor_permille / 1000;
    out.dn[c] = level > floor_dn ? static_cast<std::int32_t>(level > 65535 ? 65535 : level) : floor_dn;
  }
  return out;
}

/// The levels of a frame: the fixed ones, or automatic_levels.
template <typename Pixel>
inline channel_levels frame_levels(const Pixel* frame, const Pixel* ref, std::int32_t width_px,
                                   std::int32_t height_px, std::ptrdiff_t stride, int bit_depth,
                                   const separation_thresholds& t) noexcept {
  if (t.source == threshold_source::fixed) {
    channel_levels l;
    for (int c = 0; c < 3; ++c) l.dn[c] = t.fixed_dn[c];
    return l;
  }
  return automatic_levels(frame, ref, width_px, height_px, stride, bit_depth, t);
}

/// Q8 weights (sum 256) that combine the channels of a laser-only difference into one grey
/// value: proportional to the laser's colour (its value per channel on a white target, any
/// scale), so the grey image keeps the laser's full signal and the channels it does not show in
/// add no noise. invalid_argument for a negative or all-zero colour.
struct laser_weights {
  std::int32_t q8[3] = {86, 85, 85};
};
inline status weights_for_colour(double r, double g, double b, laser_weights& out) noexcept {
  if (!(r >= 0.0) || !(g >= 0.0) || !(b >= 0.0)) return status::invalid_argument;
  const double s = r + g + b;
  if (!(s > 0.0)) return status::invalid_argument;
  const double v[3] = {r / s, g / s, b / s};
  std::int32_t sum = 0;
  int biggest = 0;
  for (int c = 0; c < 3; ++c) {
    out.q8[c] = static_cast<std::int32_t>(v[c] * 256.0 + 0.5);
    sum += out.q8[c];
    if (v[c] > v[biggest]) biggest = c;
  }
  out.q8[biggest] += 256 - sum;  // exactly 256 in all
  return status::ok;
}

/// One laser-only grey pixel from frame and background samples: (sum_c w_c max(f_c - b_c, 0)
/// + 128) >> 8, clamped to max_dn.
template <typename Pixel>
constexpr Pixel laser_value(const Pixel* f, const Pixel* b, const laser_weights& w, std::int32_t max_dn) noexcept {
  const std::int32_t v =
      (w.q8[0] * sat_sub(f[0], b[0]) + w.q8[1] * sat_sub(f[1], b[1]) + w.q8[2] * sat_sub(f[2], b[2]) + 128) >> 8;
  return static_cast<Pixel>(v > max_dn ? max_dn : v);
}

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_DISTORTION_AREA_HPP
