// ridgeline: synthetic laser stripe frames with ground truth, for tests and benchmarks.
//
// A frame holds one stripe that crosses every image row once. Each row's pixels are the integral
// of the light model over the pixel footprint [x - 0.5, x + 0.5] (pixel centres at integer x):
//
//   background(x) + speckle * (stripe + reflection + halo) + glints + noise
//
// rounded to the nearest integer DN and clipped to [0, 2^bit_depth - 1]. The ground truth of a
// row is the centre x0(y) of the primary stripe (never the reflection).
//
// Reproducibility: the random streams are bit-identical everywhere (rng.hpp). The light model
// uses std::sin, std::exp and std::erf, and the noise std::log; C libraries may round these
// differently in the last bit, and a compiler that fuses multiply-adds (-ffp-contract=fast on
// targets with FMA) changes last bits too. A rendered pixel then changes by 1 DN only when its
// value lies within about 1e-12 DN of a rounding boundary, so frames from two platforms agree
// in all but (very rarely) a few pixels; on one platform and build they are bit-identical.
#ifndef RIDGELINE_SIM_STRIPE_FRAME_HPP
#define RIDGELINE_SIM_STRIPE_FRAME_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// A range of image rows: rows first_row .. first_row + row_count - 1.
struct row_span {
  std::int32_t first_row = 0;  ///< first row of the range
  std::int32_t row_count = 0;  ///< number of rows; 0 marks an unused slot
};

/// Capacity of stripe_scenario::dropouts (explicit gaps).
inline constexpr std::size_t max_dropout_spans = 8;
/// Upper limit of stripe_scenario::random_dropout_count.
inline constexpr std::int32_t max_random_dropouts = 32;
/// Upper limit of stripe_scenario::glint_count.
inline constexpr std::int32_t max_glints = 64;

/// Everything that describes a synthetic stripe frame. The defaults are the "clean" scenario of
/// scenarios.hpp on a 640 x 480, 8-bit frame. Lengths are in pixels (px) or rows, grey levels in
/// digital numbers (DN) of the frame's bit depth, ratios and fractions are plain numbers.
struct stripe_scenario {
  // --- frame ---
  std::int32_t width_px = 640;   ///< rendered width, >= 1
  std::int32_t height_px = 480;  ///< rendered height (rows), >= 1
  int bit_depth = 8;             ///< 1..8 for std::uint8_t frames, 9..16 for std::uint16_t

  // --- centre curve: x0(y) = centre_px + amplitude_px * sin(2 pi y / period_rows + phase_rad)
  //                           + slope_px_per_row * (y - height_px / 2) ---
  double centre_px = 319.5;         ///< curve offset, px (default: the middle of 640 columns)
  double amplitude_px = 30.0;       ///< sine amplitude, px
  double period_rows = 400.0;       ///< sine period, rows, > 0
  double phase_rad = 0.0;           ///< sine phase, radians
  double slope_px_per_row = 0.0;    ///< linear tilt, px per row, about the middle row

  // --- primary stripe: a Gaussian of height peak(y) and std sigma_px, integrated per pixel,
  //     peak(y) = peak_dn * (1 + intensity_modulation * sin(2 pi y / intensity_period_rows)) ---
  double peak_dn = 200.0;                ///< Gaussian height, DN, >= 0 (may exceed full scale)
  double sigma_px = 2.0;                 ///< Gaussian standard deviation, px, > 0
  double intensity_modulation = 0.0;     ///< peak modulation depth, fraction in [0, 1]
  double intensity_period_rows = 250.0;  ///< modulation period, rows, > 0

  // --- background: background_dn + background_gradient_dn_per_px * (x - (width_px - 1) / 2) ---
  double background_dn = 10.0;                 ///< mean background level, DN
  double background_gradient_dn_per_px = 0.0;  ///< linear gradient across each row, DN per px

  // --- noise ---
  double noise_sigma_dn = 2.0;    ///< additive Gaussian noise std, DN, >= 0, independent per pixel
  double speckle_contrast = 0.0;  ///< speckle: the laser light of each pixel is multiplied by
                                  ///< max(0, 1 + speckle_contrast * N(0,1)); >= 0

