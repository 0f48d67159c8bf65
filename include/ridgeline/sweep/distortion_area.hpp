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
// a margin along the row and over the neighbouring rows (the laser's tails below the threshold). A row with more runs than spans merges the
// last ones into one larger span: the area only grows, which keeps the separation conservative.
// Integer arithmetic per pixel; no heap.
#ifndef RIDGELINE_SWEEP_DISTORTION_AREA_HPP
#define RIDGELINE_SWEEP_DISTORTION_AREA_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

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
  /// Each run of distorted pixels is widened by this many pixels on each side along the row,
  /// 0..255 (the laser's tails across a roughly vertical line).
  std::int32_t margin_px = 3;
  /// ... and by this many rows up and down, 0..max_vertical_margin_px (the tails across a
  /// roughly horizontal line, stripe_axis cols).
  std::int32_t vertical_margin_px = 3;
};

/// The largest vertical margin (it sets the mask ring of the separator: 2 m + 1 rows).
inline constexpr std::int32_t max_vertical_margin_px = 8;

/// invalid_argument for a value outside its documented range, ok otherwise.
constexpr status validate(const separation_thresholds& t) noexcept {
  if ((t.laser_channels & 7) == 0 || t.laser_channels > 7) return status::invalid_argument;
  for (int c = 0; c < 3; ++c)
    if (t.fixed_dn[c] < 1 || t.fixed_dn[c] > 65535) return status::invalid_argument;
  if (t.noise_factor_permille < 1 || t.noise_factor_permille > 100000) return status::invalid_argument;
  if (t.min_dn_8bit < 1 || t.min_dn_8bit > 255) return status::invalid_argument;
  if (t.sample_step < 1 || t.sample_step > 64) return status::invalid_argument;
  if (t.margin_px < 0 || t.margin_px > 255) return status::invalid_argument;
  if (t.vertical_margin_px < 0 || t.vertical_margin_px > max_vertical_margin_px) return status::invalid_argument;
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
  const std::int32_t d = static_cast<std::int32_t>(a) - static_cast<std::int32_t>(b);
  return d > 0 ? d : 0;  // a select, not a branch: the noise makes the sign unpredictable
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

/// Q8 weights that combine the channels of a laser-only difference into one grey value: the
/// matched combination for the laser's colour l (its value per channel on a white target, any
/// scale), w_c = l_c l_max / |l|^2, so that w . l = l_max: the grey image is the laser's signal
/// in its strongest channel, the channels it shows in add their signal and the ones it does
/// not show in add no noise (the best signal-to-noise ratio for equal noise per channel).
/// A white laser (1, 1, 1) gives the mean of the channels, a pure red one the red channel.
/// weights_for_colour: invalid_argument for a negative or all-zero colour.
struct laser_weights {
  std::int32_t q8[3] = {85, 85, 85};
};
inline status weights_for_colour(double r, double g, double b, laser_weights& out) noexcept {
  if (!(r >= 0.0) || !(g >= 0.0) || !(b >= 0.0)) return status::invalid_argument;
  const double n2 = r * r + g * g + b * b;
  if (!(n2 > 0.0) || !(n2 < 1e300)) return status::invalid_argument;
  const double mx = r > g ? (r > b ? r : b) : (g > b ? g : b);
  const double v[3] = {r, g, b};
  for (int c = 0; c < 3; ++c) out.q8[c] = static_cast<std::int32_t>(v[c] * mx / n2 * 256.0 + 0.5);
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

/// Albedo normalisation of the laser-only image. The laser's value at a pixel is the laser's
/// irradiance times the surface's albedo, so a textured surface modulates the stripe's profile
/// and pulls its centre towards the brighter side (0.14 px RMS on the simulator's shell with an
/// ideal background). The restored background is the same albedo times the lights' smooth
/// shading: dividing by it cancels the texture. out = v reference / max(B, reference /
/// max_gain), B = sum_c (background_c - offset_c), clamped to the bit depth (by a Q16
/// reciprocal, see normaliser). Not in the seed
/// (section 3.3 subtracts only); it brings the simulator's shell to 0.088 px.
struct albedo_normalisation {
  bool enabled = true;
  /// The background level (sum of the three channels minus the offsets) that keeps the laser's
  /// value unchanged, DN; 0 = 2^(bit_depth - 1).
  std::int32_t reference_dn = 0;
  /// The constant part of the background per channel, DN (the water's backscatter: the lights
  /// file's backscatter_dn), 0..65535.
  std::int32_t offset_dn[3] = {0, 0, 0};
  /// The largest gain (in shadows the background is dark), 1..64.
  std::int32_t max_gain = 8;
};

constexpr status validate(const albedo_normalisation& a) noexcept {
  if (a.reference_dn < 0 || a.reference_dn > 3 * 65535 || a.max_gain < 1 || a.max_gain > 64)
    return status::invalid_argument;
  for (int c = 0; c < 3; ++c)
    if (a.offset_dn[c] < 0 || a.offset_dn[c] > 65535) return status::invalid_argument;
  return status::ok;
}

/// albedo_normalisation resolved for a bit depth (at configure). The division is made by a Q16
/// reciprocal: r(B) = (ref 2^16 + B'/2) / B' with B' = max(B - offsets, ref / max_gain), and
/// out = min(max, (v r(B) + 2^15) >> 16). For 8-bit samples r is a table over the 766 possible
/// sums (no division and no branch per pixel); 16-bit samples compute it per pixel.
struct normaliser {
  bool enabled = false;
  std::int64_t reference = 1, floor = 1, offset = 0;
  std::int32_t max_dn = 255;
  std::uint32_t recip8[3 * 255 + 1] = {};
};
constexpr std::int64_t normaliser_reciprocal(const normaliser& n, std::int64_t sum) noexcept {
  std::int64_t b = sum - n.offset;
  b = b < n.floor ? n.floor : b;
  return ((n.reference << 16) + b / 2) / b;
}
constexpr normaliser make_normaliser(const albedo_normalisation& a, int bit_depth) noexcept {
  normaliser n;
  n.enabled = a.enabled;
  n.reference = a.reference_dn > 0 ? a.reference_dn : (std::int64_t{1} << (bit_depth - 1));
  n.floor = n.reference / a.max_gain > 0 ? n.reference / a.max_gain : 1;
  n.offset = static_cast<std::int64_t>(a.offset_dn[0]) + a.offset_dn[1] + a.offset_dn[2];
  n.max_dn = (1 << bit_depth) - 1;
  if (bit_depth <= 8)
    for (std::int64_t sum = 0; sum <= 3 * 255; ++sum)
      n.recip8[sum] = static_cast<std::uint32_t>(normaliser_reciprocal(n, sum));
  return n;
}

/// The normalised laser value of v at a pixel whose background samples are b[0..3).
template <typename Pixel>
constexpr Pixel normalised_laser(Pixel v, const Pixel* b, const normaliser& n) noexcept {
  if (!n.enabled) return v;
  if constexpr (sizeof(Pixel) == 1) {
    // v <= 255 and r <= 64 x 2^16: 32 bits suffice.
    const std::uint32_t r = n.recip8[static_cast<std::uint32_t>(b[0]) + b[1] + b[2]];
    const std::uint32_t o = (static_cast<std::uint32_t>(v) * r + 32768u) >> 16;
    return static_cast<Pixel>(o > static_cast<std::uint32_t>(n.max_dn) ? static_cast<std::uint32_t>(n.max_dn) : o);
  } else {
    const std::int64_t r = normaliser_reciprocal(n, static_cast<std::int64_t>(b[0]) + b[1] + b[2]);
    const std::int64_t o = (static_cast<std::int64_t>(v) * r + 32768) >> 16;
    return static_cast<Pixel>(o > n.max_dn ? n.max_dn : o);
  }
}

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_DISTORTION_AREA_HPP
