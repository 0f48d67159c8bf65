// ridgeline: fast localisation of laser-grid crossings (FLM, seed section 2.2): a SURF-style
// Hessian-determinant response from box filters on an integral image, the multi-constraint
// discriminant of seed eq. 1 (section 2.2.1) and the redundancy removal of seed eqs. 2 and 3
// (section 2.2.2). Integer arithmetic throughout the per-pixel path; no heap; caller storage.
//
// Why det(H) finds crossings: a bright strip has a strongly negative second derivative across it
// and about zero along it, so on a single strip one of Dxx, Dyy is ~0 and det(H) = Dxx Dyy -
// (w Dxy)^2 is small; where two bright strips cross, both are strongly negative and det(H) is
// large and positive. A dark blob also has det(H) > 0, but with both second derivatives positive:
// the discriminant asks for both negative.
//
// What runs, per band of rows (docs/grid.md, "Fast localisation (FLM)"):
//  1. The integral image of the band and a margin of rows (grid/integral_image.hpp).
//  2. Coarse samples every coarse_step px in both directions (image coordinates, so every band
//     samples the same pixels). The grey constraint first (pixel >= grey threshold: the seed
//     binarises, eq. 1's T); only then the box Hessian, cheapest term first: Dxx, Dyy <= -half
//     the curvature threshold, det(H) >= a quarter of the det threshold (a sample may lie up
//     to step / 2 off the centre). A sample that passes is a raw detection.
//  3. A raw detection that none of its 8 coarse neighbours beats (larger det, ties by raster
//     order) starts a steepest ascent of det(H) over the 8 neighbours at full resolution (at
//     most l moves) to a local maximum. At the maximum the whole discriminant is evaluated at
//     full thresholds, plus the edge-gradient constraint of eq. 1 in both directions (box
//     gradients Gx, Gy small against the curvatures: the maximum sits at the centre of a
//     symmetric cross, not on the flank of a bright edge or at a T) and an arm test (an
//     addition to the seed: a ring of radius 2 l around the point must cross exactly four bright
//     arms, which single strips, blobs, edges and T-junctions do not). A maximum on the edge of
//     the searched area (flm_geometry::border_px from the frame's edge) is dropped.
//  4. Redundancy removal (eqs. 2 and 3, merge_maxima): maxima closer than the strip width w
//     merge into the strongest one (the largest det(H); ties by (v, u)). Its merged_count is the
//     number of ascents that ended at any maximum within w of it, the seed's n_r counted over
//     ascent starts (step 3 has already folded the other raw detections into these). The seed
//     averages the n_r redundant points; here the merged point is the strongest maximum itself,
//     a better start for RCM than a mean of coarse samples (docs/grid.md).
//
// Bands: every decision depends only on pixels within flm_margin_rows() of the rows it is made
// for, so find_crossings_band over any partition of the frame's rows gives exactly the same
// candidates, in the same order (sorted by (v, u)), as one band over the whole frame.
#ifndef RIDGELINE_GRID_FLM_HPP
#define RIDGELINE_GRID_FLM_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/integral_image.hpp"
#include "ridgeline/grid/types.hpp"