  // --- secondary reflection: a weaker pixel-integrated Gaussian beside the stripe ---
  double reflection_ratio = 0.0;       ///< its height as a fraction of peak(y), >= 0 (0: none)
  double reflection_offset_px = 12.0;  ///< its centre minus x0(y), px (either sign)
  double reflection_sigma_px = 2.5;    ///< its standard deviation, px, > 0 when used

  // --- asymmetric halo (edge diffusion): a one-sided exponential tail starting at x0(y),
  //     height halo_ratio * peak(y), falling by 1/e every halo_decay_px ---
  double halo_ratio = 0.0;     ///< tail height as a fraction of peak(y), >= 0 (0: none)
  double halo_decay_px = 6.0;  ///< decay length, px, > 0 when used
  int halo_side = +1;          ///< +1: tail toward larger x, -1: toward smaller x

  // --- glints: short bright spots, 2-D pixel-integrated Gaussians ---
  std::int32_t glint_count = 0;     ///< spots per frame, 0..max_glints
  double glint_peak_dn = 240.0;     ///< spot heights are uniform in [0.6, 1] * glint_peak_dn, DN
  double glint_sigma_px = 1.0;      ///< spot std in x and y, px, > 0 when used (~1-3 px wide)
  double glint_near_fraction = 0.5; ///< fraction of spots within glint_near_offset_px of x0(y)
  double glint_near_offset_px = 25.0;  ///< the others are uniform over the whole frame

  // --- dropouts: rows where the laser light is absent (stripe, reflection and halo) ---
  std::array<row_span, max_dropout_spans> dropouts{};  ///< explicit gaps, clipped to the frame
  std::int32_t random_dropout_count = 0;     ///< extra gaps placed by the seed, 0..max_random_dropouts
  std::int32_t random_dropout_min_rows = 1;  ///< their shortest length, rows, >= 1
  std::int32_t random_dropout_max_rows = 4;  ///< their longest length, rows; the frame is cut
                                             ///< into random_dropout_count equal bands, one gap
                                             ///< per band, so height_px / count must be
                                             ///< >= random_dropout_max_rows + 1
};

/// The ground truth of one row of a rendered frame.
struct truth_row {
  double x_px = 0.0;      ///< centre x0(y) of the primary stripe, px (set in dropout rows too)
  bool present = false;   ///< false in a dropout row, when peak(y) is 0, or x0(y) is outside
                          ///< [0, width_px - 1]
  double peak_dn = 0.0;   ///< Gaussian height peak(y) before speckle, clipping and rounding,
                          ///< DN (0 in a dropout row)
  double sigma_px = 0.0;  ///< Gaussian standard deviation, px
};

/// The largest value a pixel of the given bit depth can hold, 2^bit_depth - 1 (0 for a depth
/// outside 1..16).
constexpr std::uint32_t full_scale_dn(int bit_depth) noexcept {
  return (bit_depth >= 1 && bit_depth <= 16) ? (1u << bit_depth) - 1u : 0u;
}

/// Whether a scenario bit depth belongs in frames of this pixel type: 1..8 for std::uint8_t,
/// 9..16 for std::uint16_t.
template <typename Pixel>
constexpr bool bit_depth_fits_pixel(int bit_depth) noexcept {
  return std::is_same<Pixel, std::uint8_t>::value ? (bit_depth >= 1 && bit_depth <= 8)
                                                   : (bit_depth >= 9 && bit_depth <= 16);
}

/// The integral of a unit-height Gaussian centred at centre_px with std sigma_px (> 0) over the
/// pixel footprint [x_px - 0.5, x_px + 0.5]. Unitless; tends to 1 for sigma_px >> 1 and sums
/// to sigma_px * sqrt(2 pi) over all pixels.
inline double pixel_gaussian(double x_px, double centre_px, double sigma_px) noexcept {
  constexpr double sqrt_half_pi = 1.2533141373155002512;  // sqrt(pi / 2) = sqrt(2 pi) / 2
  const double k = 0.70710678118654752440 / sigma_px;     // 1 / (sigma sqrt 2)
  const double lo = (x_px - 0.5 - centre_px) * k;
  const double hi = (x_px + 0.5 - centre_px) * k;
  // On the far side use erfc differences, which keep their relative precision in the tail.
  const double diff = lo > 0.0 ? std::erfc(lo) - std::erfc(hi)
                    : hi < 0.0 ? std::erfc(-hi) - std::erfc(-lo)
                               : std::erf(hi) - std::erf(lo);
  return sqrt_half_pi * sigma_px * diff;
}