namespace ridgeline {
namespace grid {

/// The narrowest and widest strip (FWHM, px) FLM accepts.
constexpr std::int32_t flm_min_strip_width_px = 2;
constexpr std::int32_t flm_max_strip_width_px = 31;

/// FLM's parameters. The thresholds are relative to the frame's measured levels (flm_levels),
/// so that the defaults work on dim and bright frames alike.
struct flm_config {
  /// w: the strips' full width at half maximum in the image, px (2..31). Sets the box lobe
  /// l = w rounded up to odd (at least 3), the merge radius w (eqs. 2 and 3) and the ring.
  std::int32_t strip_width_px = 5;
  /// Step of the coarse samples, px; 0: automatic, (l - 1) / 2 (1 for w <= 3, 2 for w = 4, 5, 3 for
  /// w = 6, 7). At most l.
  std::int32_t coarse_step_px = 0;
  /// Grey constraint: pixel >= background + max(noise_factor x noise, grey_permille x contrast / 1000).
  std::int32_t grey_permille = 300;
  std::int32_t noise_factor = 4;
  /// Both Dxx and Dyy <= -(curvature_permille / 1000) x contrast x lobe area. A strip alone
  /// gives about 1.6 contrast x area across it and 0 along it.
  std::int32_t curvature_permille = 250;
  /// det(H) >= (det_permille / 1000 x contrast x lobe area)^2; a crossing gives about (2 x ...)^2.
  std::int32_t det_permille = 350;
  /// Edge-gradient constraint at the maximum, both directions: |Gx| / l^2 <= (gradient_permille
  /// / 1000) x |Dxx| / area, the same for y (mean differences of l x l boxes either side).
  std::int32_t gradient_permille = 500;
  /// Arm test: the ring of radius 2 l around a maximum must cross at least min_arms and at most
  /// five bright arms. 3 (default) keeps crossings whose fourth arm is cut by an occlusion or
  /// silhouette edge next to it, at the price of T-junctions of strips on two surfaces; 4 asks
  /// for all four; 0 skips the test.
  std::int32_t min_arms = 3;
  /// The frame is usable when its strip contrast is at least min_contrast_noise x noise.
  std::int32_t min_contrast_noise = 6;
  /// measure_levels samples every level_row_step-th row (and every second pixel of it).
  std::int32_t level_row_step = 8;
};

/// Checks a configuration: invalid_argument for any field out of its documented range.
constexpr status validate(const flm_config& c) noexcept {
  if (c.strip_width_px < flm_min_strip_width_px || c.strip_width_px > flm_max_strip_width_px)
    return status::invalid_argument;
  const std::int32_t l = (c.strip_width_px | 1) < 3 ? 3 : (c.strip_width_px | 1);
  if (c.coarse_step_px < 0 || c.coarse_step_px > l) return status::invalid_argument;
  if (c.grey_permille < 0 || c.grey_permille > 1000 || c.noise_factor < 0 || c.noise_factor > 64)
    return status::invalid_argument;
  if (c.curvature_permille < 0 || c.curvature_permille > 4000) return status::invalid_argument;
  if (c.det_permille < 1 || c.det_permille > 4000) return status::invalid_argument;
  if (c.gradient_permille < 0 || c.gradient_permille > 100000) return status::invalid_argument;
  if (c.min_arms != 0 && c.min_arms != 3 && c.min_arms != 4) return status::invalid_argument;
  if (c.min_contrast_noise < 0 || c.min_contrast_noise > 1000) return status::invalid_argument;
  if (c.level_row_step < 1 || c.level_row_step > 1024) return status::invalid_argument;
  return status::ok;
}

/// The frame's grey levels the thresholds follow (measure_levels, or set by the caller: e.g.
/// a device streaming rows uses the previous frame's).
struct flm_levels {
  std::int32_t background_dn = 0;  ///< median of the sampled pixels
  std::int32_t noise_dn = 1;       ///< noise standard deviation, >= 1
  std::int32_t contrast_dn = 0;    ///< mean of the pixels above background + 6 noise, less background
  bool usable = false;             ///< contrast >= min_contrast_noise x noise and enough strip pixels
};

/// The derived sizes of a configuration (all px).
struct flm_geometry {
  std::int32_t lobe = 3;         ///< l: lobe width across a strip (odd)
  std::int32_t lobe_half = 1;    ///< r = (l - 1) / 2
  std::int32_t lobe_length = 5;  ///< L = 2 l - 1: lobe length along a strip (SURF's 5 for l = 3)
  std::int32_t area = 15;        ///< l x L, pixels of one lobe of Dxx or Dyy
  std::int32_t step = 1;         ///< coarse step
  std::int32_t climb_steps = 3;  ///< C: at most this many moves of the ascent (= l)
  std::int32_t merge_px = 5;     ///< w: maxima closer than this merge (eqs. 2 and 3)
  std::int32_t ring_px = 6;      ///< radius of the arm test's ring (2 l)
  std::int32_t ring_box = 1;     ///< half size of the box averaged at each ring sample
  std::int32_t border_px = 4;    ///< no maximum closer than this to the frame's edge
  std::int32_t margin_rows = 0;  ///< rows a band reads beyond its own on either side
  std::int32_t dxy_weight_q10 = 934;  ///< SURF's relative weight of Dxy for these lobes, 1/1024
};

namespace detail {
constexpr std::uint32_t flm_isqrt64(std::uint64_t v) noexcept {
  std::uint64_t r = 0, bit = std::uint64_t{1} << 62;
  while (bit > v) bit >>= 2;
  while (bit != 0) {
    if (v >= r + bit) { v -= r + bit; r = (r >> 1) + bit; }
    else r >>= 1;
    bit >>= 2;
  }
  return static_cast<std::uint32_t>(r);
}
}  // namespace detail

/// The sizes FLM derives from a configuration. Precondition: validate(c) == ok.
constexpr flm_geometry flm_geometry_of(const flm_config& c) noexcept {
  flm_geometry g;
  g.lobe = (c.strip_width_px | 1) < 3 ? 3 : (c.strip_width_px | 1);
  g.lobe_half = (g.lobe - 1) / 2;
  g.lobe_length = 2 * g.lobe - 1;
  g.area = g.lobe * g.lobe_length;
  g.step = c.coarse_step_px > 0 ? c.coarse_step_px : g.lobe / 2;
  g.climb_steps = g.lobe;
  g.merge_px = c.strip_width_px;
  g.ring_px = 2 * g.lobe;
  g.ring_box = g.lobe / 4 > 1 ? g.lobe / 4 : 1;
  const std::int32_t h = 3 * g.lobe_half + 1;  // the box Hessian's half extent
  const std::int32_t ring_reach = g.ring_px + g.ring_box + 1;
  g.border_px = h > ring_reach ? h : ring_reach;
  // Starts within merge + climb rows of a band's rows; the ascent reaches climb + 1 further;
  // then the boxes' and the ring's reach (see find_crossings_band).
  g.margin_rows = g.merge_px + 2 * g.climb_steps + 2 + g.border_px;
  // SURF's 0.9 generalised: |L_xy|/|L_yy| (0.5774 for SURF's Gaussians) x |D_yy|_F / |D_xy|_F,
  // with |D_yy|_F = sqrt(6 l L), |D_xy|_F = 2 l (gives 934/1024 = 0.912 for l = 3, as SURF).
  const std::uint64_t f = detail::flm_isqrt64(static_cast<std::uint64_t>(6 * g.lobe * g.lobe_length) << 20);
  g.dxy_weight_q10 = static_cast<std::int32_t>((591 * f) / (static_cast<std::uint64_t>(2 * g.lobe) * 1024));
  return g;
}

/// Rows a band [y_begin, y_end) reads on either side: find_crossings_band needs image rows
/// [max(0, y_begin - m), min(height, y_end + m)). Precondition: validate(c) == ok.
constexpr std::int32_t flm_margin_rows(const flm_config& c) noexcept { return flm_geometry_of(c).margin_rows; }

/// A local maximum of det(H) while a band is processed (workspace storage).
struct flm_peak {
  std::int64_t det = 0;
  std::int32_t u_px = 0;
  std::int32_t v_px = 0;
  std::int32_t start_row = 0;  ///< row of the first raw detection that climbed here
  std::uint32_t count = 0;     ///< raw detections that climbed here
  std::uint32_t merged = 0;    ///< raw detections of all maxima within w (set when kept)
  bool kept = false;
};

/// Caller storage for one band: `words` uint32 (flm_workspace_words: the band's integral image
/// and three rows of coarse responses) and the local maxima of a band with its margins.
struct flm_workspace {
  std::uint32_t* words = nullptr;
  std::size_t word_count = 0;
  flm_peak* peaks = nullptr;
  std::int32_t peak_capacity = 0;
};

/// Words of the three rows of coarse responses (int64, plus one word to align them).
constexpr std::size_t flm_coarse_words(std::int32_t width_px, const flm_config& c) noexcept {
  return width_px < 0 ? 0 : 6 * (static_cast<std::size_t>(width_px / flm_geometry_of(c).step) + 2) + 1;
}

/// Workspace words a band of band_rows rows of width_px needs: the integral image of the band
/// with its margins (integral_words(width_px, band_rows + 2 flm_margin_rows(c))) and the coarse
/// rows. 2048 px wide, default config (w = 5, margin 29): (band_rows + 59) x 2049 + 6157 words.
/// Precondition: validate(c) == ok.
constexpr std::size_t flm_workspace_words(std::int32_t width_px, std::int32_t band_rows, const flm_config& c) noexcept {
  return integral_words(width_px, band_rows + 2 * flm_margin_rows(c)) + flm_coarse_words(width_px, c);
}

/// What one call (or a sequence of band calls sharing it) found and why it dropped the rest.
/// Counts are of the rows each band owns, so they do not depend on the band partition, except
/// hessian_evaluations (the work done, margins included).
struct flm_report {
  flm_levels levels;
  std::int32_t grey_threshold_dn = 0;
  std::int64_t curvature_threshold = 0;  ///< in lobe sums (dn x px)
  std::int64_t det_threshold = 0;        ///< in lobe sums squared
  std::int64_t coarse_samples = 0;       ///< samples tested against the grey constraint
  std::int64_t hessian_evaluations = 0;  ///< box Hessians computed (coarse and ascent)
  std::int32_t raw_detections = 0;       ///< samples that passed grey + Hessian constraints
  std::int32_t maxima = 0;               ///< distinct local maxima reached
  std::int32_t rejected_discriminant = 0;  ///< maxima failing grey or Hessian constraints, or on the border
  std::int32_t rejected_gradient = 0;    ///< maxima failing the edge-gradient constraint
  std::int32_t rejected_arms = 0;        ///< maxima failing the arm test
  std::int32_t merged_away = 0;          ///< maxima merged into a stronger one within w
  std::int32_t candidates = 0;           ///< candidates written to the caller's array
  std::int32_t candidate_overflow = 0;   ///< candidates found but not written: array full
  std::int32_t peak_overflow = 0;        ///< maxima lost: workspace peak capacity too small
};

/// Measures the levels of a frame: background (median), noise (from the median absolute
/// difference of horizontal neighbours) and strip contrast, on every level_row_step-th row.
/// Precondition: validate(c) == ok. An empty image gives usable = false.
template <typename Pixel>
flm_levels measure_levels(const image_view<Pixel>& img, const flm_config& c) noexcept {
  constexpr std::int32_t bins = 1024;
  std::uint32_t hist[bins] = {};
  std::uint32_t dhist[bins] = {};
  const int shift = img.bit_depth() > 10 ? img.bit_depth() - 10 : 0;
  const std::uint32_t mask = (img.bit_depth() >= 32) ? 0xffffffffu : ((1u << img.bit_depth()) - 1u);
  std::uint64_t n = 0;
  for (std::int32_t y = 0; y < img.height_px(); y += c.level_row_step) {
    const Pixel* p = img.row_ptr(y);
    for (std::int32_t x = 0; x + 1 < img.width_px(); x += 2) {
      const std::uint32_t a = p[x] & mask, b = p[x + 1] & mask;
      ++hist[a >> shift];
      const std::uint32_t d = (a > b ? a - b : b - a) >> shift;
      ++dhist[d < bins ? d : bins - 1];
      ++n;
    }
  }
  flm_levels lv;
  if (n == 0) return lv;
  auto median_bin = [&](const std::uint32_t* h) {
    std::uint64_t acc = 0;
    for (std::int32_t b = 0; b < bins; ++b) {
      acc += h[b];
      if (2 * acc >= n) return b;
    }
    return bins - 1;
  };
  const std::int32_t unit = std::int32_t{1} << shift;
  lv.background_dn = median_bin(hist) * unit + unit / 2;
  // Gaussian noise sigma: the median |difference| of two samples is 0.954 sigma.
  const std::int32_t md = median_bin(dhist) * unit + (shift > 0 ? unit / 2 : 0);
  lv.noise_dn = (md * 1000 + 953) / 954;
  if (lv.noise_dn < 1) lv.noise_dn = 1;
  const std::int64_t floor_dn = lv.background_dn + 6 * static_cast<std::int64_t>(lv.noise_dn);
  std::uint64_t cnt = 0, sum = 0;
  for (std::int32_t b = 0; b < bins; ++b) {
    const std::int64_t v = static_cast<std::int64_t>(b) * unit + unit / 2;
    if (v > floor_dn) { cnt += hist[b]; sum += static_cast<std::uint64_t>(v) * hist[b]; }
  }
  if (cnt == 0) return lv;
  lv.contrast_dn = static_cast<std::int32_t>(sum / cnt) - lv.background_dn;
  lv.usable = cnt * 1000 >= n && static_cast<std::int64_t>(lv.contrast_dn) >=
                                     static_cast<std::int64_t>(c.min_contrast_noise) * lv.noise_dn;
  return lv;
}

namespace detail {

// cos and sin of k 2 pi / 32, k = 0..31, in 1/16384 (the arm test's ring directions).
constexpr std::int32_t flm_ring_n = 32;
constexpr std::int16_t flm_cos_q14[flm_ring_n] = {
    16384, 16069, 15137, 13623, 11585, 9102, 6270, 3196, 0, -3196, -6270, -9102, -11585, -13623, -15137, -16069,
    -16384, -16069, -15137, -13623, -11585, -9102, -6270, -3196, 0, 3196, 6270, 9102, 11585, 13623, 15137, 16069};

struct flm_hessian {
  std::int32_t dxx = 0, dyy = 0, dxy = 0;
  std::int64_t det = 0;
};

// Dxx = left + right - 2 centre = outer - 3 centre (outer: 3 l columns, L rows) at column x,
// from the table rows a (image row y - q) and b (y + q + 1). Box sums wrap modulo 2^32; the
// result is exact in int32 because |Dxx| <= 3 l L 65535 < 2^31 for l <= 31.
inline std::int32_t flm_dxx(const std::uint32_t* a, const std::uint32_t* b, std::int32_t x, std::int32_t r,
                            std::int32_t l) noexcept {
  const std::int32_t x0 = x - r - l, x1 = x - r, x2 = x + r + 1, x3 = x + r + l + 1;
  const std::uint32_t outer = b[x3] - b[x0] - a[x3] + a[x0];
  const std::uint32_t centre = b[x2] - b[x1] - a[x2] + a[x1];
  return static_cast<std::int32_t>(outer - 3u * centre);
}

// Dyy at column x: rows y - r - l, y - r, y + r + 1, y + r + l + 1 (table rows t0..t3), columns
// x - q .. x + q.
inline std::int32_t flm_dyy(const std::uint32_t* t0, const std::uint32_t* t1, const std::uint32_t* t2,
                            const std::uint32_t* t3, std::int32_t x, std::int32_t q) noexcept {
  const std::int32_t xa = x - q, xb = x + q + 1;
  const std::uint32_t outer = t3[xb] - t3[xa] - t0[xb] + t0[xa];
  const std::uint32_t centre = t2[xb] - t2[xa] - t1[xb] + t1[xa];
  return static_cast<std::int32_t>(outer - 3u * centre);
}

// The box Hessian at (x, y) (SURF's approximation, lobes of l x L; seed eq. 1's det(H)), for
// (x, y) at least 3 r + 1 px inside the table. Dxy: four l x l quadrants one pixel off the axes.
// Ranges: Dxx, Dyy, Dxy exact in int32 (above); det < 2^62 in int64.
inline flm_hessian flm_hessian_at(const integral_view& iv, const flm_geometry& g, std::int32_t x, std::int32_t y) noexcept {
  const std::int32_t r = g.lobe_half, l = g.lobe, q = g.lobe - 1;
  flm_hessian h;
  h.dxx = flm_dxx(iv.table_row(y - q), iv.table_row(y + q + 1), x, r, l);
  h.dyy = flm_dyy(iv.table_row(y - r - l), iv.table_row(y - r), iv.table_row(y + r + 1), iv.table_row(y + r + l + 1), x, q);
  const std::uint32_t* m = iv.table_row(y - l);
  const std::uint32_t* c0 = iv.table_row(y);
  const std::uint32_t* c1 = iv.table_row(y + 1);
  const std::uint32_t* p = iv.table_row(y + l + 1);
  // pp = box(x+1.., y+1..), mm = box(x-l.., y-l..), pm = box(x+1.., y-l..), mp = box(x-l.., y+1..)
  const std::int32_t xm = x - l, xc = x, xc1 = x + 1, xp = x + l + 1;
  const std::uint32_t pp = p[xp] - p[xc1] - c1[xp] + c1[xc1];
  const std::uint32_t mm = c0[xc] - c0[xm] - m[xc] + m[xm];
  const std::uint32_t pm = c0[xp] - c0[xc1] - m[xp] + m[xc1];
  const std::uint32_t mp = p[xc] - p[xm] - c1[xc] + c1[xm];
  h.dxy = static_cast<std::int32_t>(pp + mm - pm - mp);
  const std::int64_t wxy = (static_cast<std::int64_t>(g.dxy_weight_q10) * h.dxy) / 1024;
  h.det = static_cast<std::int64_t>(h.dxx) * h.dyy - wxy * wxy;
  return h;
}

inline std::int64_t flm_abs64(std::int64_t v) noexcept { return v < 0 ? -v : v; }

}  // namespace detail

/// Redundancy removal by the distribution model (seed eqs. 2 and 3, section 2.2.2): of the
/// valid maxima (det >= 0) with v in [y_begin, y_end), keeps each one that no valid maximum closer
/// than merge_px (Euclidean) beats: a larger det, or an equal det and an earlier (v, u). A kept
/// maximum's `merged` is the sum of `count` over the valid maxima closer than merge_px, itself
/// included (the seed's n_r; at most 65535). Sets `kept` on every entry; returns how many valid
/// maxima in the rows were not kept. `peaks` must be sorted by start_row, and every maximum's
/// start_row within (row_span - merge_px) / 2 rows of its v_px (find_crossings_band: the ascent's
/// length), so that only entries within row_span start rows need comparing.
inline std::int32_t merge_maxima(flm_peak* peaks, std::int32_t count, std::int32_t merge_px, std::int32_t row_span,
                                 std::int32_t y_begin, std::int32_t y_end) noexcept {
  const std::int64_t w2 = static_cast<std::int64_t>(merge_px) * merge_px;
  std::int32_t away = 0;
  for (std::int32_t i = 0; i < count; ++i) {
    flm_peak& pk = peaks[i];
    pk.kept = false;
    if (pk.det < 0 || pk.v_px < y_begin || pk.v_px >= y_end) continue;
    bool dominated = false;
    std::uint64_t merged = 0;
    std::int32_t j = i;
    while (j > 0 && peaks[j - 1].start_row >= pk.start_row - row_span) --j;
    for (; j < count && peaks[j].start_row <= pk.start_row + row_span; ++j) {
      const flm_peak& o = peaks[j];
      if (o.det < 0) continue;
      const std::int64_t du = o.u_px - pk.u_px, dv = o.v_px - pk.v_px;
      if (du * du + dv * dv >= w2) continue;
      merged += o.count;
      if (j == i) continue;
      if (o.det > pk.det || (o.det == pk.det && (o.v_px < pk.v_px || (o.v_px == pk.v_px && o.u_px < pk.u_px))))
        dominated = true;
    }
    if (dominated) { ++away; continue; }
    pk.kept = true;
    pk.merged = static_cast<std::uint32_t>(merged > 65535 ? 65535 : merged);
  }
  return away;
}

/// Finds the crossings whose maxima lie in image rows [y_begin, y_end), appending them, sorted by
/// (v, u), to out[report.candidates ...] up to `capacity` entries in all (the rest are counted in
/// report.candidate_overflow). A candidate's response is det(H) / A^2 at its maximum (A = l L:
/// the product of the two lobe-mean second differences, DN^2, at most 2^31 - 1); its
/// merged_count is merge_maxima's n_r. `rows` holds image rows [rows_first, rows_first + rows.height_px())
/// of a frame frame_height_px tall; it must cover [max(0, y_begin - m), min(frame_height_px,
/// y_end + m)) with m = flm_margin_rows(c). A band reads nothing else, so a device can call this
/// as bands of rows arrive. Calling it over any partition of [0, frame_height_px) with one report
/// (zeroed first) and the same levels gives what one call over the whole frame gives.
///
/// Returns ok; buffer_full when candidates or maxima were dropped for capacity (counted in the
/// report; the candidates written are valid); invalid_argument (nothing changed) for an invalid
/// config, a null or too small workspace or output, rows not covering the band and its margins,
/// or 0 > y_begin, y_end > frame_height_px, y_begin > y_end. Levels with usable = false give ok
/// and no candidates.
template <typename Pixel>
status find_crossings_band(const image_view<Pixel>& rows, std::int32_t rows_first, std::int32_t frame_height_px,
                           std::int32_t y_begin, std::int32_t y_end, const flm_config& c,
                           const flm_levels& levels, const flm_workspace& ws, crossing_candidate* out,
                           std::int32_t capacity, flm_report& report) noexcept {
  if (validate(c) != status::ok) return status::invalid_argument;
  if (capacity < 0 || (out == nullptr && capacity > 0)) return status::invalid_argument;
  if (y_begin < 0 || y_end > frame_height_px || y_begin > y_end) return status::invalid_argument;
  const flm_geometry g = flm_geometry_of(c);
  const std::int32_t W = rows.width_px(), H = frame_height_px;
  const std::int32_t ya = y_begin - g.margin_rows > 0 ? y_begin - g.margin_rows : 0;
  const std::int32_t yb = y_end + g.margin_rows < H ? y_end + g.margin_rows : H;
  if (rows_first > ya || rows_first + rows.height_px() < yb) return status::invalid_argument;
  const std::size_t coarse_words = flm_coarse_words(W, c);
  if (ws.words == nullptr || ws.word_count < integral_words(W, yb - ya) + coarse_words) return status::invalid_argument;
  if (ws.peaks == nullptr || ws.peak_capacity < 1) return status::invalid_argument;

  // Thresholds from the levels (the same for every band).
  const std::int64_t ca = static_cast<std::int64_t>(levels.contrast_dn) * g.area;
  std::int64_t grey = static_cast<std::int64_t>(c.noise_factor) * levels.noise_dn;
  const std::int64_t grey_c = static_cast<std::int64_t>(c.grey_permille) * levels.contrast_dn / 1000;
  if (grey_c > grey) grey = grey_c;
  grey += levels.background_dn;
  const std::int32_t grey_dn = static_cast<std::int32_t>(grey > 0x7fffffff ? 0x7fffffff : grey);
  const std::int64_t curv = static_cast<std::int64_t>(c.curvature_permille) * ca / 1000;
  const std::int64_t detr = static_cast<std::int64_t>(c.det_permille) * ca / 1000;
  const std::int64_t det_thr = detr * detr > 0 ? detr * detr : 1;
  // The coarse samples may lie up to step / 2 off a crossing's centre in each direction: they
  // pass at half the curvature and half the det root; the maximum they climb to must pass all.
  const std::int64_t coarse_curv = curv / 2;
  const std::int64_t coarse_det = det_thr / 4 > 0 ? det_thr / 4 : 1;
  report.levels = levels;
  report.grey_threshold_dn = grey_dn;
  report.curvature_threshold = curv;
  report.det_threshold = det_thr;
  if (!levels.usable || y_begin == y_end || W <= 2 * g.border_px || H <= 2 * g.border_px) return status::ok;

  const image_view<Pixel> band(rows.row_ptr(ya - rows_first), W, yb - ya, rows.stride_px(), rows.bit_depth());
  // The coarse rows first (8-byte aligned), the integral image after them.
  std::uint32_t* cw = ws.words + ((reinterpret_cast<std::uintptr_t>(ws.words) % 8) != 0 ? 1 : 0);
  std::int64_t* coarse = reinterpret_cast<std::int64_t*>(static_cast<void*>(cw));
  const integral_view iv = build_integral(band, ya, ws.words + coarse_words);
  const std::int32_t bx0 = g.border_px, bx1 = W - g.border_px;  // evaluable: [b, W - b) x [b, H - b)
  const std::int32_t by0 = g.border_px, by1 = H - g.border_px;
  auto evaluable = [&](std::int32_t x, std::int32_t y) { return x >= bx0 && x < bx1 && y >= by0 && y < by1; };
  auto pixel = [&](std::int32_t x, std::int32_t y) -> std::int32_t { return rows.row_ptr(y - rows_first)[x]; };
  std::int64_t evals = 0;
  auto hessian = [&](std::int32_t x, std::int32_t y) {
    ++evals;
    return detail::flm_hessian_at(iv, g, x, y);
  };
  auto passes = [&](const detail::flm_hessian& h) {
    return h.dxx <= -curv && h.dyy <= -curv && h.det >= det_thr;
  };

  // 2. Coarse samples in rows [y_begin - w - C, y_end + w + C) and one coarse row beyond on
  // either side (the neighbours of the first and last). Cheapest test first: grey, then Dxx,
  // then Dyy, then Dxy and det. A raw detection keeps its det in a ring of three coarse rows.
  // 3. A raw detection that no coarse neighbour beats (larger det, or equal and earlier in
  // raster order) climbs at full resolution to a local maximum of det(H).
  const std::int32_t reach = g.merge_px + g.climb_steps;
  const std::int32_t st = g.step;
  auto ceil_step = [st](std::int32_t v) { return v >= 0 ? ((v + st - 1) / st) * st : -((-v) / st) * st; };
  const std::int32_t s0 = ceil_step(y_begin - reach);  // first start row (if evaluable)
  const std::int32_t s1 = y_end + reach;                // starts below s1
  const std::int32_t sx0 = ceil_step(bx0);
  const std::int32_t ncol = sx0 < bx1 ? (bx1 - 1 - sx0) / st + 1 : 0;
  const std::int32_t ring_stride = W / st + 2;
  std::int64_t* ring_row[3] = {coarse, coarse + ring_stride, coarse + 2 * ring_stride};
  auto coarse_row = [&](std::int32_t y, std::int64_t* dst) {
    const bool own = y >= y_begin && y < y_end;
    if (y < by0 || y >= by1) {
      for (std::int32_t j = 0; j < ncol; ++j) dst[j] = -1;
      return;
    }
    const Pixel* p = rows.row_ptr(y - rows_first);
    const std::int32_t r = g.lobe_half, l = g.lobe, q = g.lobe - 1;
    const std::uint32_t* xa = iv.table_row(y - q);
    const std::uint32_t* xb = iv.table_row(y + q + 1);
    const std::uint32_t* y0r = iv.table_row(y - r - l);
    const std::uint32_t* y1r = iv.table_row(y - r);
    const std::uint32_t* y2r = iv.table_row(y + r + 1);
    const std::uint32_t* y3r = iv.table_row(y + r + l + 1);
    if (own) report.coarse_samples += ncol;
    for (std::int32_t j = 0, x = sx0; j < ncol; ++j, x += st) {
      dst[j] = -1;
      if (static_cast<std::int32_t>(p[x]) < grey_dn) continue;
      ++evals;
      if (detail::flm_dxx(xa, xb, x, r, l) > -coarse_curv) continue;
      if (detail::flm_dyy(y0r, y1r, y2r, y3r, x, q) > -coarse_curv) continue;
      const detail::flm_hessian h = detail::flm_hessian_at(iv, g, x, y);
      if (h.det < coarse_det) continue;
      dst[j] = h.det;
      if (own) ++report.raw_detections;
    }
  };
  std::int32_t npeaks = 0;
  static constexpr std::int32_t dxs[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
  static constexpr std::int32_t dys[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  auto climb_from = [&](std::int32_t x, std::int32_t y, std::int64_t det0) {
    std::int32_t cx = x, cy = y;
    std::int64_t best = det0;
    for (std::int32_t k = 0; k < g.climb_steps; ++k) {
      std::int32_t nx = cx, ny = cy;
      for (int d = 0; d < 8; ++d) {
        const std::int32_t tx = cx + dxs[d], ty = cy + dys[d];
        if (!evaluable(tx, ty)) continue;
        const std::int64_t v = hessian(tx, ty).det;
        if (v > best) { best = v; nx = tx; ny = ty; }
      }
      if (nx == cx && ny == cy) break;
      cx = nx;
      cy = ny;
    }
    // The same maximum reached from an earlier start: that start lies within 2 C rows.
    for (std::int32_t i = npeaks - 1; i >= 0 && ws.peaks[i].start_row >= y - 2 * g.climb_steps; --i) {
      if (ws.peaks[i].u_px == cx && ws.peaks[i].v_px == cy) { ++ws.peaks[i].count; return; }
    }
    if (npeaks == ws.peak_capacity) {
      if (cy >= y_begin && cy < y_end) ++report.peak_overflow;
      return;
    }
    flm_peak& pk = ws.peaks[npeaks++];
    pk = flm_peak{};
    pk.det = best;
    pk.u_px = cx;
    pk.v_px = cy;
    pk.start_row = y;
    pk.count = 1;
  };
  // ring_row[0] = row y - st, [1] = y, [2] = y + st.
  coarse_row(s0 - st, ring_row[1]);
  coarse_row(s0, ring_row[2]);
  for (std::int32_t y = s0; y < s1; y += st) {
    std::int64_t* t = ring_row[0];
    ring_row[0] = ring_row[1];
    ring_row[1] = ring_row[2];
    ring_row[2] = t;
    coarse_row(y + st, ring_row[2]);
    if (y < by0 || y >= by1) continue;
    const std::int64_t* up = ring_row[0];
    const std::int64_t* mid = ring_row[1];
    const std::int64_t* dn = ring_row[2];
    for (std::int32_t j = 0; j < ncol; ++j) {
      const std::int64_t d = mid[j];
      if (d < 0) continue;
      // Beaten by an earlier neighbour (>=) or a later one (>)?
      bool beaten = up[j] >= d || (j > 0 && (up[j - 1] >= d || mid[j - 1] >= d || dn[j - 1] > d)) ||
                    dn[j] > d || (j + 1 < ncol && (up[j + 1] >= d || mid[j + 1] > d || dn[j + 1] > d));
      if (beaten) continue;
      climb_from(sx0 + j * st, y, d);
    }
  }

  // The discriminant at each maximum (eq. 1), with the gradient constraint and the arm test.
  const std::int32_t l = g.lobe, r = g.lobe_half;
  const std::int64_t l2 = static_cast<std::int64_t>(l) * l;
  const std::int32_t rb = g.ring_box;
  std::int32_t ring_dx[detail::flm_ring_n] = {}, ring_dy[detail::flm_ring_n] = {};
  for (std::int32_t k = 0; k < detail::flm_ring_n; ++k) {
    const std::int32_t cs = detail::flm_cos_q14[k], sn = detail::flm_cos_q14[(k + 24) % detail::flm_ring_n];
    ring_dx[k] = (cs * g.ring_px + (cs >= 0 ? 8192 : -8192)) / 16384;
    ring_dy[k] = (sn * g.ring_px + (sn >= 0 ? 8192 : -8192)) / 16384;
  }
  const std::int64_t arm_contrast = static_cast<std::int64_t>(c.grey_permille) * levels.contrast_dn / 1000;
  std::int32_t valid = 0;
  for (std::int32_t i = 0; i < npeaks; ++i) {
    flm_peak& pk = ws.peaks[i];
    const bool own = pk.v_px >= y_begin && pk.v_px < y_end;
    const std::int32_t x = pk.u_px, y = pk.v_px;
    if (own) ++report.maxima;
    const detail::flm_hessian h = hessian(x, y);
    // A maximum on the edge of the searched area may be the clipped flank of a crossing outside.
    const bool on_edge = x == bx0 || x == bx1 - 1 || y == by0 || y == by1 - 1;
    if (on_edge || pixel(x, y) < grey_dn || !passes(h)) {
      if (own) ++report.rejected_discriminant;
      pk.det = -1;
      continue;
    }
    const std::int64_t gx = static_cast<std::int32_t>(iv.box(x + 1, y - r, x + l + 1, y + r + 1) -
                                                      iv.box(x - l, y - r, x, y + r + 1));
    const std::int64_t gy = static_cast<std::int32_t>(iv.box(x - r, y + 1, x + r + 1, y + l + 1) -
                                                      iv.box(x - r, y - l, x + r + 1, y));
    const std::int64_t gl = static_cast<std::int64_t>(c.gradient_permille);
    if (detail::flm_abs64(gx) * g.area * 1000 > gl * detail::flm_abs64(h.dxx) * l2 ||
        detail::flm_abs64(gy) * g.area * 1000 > gl * detail::flm_abs64(h.dyy) * l2) {
      if (own) ++report.rejected_gradient;
      pk.det = -1;
      continue;
    }
    if (c.min_arms > 0) {
      // Ring samples: box means of (2 rb + 1)^2 pixels; bright when above the ring's mid level.
      const std::int64_t nb = static_cast<std::int64_t>(2 * rb + 1) * (2 * rb + 1);
      std::int64_t v[detail::flm_ring_n];
      std::int64_t lo = 0, hi = 0;
      for (std::int32_t k = 0; k < detail::flm_ring_n; ++k) {
        const std::int32_t sx = x + ring_dx[k], sy = y + ring_dy[k];
        v[k] = iv.box(sx - rb, sy - rb, sx + rb + 1, sy + rb + 1);
        if (k == 0 || v[k] < lo) lo = v[k];
        if (k == 0 || v[k] > hi) hi = v[k];
      }
      std::int32_t runs = 0;
      if ((hi - lo) >= arm_contrast * nb) {
        const std::int64_t mid = lo + (hi - lo) / 2;
        for (std::int32_t k = 0; k < detail::flm_ring_n; ++k) {
          const bool b = v[k] > mid, prev = v[(k + detail::flm_ring_n - 1) % detail::flm_ring_n] > mid;
          if (b && !prev) ++runs;
        }
      }
      if (runs < c.min_arms || runs > 5) {
        if (own) ++report.rejected_arms;
        pk.det = -1;
        continue;
      }
    }
    ++valid;
  }

  // 4. Redundancy removal (eqs. 2 and 3).
  report.merged_away += merge_maxima(ws.peaks, npeaks, g.merge_px, g.merge_px + 2 * g.climb_steps, y_begin, y_end);
  // Compact the kept maxima, sort them by (v, u) (insertion: they arrive nearly sorted), append.
  std::int32_t nk = 0;
  for (std::int32_t i = 0; i < npeaks; ++i)
    if (ws.peaks[i].kept) ws.peaks[nk++] = ws.peaks[i];
  for (std::int32_t i = 1; i < nk; ++i) {
    const flm_peak t = ws.peaks[i];
    std::int32_t j = i;
    while (j > 0 && (ws.peaks[j - 1].v_px > t.v_px || (ws.peaks[j - 1].v_px == t.v_px && ws.peaks[j - 1].u_px > t.u_px))) {
      ws.peaks[j] = ws.peaks[j - 1];
      --j;
    }
    ws.peaks[j] = t;
  }
  for (std::int32_t i = 0; i < nk; ++i) {
    if (report.candidates >= capacity) { ++report.candidate_overflow; continue; }
    crossing_candidate& o = out[report.candidates++];
    o.u_px = ws.peaks[i].u_px;
    o.v_px = ws.peaks[i].v_px;
    const std::int64_t resp = ws.peaks[i].det / (static_cast<std::int64_t>(g.area) * g.area);
    o.response = static_cast<std::int32_t>(resp > 0x7fffffff ? 0x7fffffff : resp);
    o.merged_count = static_cast<std::uint16_t>(ws.peaks[i].merged);
  }
  report.hessian_evaluations += evals;
  return report.candidate_overflow > 0 || report.peak_overflow > 0 ? status::buffer_full : status::ok;
}

/// The whole frame with levels the caller has (measure_levels on this image, or e.g. the
/// previous frame's): runs find_crossings_band over bands as tall as the workspace's integral
/// image allows. Returns what find_crossings_band returns; invalid_argument also for an empty
/// image or a workspace too small for one row band. report is reset first. With
/// lv = measure_levels(img, c) it gives exactly what the overload below gives.
template <typename Pixel>
status find_crossings(const image_view<Pixel>& img, const flm_config& c, const flm_levels& lv,
                      const flm_workspace& ws, crossing_candidate* out, std::int32_t capacity,
                      flm_report& report) noexcept {
  report = flm_report{};
  if (validate(c) != status::ok || img.empty()) return status::invalid_argument;
  const std::int32_t m = flm_margin_rows(c);
  const std::size_t per_row = static_cast<std::size_t>(img.width_px()) + 1;
  const std::size_t cw = flm_coarse_words(img.width_px(), c);
  const std::size_t iw = ws.word_count > cw ? ws.word_count - cw : 0;
  const std::int64_t cover = iw / per_row > 0 ? static_cast<std::int64_t>(iw / per_row) - 1 : 0;
  std::int64_t band = cover - 2 * m;
  if (cover >= img.height_px()) band = img.height_px();
  if (band < 1) return status::invalid_argument;
  status worst = status::ok;
  for (std::int32_t y0 = 0; y0 < img.height_px(); y0 += static_cast<std::int32_t>(band)) {
    const std::int32_t y1 = static_cast<std::int32_t>(y0 + band < img.height_px() ? y0 + band : img.height_px());
    const status s = find_crossings_band(img, 0, img.height_px(), y0, y1, c, lv, ws, out, capacity, report);
    if (s == status::invalid_argument) return s;
    if (s != status::ok) worst = s;
  }
  return worst;
}

/// The whole frame: measures the levels (measure_levels), then runs find_crossings_band over
/// bands as tall as the workspace's integral image allows (the overload above). Returns what
/// find_crossings_band returns; invalid_argument also for an empty image or a workspace too
/// small for one row band. report is reset first.
template <typename Pixel>
status find_crossings(const image_view<Pixel>& img, const flm_config& c, const flm_workspace& ws,
                      crossing_candidate* out, std::int32_t capacity, flm_report& report) noexcept {
  if (validate(c) != status::ok || img.empty()) {
    report = flm_report{};
    return status::invalid_argument;
  }
  return find_crossings(img, c, measure_levels(img, c), ws, out, capacity, report);
}

}  // namespace grid
}  // namespace ridgeline

#endif  // RIDGELINE_GRID_FLM_HPP