/// The stripe centre x0 of a (possibly fractional) row, px.
inline double stripe_centre_px(const stripe_scenario& s, double row) noexcept {
  constexpr double two_pi = 6.283185307179586477;
  return s.centre_px + s.amplitude_px * std::sin(two_pi * row / s.period_rows + s.phase_rad) +
         s.slope_px_per_row * (row - 0.5 * s.height_px);
}

/// The Gaussian height peak(y) of a row, DN, ignoring dropouts.
inline double stripe_peak_dn(const stripe_scenario& s, double row) noexcept {
  constexpr double two_pi = 6.283185307179586477;
  if (s.intensity_modulation == 0.0) return s.peak_dn;
  return s.peak_dn * (1.0 + s.intensity_modulation * std::sin(two_pi * row / s.intensity_period_rows));
}

/// Checks a scenario's parameters. Returns status::ok, or status::invalid_argument when a size
/// is below 1, the bit depth is outside 1..16, a double is not finite, a std is not > 0, a ratio
/// or level that must be >= 0 is negative, intensity_modulation is outside [0, 1], halo_side is
/// not +-1, a count exceeds its limit, or the random dropouts do not fit (see their fields).
inline status validate(const stripe_scenario& s) noexcept {
  const double values[] = {s.centre_px, s.amplitude_px, s.period_rows, s.phase_rad,
                           s.slope_px_per_row, s.peak_dn, s.sigma_px, s.intensity_modulation,
                           s.intensity_period_rows, s.background_dn,
                           s.background_gradient_dn_per_px, s.noise_sigma_dn, s.speckle_contrast,
                           s.reflection_ratio, s.reflection_offset_px, s.reflection_sigma_px,
                           s.halo_ratio, s.halo_decay_px, s.glint_peak_dn, s.glint_sigma_px,
                           s.glint_near_fraction, s.glint_near_offset_px};
  for (double v : values)
    if (!std::isfinite(v)) return status::invalid_argument;
  if (s.width_px < 1 || s.height_px < 1) return status::invalid_argument;
  if (s.bit_depth < 1 || s.bit_depth > 16) return status::invalid_argument;
  if (!(s.period_rows > 0.0) || !(s.sigma_px > 0.0) || !(s.intensity_period_rows > 0.0))
    return status::invalid_argument;
  if (s.peak_dn < 0.0 || s.noise_sigma_dn < 0.0 || s.speckle_contrast < 0.0)
    return status::invalid_argument;
  if (s.intensity_modulation < 0.0 || s.intensity_modulation > 1.0) return status::invalid_argument;
  if (s.reflection_ratio < 0.0 || (s.reflection_ratio > 0.0 && !(s.reflection_sigma_px > 0.0)))
    return status::invalid_argument;
  if (s.halo_ratio < 0.0 || (s.halo_ratio > 0.0 && !(s.halo_decay_px > 0.0)))
    return status::invalid_argument;
  if (s.halo_side != 1 && s.halo_side != -1) return status::invalid_argument;
  if (s.glint_count < 0 || s.glint_count > max_glints) return status::invalid_argument;
  if (s.glint_count > 0 &&
      (!(s.glint_sigma_px > 0.0) || s.glint_peak_dn < 0.0 || s.glint_near_fraction < 0.0 ||
       s.glint_near_fraction > 1.0 || s.glint_near_offset_px < 0.0))
    return status::invalid_argument;
  for (const row_span& d : s.dropouts)
    if (d.row_count < 0) return status::invalid_argument;
  if (s.random_dropout_count < 0 || s.random_dropout_count > max_random_dropouts)
    return status::invalid_argument;
  if (s.random_dropout_count > 0 &&
      (s.random_dropout_min_rows < 1 || s.random_dropout_max_rows < s.random_dropout_min_rows ||
       s.height_px / s.random_dropout_count < s.random_dropout_max_rows + 1))
    return status::invalid_argument;
  return status::ok;
}

namespace detail {

// The seed of stream k of a frame: layout (dropouts, glints), speckle and additive noise are
// separate streams, so changing the noise level does not move the glints and vice versa.
inline std::uint64_t stream_seed(std::uint64_t seed, int k) noexcept {
  std::uint64_t sm = seed;
  std::uint64_t out = 0;
  for (int i = 0; i <= k; ++i) out = splitmix64_next(sm);
  return out;
}

struct glint {
  double x_px;
  double y_px;
  double peak_dn;
};

// The pixels [first, last] from lo_px below to hi_px above centre_px, clipped to [0, width - 1];
// empty when first > last.
struct pixel_window {
  std::int32_t first;
  std::int32_t last;
  constexpr bool contains(std::int32_t x) const noexcept { return x >= first && x <= last; }
};
inline pixel_window window_around(double centre_px, double lo_px, double hi_px,
                                  std::int32_t width) noexcept {
  const double a = std::floor(centre_px - lo_px);
  const double b = std::ceil(centre_px + hi_px);
  pixel_window w{0, -1};
  if (b < 0.0 || a > width - 1.0) return w;
  w.first = a < 0.0 ? 0 : static_cast<std::int32_t>(a);
  w.last = b > width - 1.0 ? width - 1 : static_cast<std::int32_t>(b);
  return w;
}

// Integral over the pixel footprint of a one-sided exponential exp(-d / decay) for d >= 0,
// where d = side * (u - start_px); unitless (about 1 next to the start when decay >> 1 px).
inline double pixel_exponential_tail(double x_px, double start_px, double decay_px,
                                     int side) noexcept {
  const double d_near = side > 0 ? x_px - 0.5 - start_px : start_px - (x_px + 0.5);
  const double d_far = d_near + 1.0;
  if (d_far <= 0.0) return 0.0;
  const double d0 = d_near > 0.0 ? d_near : 0.0;
  return decay_px * (std::exp(-d0 / decay_px) - std::exp(-d_far / decay_px));
}

inline bool row_in_spans(const row_span* spans, std::size_t count, std::int32_t y) noexcept {
  for (std::size_t i = 0; i < count; ++i)
    if (y >= spans[i].first_row && y < spans[i].first_row + spans[i].row_count) return true;
  return false;
}

}  // namespace detail

/// Renders one synthetic stripe frame into caller-owned memory and writes its ground truth.
///
/// Renders s.width_px x s.height_px pixels into the top-left corner of `out` (pixels outside
/// that region are not touched) and one truth_row per rendered row into truth[0 .. height-1]
/// (entries beyond are not touched). `seed` selects the random realisation (noise, speckle,
/// glint positions, random dropouts); the same scenario and seed give the same frame.
/// Cost: one or two normal deviates per pixel, plus erf/exp only within a few sigma of each
/// stripe and glint (a 2048 x 2048 frame takes under 0.1 s on a desktop CPU, -O2).
///
/// Returns status::ok, or status::invalid_argument, with `out` and `truth` unchanged, when:
/// validate(s) fails; s.bit_depth does not fit Pixel (bit_depth_fits_pixel) or differs from
/// out.bit_depth; out.data is null, out is smaller than s.width_px x s.height_px, or
/// out.stride_px < out.width_px; truth is null or truth_count < s.height_px.
template <typename Pixel>
status render_stripe_frame(const stripe_scenario& s, std::uint64_t seed,
                           mutable_image_view<Pixel> out, truth_row* truth,
                           std::size_t truth_count) noexcept {
  static_assert(is_pixel<Pixel>::value,
                "render_stripe_frame renders std::uint8_t or std::uint16_t frames only.");
  if (validate(s) != status::ok) return status::invalid_argument;
  if (!bit_depth_fits_pixel<Pixel>(s.bit_depth) || out.bit_depth != s.bit_depth)
    return status::invalid_argument;
  if (out.data == nullptr || out.width_px < s.width_px || out.height_px < s.height_px ||
      out.stride_px < out.width_px)
    return status::invalid_argument;
  if (truth == nullptr || truth_count < static_cast<std::size_t>(s.height_px))
    return status::invalid_argument;

  const std::int32_t width = s.width_px;
  const std::int32_t height = s.height_px;
  const double full_scale = static_cast<double>(full_scale_dn(s.bit_depth));

  rng layout(detail::stream_seed(seed, 0));
  rng speckle(detail::stream_seed(seed, 1));
  rng noise(detail::stream_seed(seed, 2));

  // Dropouts: the explicit spans, then one random gap per band of rows.
  row_span gaps[max_dropout_spans + static_cast<std::size_t>(max_random_dropouts)] = {};
  std::size_t gap_count = 0;
  for (const row_span& d : s.dropouts)
    if (d.row_count > 0) gaps[gap_count++] = d;
  for (std::int32_t k = 0; k < s.random_dropout_count; ++k) {
    const std::int32_t band_first = static_cast<std::int32_t>(
        static_cast<std::int64_t>(k) * height / s.random_dropout_count);
    const std::int32_t band_end = static_cast<std::int32_t>(
        static_cast<std::int64_t>(k + 1) * height / s.random_dropout_count);
    const std::int32_t len =
        layout.uniform_int(s.random_dropout_min_rows, s.random_dropout_max_rows);
    // Keep the band's last row lit, so that two gaps never merge into one longer gap.
    const std::int32_t slack = band_end - band_first - len - 1;
    const std::int32_t first = band_first + layout.uniform_int(0, slack);
    gaps[gap_count++] = row_span{first, len};
  }

  // Glints: the first round(count * near_fraction) near the stripe, the rest anywhere.
  detail::glint glints[max_glints] = {};
  const std::int32_t near_count =
      static_cast<std::int32_t>(std::floor(s.glint_count * s.glint_near_fraction + 0.5));
  for (std::int32_t g = 0; g < s.glint_count; ++g) {
    const double gy = layout.uniform(-0.5, height - 0.5);
    const double gx = g < near_count
                          ? stripe_centre_px(s, gy) + layout.uniform(-1.0, 1.0) * s.glint_near_offset_px
                          : layout.uniform(-0.5, width - 0.5);
    const double gp = s.glint_peak_dn * layout.uniform(0.6, 1.0);
    glints[g] = detail::glint{gx, gy, gp};
  }
  const double glint_radius_px = 5.0 * s.glint_sigma_px + 1.0;

  const double bg_centre_px = 0.5 * (width - 1);
  for (std::int32_t y = 0; y < height; ++y) {
    const double x0 = stripe_centre_px(s, y);
    const bool dropped = detail::row_in_spans(gaps, gap_count, y);
    const double peak = dropped ? 0.0 : stripe_peak_dn(s, y);
    truth[y] = truth_row{x0, !dropped && peak > 0.0 && x0 >= 0.0 && x0 <= width - 1.0, peak,
                         s.sigma_px};

    const bool lit = peak > 0.0;
    const detail::pixel_window none{0, -1};
    const double stripe_r = 6.0 * s.sigma_px + 3.0;
    const detail::pixel_window w_stripe =
        lit ? detail::window_around(x0, stripe_r, stripe_r, width) : none;
    const double x_refl = x0 + s.reflection_offset_px;
    const double refl_r = 6.0 * s.reflection_sigma_px + 3.0;
    const detail::pixel_window w_refl = lit && s.reflection_ratio > 0.0
                                            ? detail::window_around(x_refl, refl_r, refl_r, width)
                                            : none;
    const double halo_len = 21.0 * s.halo_decay_px + 2.0;  // exp(-21) ~ 1e-9 of the tail height
    const detail::pixel_window w_halo =
        lit && s.halo_ratio > 0.0
            ? detail::window_around(x0, s.halo_side > 0 ? 1.0 : halo_len,
                                    s.halo_side > 0 ? halo_len : 1.0, width)
            : none;

    // The glints that reach this row, with their row factor.
    double glint_row_dn[max_glints] = {};
    detail::pixel_window w_glint[max_glints] = {};
    std::int32_t row_glints[max_glints] = {};
    std::int32_t n_row_glints = 0;
    for (std::int32_t g = 0; g < s.glint_count; ++g) {
      if (std::fabs(y - glints[g].y_px) > glint_radius_px) continue;
      row_glints[n_row_glints] = g;
      glint_row_dn[n_row_glints] =
          glints[g].peak_dn * pixel_gaussian(y, glints[g].y_px, s.glint_sigma_px);
      w_glint[n_row_glints] =
          detail::window_around(glints[g].x_px, glint_radius_px, glint_radius_px, width);
      ++n_row_glints;
    }

    Pixel* row = out.row_ptr(y);
    for (std::int32_t x = 0; x < width; ++x) {
      double laser = 0.0;
      bool in_laser = false;
      if (w_stripe.contains(x)) {
        laser += peak * pixel_gaussian(x, x0, s.sigma_px);
        in_laser = true;
      }
      if (w_refl.contains(x)) {
        laser += s.reflection_ratio * peak * pixel_gaussian(x, x_refl, s.reflection_sigma_px);
        in_laser = true;
      }
      if (w_halo.contains(x)) {
        laser += s.halo_ratio * peak *
                 detail::pixel_exponential_tail(x, x0, s.halo_decay_px, s.halo_side);
        in_laser = true;
      }
      // One speckle deviate per pixel of the laser windows (a count fixed by the geometry, not
      // by the values, so the stream stays aligned).
      if (in_laser && s.speckle_contrast > 0.0) {
        const double factor = 1.0 + s.speckle_contrast * speckle.normal();
        laser *= factor > 0.0 ? factor : 0.0;
      }
      double v = s.background_dn + s.background_gradient_dn_per_px * (x - bg_centre_px) + laser;
      for (std::int32_t i = 0; i < n_row_glints; ++i)
        if (w_glint[i].contains(x))
          v += glint_row_dn[i] * pixel_gaussian(x, glints[row_glints[i]].x_px, s.glint_sigma_px);
      if (s.noise_sigma_dn > 0.0) v += s.noise_sigma_dn * noise.normal();
      v = std::floor(v + 0.5);
      v = v < 0.0 ? 0.0 : (v > full_scale ? full_scale : v);
      row[x] = static_cast<Pixel>(v);
    }
  }
  return status::ok;
}

/// Copies src transposed into the top-left src.height_px() x src.width_px() pixels of dst:
/// dst(x = r, y = c) = src(x = c, y = r). A frame rendered with its stripe across rows becomes
/// one whose stripe crosses every column (stripe_axis::cols); truth[i] then describes column i
/// and its x_px is a row coordinate.
///
/// Returns status::ok, or status::invalid_argument with dst unchanged when src has a null data
/// pointer while not empty, dst.data is null, dst is smaller than src.height_px() x
/// src.width_px(), dst.stride_px < dst.width_px, dst.bit_depth != src.bit_depth(), or the two
/// buffers overlap (in-place transposition is not supported).
template <typename Pixel>
status transpose(image_view<Pixel> src, mutable_image_view<Pixel> dst) noexcept {
  const std::int32_t w = src.width_px();
  const std::int32_t h = src.height_px();
  if (w < 0 || h < 0 || src.stride_px() < w) return status::invalid_argument;
  if (src.data() == nullptr && !src.empty()) return status::invalid_argument;
  if (dst.data == nullptr || dst.width_px < h || dst.height_px < w || dst.stride_px < dst.width_px)
    return status::invalid_argument;
  if (dst.bit_depth != src.bit_depth()) return status::invalid_argument;
  if (src.empty()) return status::ok;
  // Overlap test on addresses as integers (comparing unrelated pointers is unspecified).
  const std::uintptr_t s0 = reinterpret_cast<std::uintptr_t>(src.data());
  const std::uintptr_t s1 = s0 + (static_cast<std::uintptr_t>(h - 1) * src.stride_px() + w) * sizeof(Pixel);
  const std::uintptr_t d0 = reinterpret_cast<std::uintptr_t>(dst.data);
  const std::uintptr_t d1 = d0 + (static_cast<std::uintptr_t>(w - 1) * dst.stride_px + h) * sizeof(Pixel);
  if (s0 < d1 && d0 < s1) return status::invalid_argument;
  for (std::int32_t r = 0; r < h; ++r) {
    const Pixel* in = src.row_ptr(r);
    for (std::int32_t c = 0; c < w; ++c) dst.row_ptr(c)[r] = in[c];
  }
  return status::ok;
}

/// transpose() for a source held in a mutable view (src.view()).
template <typename Pixel>
status transpose(const mutable_image_view<Pixel>& src, mutable_image_view<Pixel> dst) noexcept {
  if (src.data == nullptr && src.width_px > 0 && src.height_px > 0) return status::invalid_argument;
  return transpose(src.view(), dst);
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_STRIPE_FRAME_HPP
