// ridgeline: robust correction of laser-grid crossings (RCM, seed section 2.3): from an FLM
// candidate (an integer pixel near a crossing) to a sub-pixel crossing with its covariance.
//
// Per candidate (seed section 2.3.2):
//  1. "Get Point Set": the Steger centres of both strips inside a circular ROI of radius R around
//     the candidate. The horizontal strip is cut along columns (its centre v at each u), the
//     vertical one along rows (u at each v). The crossing itself is left out: a disc of radius
//     exclusion_radius_px (about the strip's full width plus the candidate's error), grown
//     outward while the cross-sections there saturate. Each strip is followed outward from the
//     disc, column by column (row by row), each cut searched in a short window around the
//     position predicted from the centres already found, so that the other strip, texture and
//     glints away from the strip do not enter.
//  2. Each cut's centre is Steger's (extract/steger.hpp, the same integer kernels): the
//     sigma-smoothed profile's first and second derivatives r', r'' at the pixel where r'' is most
//     negative, t = -(r' - beta)/r'' with beta the background's slope across the cut (1-D: the
//     profile along a column of a straight strip is symmetric about its centre whatever the
//     strip's tilt). The second-order model overshoots on a
//     Gaussian (t = d / (1 - d^2 / s^2) for a true offset d, s^2 the smoothed profile's
//     variance, up to 0.02 px); the centre is corrected by d = t (1 - t^2 / s^2), with s^2 taken
//     from the same cut (s^2 = -(r - background) / r''). Integer convolution per pixel; float
//     per centre. Texture (texture_compensation): the albedo multiplies the strip as it does the
//     ambient light, so beta / background is the albedo's log-slope, which moves the strip's
//     intensity peak by (beta / background) sigma_w^2; that is taken off each cut away from the
//     crossing.
//  3. "Fitting model" and "Loss Function" (seed section 2.3.2): a weighted least-squares polynomial across = f(along)
//     for each strip, a line or a quadratic where the strip bends, weights falling with the
//     distance from the candidate, w = 1 - 0.75 (d / R)^2 (1 at the candidate, 1/4 at R).
//     Outliers (a glint on an arm, a cut that caught the wrong structure) are removed
//     iteratively: |residual| > outlier_k * 1.4826 * median |residual|, refit. The quadratic is
//     kept only when its curvature term is significant, |c2| > curvature_t * sd(c2); otherwise
//     the line is refitted on the inliers.
//     A strip whose two sides' lines miss each other at the candidate by more than 2 px (a step
//     edge, an occlusion) is fitted on the side that meets the other strip at the brighter point.
//  4. The crossing is the intersection of the two fitted curves (Newton on v = H(u), u = G(v)).
//     Its covariance is J^-1 diag(var H(u), var G(v)) J^-T, J the Jacobian of the two curve
//     equations and var H(u) the variance of the fitted curve's value at the crossing, from the
//     parameter covariance (sandwich form of weighted least squares, the noise variance taken
//     from the weighted residuals).
//
// Departures from the seed (docs/grid.md): the seed's fitting model and loss function were lost
// in the text (section 2.3.2 names them only); here they are the weighted polynomial above, with
// the outlier removal its Figure 13 shows ("outliers automatically removed") made explicit, and a
// stated line/quadratic test; the background-slope, texture and broken-strip steps are
// additions. The seed runs a 2-D Steger over the ROI; here each cut is 1-D
// (cheaper by the kernel length, and the cuts' noises are independent, which the covariance
// assumes).
//
// Everything is allocation-free; the working storage (rcm_detail, 7.1 KB) is on the stack or
// the caller's.
#ifndef RIDGELINE_GRID_RCM_HPP
#define RIDGELINE_GRID_RCM_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/steger.hpp"
#include "ridgeline/grid/types.hpp"

namespace ridgeline {
namespace grid {

/// The largest ROI radius R, px.
constexpr std::int32_t rcm_max_roi_radius_px = 96;
/// The most centres one strip can contribute (one per column, or row, of the ROI).
constexpr std::int32_t rcm_max_centres = 2 * rcm_max_roi_radius_px + 1;
/// The smallest angle between the two fitted strips at their crossing, rad (20 degrees);
/// below it the outcome is parallel_strips.
constexpr float rcm_min_crossing_angle_rad = 0.349f;
/// sin(rcm_min_crossing_angle_rad), what the test compares with.
constexpr float rcm_min_crossing_sin = 0.3420f;
/// The smallest change of slope between a strip's two arms (px/px, about 6 degrees) that
/// counts as a kink (rcm_refiner::refine): below it the arms are one strip, whatever texture
/// or noise does to the residuals.
constexpr float rcm_min_kink = 0.1f;

/// Parameters of the robust correction. Build with rcm_config_for() from the strip width and the
/// grid spacing, adjust, then rcm_refiner::create() checks the ranges.
struct rcm_config {
  /// Gaussian sigma of a strip's cross-section, px (its full width at half maximum is 2.355
  /// sigma), 0.5..5.
  float strip_sigma_px = 1.5f;
  /// Sigma of the Steger smoothing kernel, px, 0.5..5.33; 0 chooses max(strip_sigma_px, 1).
  float smoothing_sigma_px = 0.0f;
  /// R of seed section 2.3.2: centres are taken within R of the candidate, px;
  /// 4..rcm_max_roi_radius_px. About 0.4 of the grid spacing (rcm_config_for) keeps the
  /// neighbouring crossings out.
  float roi_radius_px = 24.0f;
  /// Radius of the disc around the candidate that is left out (the crossing, where both strips
  /// add and may saturate), px; 0 chooses 3 strip_sigma_px + max_candidate_error_px. Must be
  /// below roi_radius_px - 3.
  float exclusion_radius_px = 0.0f;
  /// How far the true crossing may lie from the candidate, px (the search window of a strip's
  /// first cuts); 0..16.
  float max_candidate_error_px = 3.0f;
  /// The refined point may lie at most this far from the candidate, px (outcome moved_too_far
  /// beyond it); 0 chooses 2 max_candidate_error_px + 2. At most roi_radius_px.
  float max_move_px = 0.0f;
  /// A cut gives a centre only where the strip stands at least this far above its
  /// surroundings, DN, measured on the smoothed profile from its curvature
  /// (-r'' (strip_sigma^2 + smoothing_sigma^2)); >= 0.
  float min_contrast_dn = 6.0f;
  /// Outlier threshold in robust standard deviations (1.4826 * median |residual|, at least
  /// min_residual_sigma_px); > 0.
  float outlier_k = 3.5f;
  /// Floor of the robust residual sigma, px, so that a noiseless strip does not lose good
  /// centres to rounding; >= 0.
  float min_residual_sigma_px = 0.03f;
  /// A strip whose fit leaves a residual sigma above this, px, is not described by a line or a
  /// quadratic (a strip wrapping round a silhouette, a profile cut by an edge): outcome
  /// fit_failed; > 0.
  float max_residual_sigma_px = 0.2f;
  /// The quadratic term is kept when |c2| > curvature_t * sd(c2); > 0.
  float curvature_t = 2.0f;
  /// Compensate each centre for the background's slope across the cut and for the albedo
  /// gradient it shows (the surface's texture moves a strip's intensity peak off its geometric
  /// centre; see rcm_cut_at). Off: plain Steger centres.
  bool texture_compensation = true;
  /// The highest degree of a strip's fit: 1 (lines only, for flat scenes) or 2 (a quadratic
  /// where the curvature test keeps it).
  std::int32_t max_degree = 2;
  /// Fewest inlier centres per strip, 3..rcm_max_centres (a line needs 2, the statistics more).
  /// The refiner asks for at least (roi_radius_px - exclusion_radius_px) / 3 as well (a third
  /// of one arm), so that a few centres at a silhouette do not carry a crossing.
  std::int32_t min_centres = 6;
  /// A strip is followed no further after this many consecutive cuts without a centre, 1..64.
  std::int32_t max_gap_cuts = 6;
};

/// A configuration for strips of Gaussian sigma strip_sigma_px (FWHM / 2.355) and a grid of
/// spacing grid_spacing_px (the distance between neighbouring parallel strips in the image,
/// px): R = 0.4 spacing, but at least the default exclusion disc plus 8 px (3 sigma +
/// max_candidate_error_px + 8) and at most rcm_max_roi_radius_px; the other fields their
/// defaults. rcm_refiner::create still checks strip_sigma_px.
inline rcm_config rcm_config_for(float strip_sigma_px, float grid_spacing_px) noexcept {
  rcm_config c;
  c.strip_sigma_px = strip_sigma_px;
  float r = 0.4f * grid_spacing_px;
  const float r_min = 3.0f * strip_sigma_px + c.max_candidate_error_px + 8.0f;
  if (!(r >= r_min)) r = r_min;
  if (r > static_cast<float>(rcm_max_roi_radius_px)) r = static_cast<float>(rcm_max_roi_radius_px);
  c.roi_radius_px = r;
  return c;
}

/// One strip's working set and fit, in the strip's own frame: "along" is u for the horizontal
/// strip and v for the vertical one, "across" the other coordinate (px, pixel centres at
/// integers). The fit is across = c[0] + c[1] x + c[2] x^2 with x = (along - origin_px) /
/// scale_px. Only the first `count` entries of the arrays are meaningful (the rest are not
/// initialised: the refiner fills them per call without clearing 6 KB).
struct rcm_strip_detail {
  std::int32_t count = 0;  ///< centres found (inliers and outliers)
  float along_px[rcm_max_centres];
  float across_px[rcm_max_centres];
  float weight[rcm_max_centres];
  bool inlier[rcm_max_centres];
  bool saturated[rcm_max_centres];  ///< the cut's peak pixel was at full scale
  /// The texture shift taken off each centre (already applied to across_px), px.
  float texture_px[rcm_max_centres];
  std::int32_t inliers = 0;
  std::int32_t degree = 0;  ///< 1 (line) or 2 (quadratic); 0 before a fit
  float origin_px = 0.0f;
  float scale_px = 1.0f;
  float coef[3] = {0.0f, 0.0f, 0.0f};
  float coef_cov[3][3] = {};    ///< covariance of coef, px^2
  float residual_sigma_px = 0.0f;  ///< the noise sigma estimated from the weighted residuals

  /// The fitted centre at along_px, px.
  float value_at(float along) const noexcept {
    const float x = (along - origin_px) / scale_px;
    return coef[0] + x * (coef[1] + x * coef[2]);
  }
  /// d across / d along of the fit, px/px.
  float slope_at(float along) const noexcept {
    const float x = (along - origin_px) / scale_px;
    return (coef[1] + 2.0f * x * coef[2]) / scale_px;
  }
  /// The variance of value_at(along) from coef_cov, px^2.
  float value_variance_at(float along) const noexcept {
    const float x = (along - origin_px) / scale_px;
    const float phi[3] = {1.0f, x, x * x};
    float v = 0.0f;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) v += phi[i] * coef_cov[i][j] * phi[j];
    return v;
  }
};

/// Both strips of one crossing (for overlays, diagnostics and the Cramer-Rao comparison of
/// bench_grid_rcm).
struct rcm_detail {
  rcm_strip_detail horizontal;
  rcm_strip_detail vertical;
};

namespace detail {

/// The k-th smallest of v[0..n) (0-based), reordering v. Quickselect, O(n) expected.
inline float rcm_select(float* v, std::int32_t n, std::int32_t k) noexcept {
  std::int32_t lo = 0, hi = n - 1;
  while (lo < hi) {
    const float pivot = v[lo + (hi - lo) / 2];
    std::int32_t i = lo, j = hi;
    while (i <= j) {
      while (v[i] < pivot) ++i;
      while (v[j] > pivot) --j;
      if (i <= j) {
        const float t = v[i];
        v[i] = v[j];
        v[j] = t;
        ++i;
        --j;
      }
    }
    if (k <= j)
      hi = j;
    else if (k >= i)
      lo = i;
    else
      return v[k];
  }
  return v[k];
}

/// Inverse of a symmetric positive-definite p x p matrix (p = 2 or 3) by cofactors. Returns
/// false when it is (near) singular relative to its scale.
inline bool rcm_invert_sym(const float m[3][3], int p, float inv[3][3]) noexcept {
  if (p == 2) {
    const float det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if (!(det > 1e-7f * m[0][0] * m[1][1])) return false;
    inv[0][0] = m[1][1] / det;
    inv[1][1] = m[0][0] / det;
    inv[0][1] = inv[1][0] = -m[0][1] / det;
    return true;
  }
  const float c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const float c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const float c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const float det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  if (!(det > 1e-7f * m[0][0] * m[1][1] * m[2][2])) return false;
  inv[0][0] = c00 / det;
  inv[0][1] = inv[1][0] = c01 / det;
  inv[0][2] = inv[2][0] = c02 / det;
  inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
  inv[1][2] = inv[2][1] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
  inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
  return true;
}

/// Weighted least squares of degree p - 1 over the inliers of d; fills coef, coef_cov and
/// residual_sigma_px. Returns false on a singular system or too few points.
inline bool rcm_fit(rcm_strip_detail& d, int p) noexcept {
  float m[3][3] = {}, m2[3][3] = {}, b[3] = {};
  std::int32_t n = 0;
  for (std::int32_t i = 0; i < d.count; ++i) {
    if (!d.inlier[i]) continue;
    const float x = (d.along_px[i] - d.origin_px) / d.scale_px;
    const float phi[3] = {1.0f, x, x * x};
    const float w = d.weight[i];
    for (int r = 0; r < p; ++r) {
      b[r] += w * phi[r] * d.across_px[i];
      for (int c = 0; c < p; ++c) {
        m[r][c] += w * phi[r] * phi[c];
        m2[r][c] += w * w * phi[r] * phi[c];
      }
    }
    ++n;
  }
  if (n <= p) return false;
  float inv[3][3] = {};
  if (!rcm_invert_sym(m, p, inv)) return false;
  float coef[3] = {0.0f, 0.0f, 0.0f};
  for (int r = 0; r < p; ++r)
    for (int c = 0; c < p; ++c) coef[r] += inv[r][c] * b[c];
  // The noise variance from the weighted residuals, with n / (n - p) for the fitted parameters.
  float swr2 = 0.0f, sw = 0.0f;
  for (std::int32_t i = 0; i < d.count; ++i) {
    if (!d.inlier[i]) continue;
    const float x = (d.along_px[i] - d.origin_px) / d.scale_px;
    const float r = d.across_px[i] - (coef[0] + x * (coef[1] + x * coef[2]));
    swr2 += d.weight[i] * r * r;
    sw += d.weight[i];
  }
  const float var = swr2 / sw * static_cast<float>(n) / static_cast<float>(n - p);
  // Sandwich: cov = var M^-1 (sum w^2 phi phi^T) M^-1 (the weights are not inverse variances).
  float t[3][3] = {};
  for (int r = 0; r < p; ++r)
    for (int c = 0; c < p; ++c)
      for (int k = 0; k < p; ++k) t[r][c] += inv[r][k] * m2[k][c];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      float s = 0.0f;
      if (r < p && c < p)
        for (int k = 0; k < p; ++k) s += t[r][k] * inv[k][c];
      d.coef_cov[r][c] = var * s;
    }
  for (int r = 0; r < 3; ++r) d.coef[r] = coef[r];
  d.degree = p - 1;
  d.residual_sigma_px = std::sqrt(var);
  d.inliers = n;
  return true;
}

/// Outlier passes at degree p - 1: fit the inliers (after the first fit, its best 3/4), then mark as inliers all centres (those
/// dropped before included, so that a first fit pulled by a glint does not lose good centres
/// for good) with |residual| <= k sigma_robust, sigma_robust = 1.4826 median |residual| over all
/// centres; refit until the set no longer changes (at most 8 fits). Returns false when a fit
/// fails or fewer than min_centres remain.
inline bool rcm_fit_robust(rcm_strip_detail& d, int p, const rcm_config& cfg) noexcept {
  for (int pass = 0; pass < 8; ++pass) {
    if (!rcm_fit(d, p)) return false;
    if (pass == 7) break;
    float absr[rcm_max_centres];
    for (std::int32_t i = 0; i < d.count; ++i) {
      const float r = d.across_px[i] - d.value_at(d.along_px[i]);
      absr[i] = r < 0.0f ? -r : r;
    }
    float lim = 0.0f;
    if (pass == 0) {
      // A trimmed start: keep the 3/4 of the centres nearest the first fit, which a glint may
      // have pulled; the passes after it re-admit every centre the better fit explains.
      lim = rcm_select(absr, d.count, (3 * d.count) / 4);
      const float floor_lim = cfg.outlier_k * cfg.min_residual_sigma_px;
      if (lim < floor_lim) lim = floor_lim;
    } else {
      float sigma = 1.4826f * rcm_select(absr, d.count, d.count / 2);
      if (sigma < cfg.min_residual_sigma_px) sigma = cfg.min_residual_sigma_px;
      lim = cfg.outlier_k * sigma;
    }
    std::int32_t changed = 0, kept = 0;
    for (std::int32_t i = 0; i < d.count; ++i) {
      const float r = d.across_px[i] - d.value_at(d.along_px[i]);
      const bool in = r <= lim && r >= -lim;
      changed += in != d.inlier[i];
      kept += in;
      d.inlier[i] = in;
    }
    if (kept < cfg.min_centres) {
      d.inliers = kept;
      return false;
    }
    if (changed == 0) break;
  }
  return true;
}

/// What one cut gave.
struct rcm_cut {
  bool found = false;
  bool saturated = false;
  bool texture_valid = false;    ///< texture_shift_px was measured (ambient light to see by)
  float across_px = 0.0f;        ///< the centre, background slope taken off
  float texture_shift_px = 0.0f; ///< how far the albedo gradient moved the peak, px
};

/// The per-cut constants of a strip.
struct rcm_cut_params {
  float sigma_s = 1.0f;        ///< the smoothing kernel's sigma, px
  float sigma_total2 = 2.0f;   ///< strip sigma^2 + sigma_s^2, px^2 (nominal)
  std::int32_t bg_offset = 6;  ///< background samples at centre -+ bg_offset, px
  float min_contrast_dn = 6.0f;
  bool texture = true;         ///< rcm_config::texture_compensation
};

/// The longest cut rcm_cut_at reads: the window (at most 24 px either side) plus the kernel or
/// the background samples, whichever reaches farther.
constexpr std::int32_t rcm_max_cut_px = 2 * (24 + steger_max_half_width_px + 2) + 1;

/// One cut of a strip: pixels p(a, c) = data[a * sa + c * sc], c in [0, nc), searched for the
/// ridge in [centre - window, centre + window]. Integer convolution with the Steger kernels;
/// float for the centre.
template <typename Pixel>
inline rcm_cut rcm_cut_at(const Pixel* data, std::ptrdiff_t sa, std::ptrdiff_t sc, std::int32_t nc,
                          std::uint32_t mask, std::int32_t a, std::int32_t centre,
                          std::int32_t window, const steger_kernels& kr,
                          const rcm_cut_params& cp) noexcept {
  rcm_cut cut;
  const std::int32_t h = kr.half_width_px;
  const std::int32_t reach = (h > cp.bg_offset ? h : cp.bg_offset) + 2;
  const std::int32_t first = centre - window - reach, last = centre + window + reach;
  if (first < 0 || last >= nc) return cut;
  // The cut's pixels, masked to the bit depth (16 bits at most, so every sum below fits int32:
  // 65535 * steger_max_kernel_l1 < 2^29).
  std::int32_t px[rcm_max_cut_px];
  const std::int32_t len = last - first + 1;
  const Pixel* row = data + static_cast<std::ptrdiff_t>(a) * sa + static_cast<std::ptrdiff_t>(first) * sc;
  for (std::int32_t i = 0; i < len; ++i) px[i] = static_cast<std::int32_t>(row[i * sc] & mask);
  const std::int32_t off = centre - first;  // index of the window's centre in px
  // r'' over the window; the most negative is the ridge.
  std::int32_t best_i = 0;
  std::int32_t best_r2 = 0;
  for (std::int32_t i = off - window; i <= off + window; ++i) {
    std::int32_t r2 = kr.g2[0] * px[i];
    for (std::int32_t k = 1; k <= h; ++k) r2 += kr.g2[static_cast<std::size_t>(k)] * (px[i - k] + px[i + k]);
    if (r2 < best_r2) {
      best_r2 = r2;
      best_i = i;
    }
  }
  if (best_r2 >= 0) return cut;
  // r, r' and r'' at a pixel.
  auto eval = [&](std::int32_t i, std::int32_t& r0, std::int32_t& r1, std::int32_t& r2) {
    r0 = kr.g[0] * px[i];
    r1 = 0;
    r2 = kr.g2[0] * px[i];
    for (std::int32_t k = 1; k <= h; ++k) {
      const std::size_t ks = static_cast<std::size_t>(k);
      r0 += kr.g[ks] * (px[i - k] + px[i + k]);
      r1 += kr.g1[ks] * (px[i + k] - px[i - k]);
      r2 += kr.g2[ks] * (px[i - k] + px[i + k]);
    }
  };
  // The background either side (3 px means at -+ bg_offset): its level and slope, DN and
  // DN/px. The slope is taken off the profile's first derivative.
  auto background = [&](std::int32_t i, float& level, float& slope) {
    const std::int32_t lo = i - cp.bg_offset, hi = i + cp.bg_offset;
    const float bl = static_cast<float>(px[lo - 1] + px[lo] + px[lo + 1]) / 3.0f;
    const float bh = static_cast<float>(px[hi - 1] + px[hi] + px[hi + 1]) / 3.0f;
    level = 0.5f * (bl + bh);
    slope = cp.texture ? (bh - bl) / (2.0f * static_cast<float>(cp.bg_offset)) : 0.0f;
  };
  const float to_f1 = 1.0f / (4096.0f * cp.sigma_s);                // r' -> DN/px
  const float to_f2 = 1.0f / (4096.0f * cp.sigma_s * cp.sigma_s);   // r'' -> DN/px^2
  std::int32_t i = best_i, r0 = 0, r1 = 0, r2 = 0;
  eval(i, r0, r1, r2);
  float bg = 0.0f, beta = 0.0f;
  background(i, bg, beta);
  float t = -(static_cast<float>(r1) * to_f1 - beta) / (static_cast<float>(r2) * to_f2);
  if (t > 0.5f || t < -0.5f) {
    const std::int32_t j = i + (t > 0.0f ? 1 : -1);
    if (j - cp.bg_offset - 1 < 0 || j + cp.bg_offset + 1 >= len) return cut;
    std::int32_t q0 = 0, q1 = 0, q2 = 0;
    eval(j, q0, q1, q2);
    if (q2 >= 0) return cut;
    float bgj = 0.0f, betaj = 0.0f;
    background(j, bgj, betaj);
    const float tj = -(static_cast<float>(q1) * to_f1 - betaj) / (static_cast<float>(q2) * to_f2);
    if (tj > 0.5f || tj < -0.5f) return cut;
    i = j;
    r0 = q0;
    r1 = q1;
    r2 = q2;
    bg = bgj;
    beta = betaj;
    t = tj;
  }
  const float f2 = static_cast<float>(r2) * to_f2;
  // Contrast from the curvature: -f'' s^2.
  if (-f2 * cp.sigma_total2 < cp.min_contrast_dn) return cut;
  // The second-order model's overshoot on a Gaussian: t = d / (1 - d^2 / s^2); s^2 from this
  // cut, s^2 = (f - background) / -f''.
  float s2 = (static_cast<float>(r0) / 4096.0f - bg) / -f2;
  if (!(s2 > 0.5f * cp.sigma_total2)) s2 = 0.5f * cp.sigma_total2;
  if (s2 > 4.0f * cp.sigma_total2) s2 = 4.0f * cp.sigma_total2;
  float d = t * (1.0f - t * t / s2);
  // Texture: the surface's albedo multiplies the strip as it does the ambient light, so a
  // background sloping by beta on a level bg says the albedo's log-slope is beta / bg, which
  // moves the strip's peak by (beta / bg) sigma_w^2 (sigma_w^2 = s^2 - sigma_s^2, the strip's
  // own width along the cut). Only where there is ambient light to see it by.
  // Returned apart (texture_shift_px): rcm_collect applies it only away from the crossing.
  if (cp.texture && bg >= cp.min_contrast_dn) {
    float alpha = beta / bg;
    if (alpha > 0.1f) alpha = 0.1f;
    if (alpha < -0.1f) alpha = -0.1f;
    float sw2 = s2 - cp.sigma_s * cp.sigma_s;
    if (sw2 < 0.25f) sw2 = 0.25f;
    cut.texture_shift_px = alpha * sw2;
    cut.texture_valid = true;
  }
  const std::int32_t full = static_cast<std::int32_t>(mask);
  cut.saturated = px[i] >= full || px[i - 1] >= full || px[i + 1] >= full;
  cut.found = true;
  cut.across_px = static_cast<float>(first + i) + d;
  return cut;
}

/// Follows one strip outward from the candidate (a0, c0) on both sides and fills d's centres.
template <typename Pixel>
inline void rcm_collect(const Pixel* data, std::ptrdiff_t sa, std::ptrdiff_t sc, std::int32_t na,
                        std::int32_t nc, std::uint32_t mask, std::int32_t a0, std::int32_t c0,
                        const rcm_config& cfg, const steger_kernels& kr, float sigma_s,
                        rcm_strip_detail& d) noexcept {
  // The arrays are written before they are read ([0, count) only), so only the scalars reset.
  d.count = 0;
  d.inliers = 0;
  d.degree = 0;
  d.residual_sigma_px = 0.0f;
  for (int r = 0; r < 3; ++r) {
    d.coef[r] = 0.0f;
    for (int c = 0; c < 3; ++c) d.coef_cov[r][c] = 0.0f;
  }
  d.origin_px = static_cast<float>(a0);
  d.scale_px = cfg.roi_radius_px;
  rcm_cut_params cp;
  cp.sigma_s = sigma_s;
  cp.sigma_total2 = cfg.strip_sigma_px * cfg.strip_sigma_px + sigma_s * sigma_s;
  // Background samples 3 total sigmas out, clear of the strip (1 % of its peak).
  cp.bg_offset = static_cast<std::int32_t>(std::ceil(3.0f * std::sqrt(cp.sigma_total2)));
  if (cp.bg_offset > steger_max_half_width_px) cp.bg_offset = steger_max_half_width_px;
  cp.min_contrast_dn = cfg.min_contrast_dn;
  cp.texture = cfg.texture_compensation;
  const float r = cfg.roi_radius_px;
  // The albedo slope is read from the background either side of the cut; nearer the crossing
  // than this the other strip's tail reaches those samples (4 sigma from it, with the other
  // strip tilted by up to 1/2 and the candidate's error).
  const float k_texture = 4.0f * cfg.strip_sigma_px + 0.5f * static_cast<float>(cp.bg_offset) +
                          cfg.max_candidate_error_px;
  const std::int32_t kmax = static_cast<std::int32_t>(r);
  const std::int32_t kex = static_cast<std::int32_t>(std::ceil(cfg.exclusion_radius_px));
  for (int side = -1; side <= 1; side += 2) {
    // The track: this side's last centres that agreed with their prediction (up to 5), from
    // which the next cut's position is predicted. A centre far from its prediction (a glint,
    // the other strip) is kept for the fit, whose outlier test judges it, but does not steer.
    float track_a[5] = {}, track_c[5] = {};
    std::int32_t track_n = 0;
    std::int32_t gap = 0;
    bool inner = true;  // still inside the exclusion disc grown by saturation
    for (std::int32_t k = kex; k <= kmax; ++k) {
      const std::int32_t a = a0 + side * k;
      if (a < 0 || a >= na) break;
      float pred = static_cast<float>(c0);
      std::int32_t window = 0;
      if (track_n == 0) {
        window = static_cast<std::int32_t>(std::ceil(cfg.max_candidate_error_px + 0.5f * static_cast<float>(k))) + 1;
      } else {
        const std::int32_t last = (track_n - 1) % 5;
        const std::int32_t back = track_n >= 5 ? track_n % 5 : 0;
        float slope = 0.0f;
        if (back != last) slope = (track_c[last] - track_c[back]) / (track_a[last] - track_a[back]);
        pred = track_c[last] + slope * (static_cast<float>(a) - track_a[last]);
        window = 2 + (track_n == 1 ? 1 : 0) + gap / 2;
      }
      if (window > 24) window = 24;
      const std::int32_t centre = static_cast<std::int32_t>(std::floor(pred + 0.5f));
      const rcm_cut cut = rcm_cut_at(data, sa, sc, nc, mask, a, centre, window, kr, cp);
      if (!cut.found) {
        if (!inner && ++gap > cfg.max_gap_cuts) break;
        continue;
      }
      if (cut.saturated && inner && static_cast<float>(k) < 0.5f * r) continue;
      inner = false;
      const float dc = cut.across_px - static_cast<float>(c0);
      const float dist2 = static_cast<float>(k * k) + dc * dc;
      if (dist2 > r * r) break;  // the strip leaves the ROI
      if (d.count >= rcm_max_centres) break;
      const std::int32_t n = d.count++;
      d.along_px[n] = static_cast<float>(a);
      d.across_px[n] = cut.across_px;
      d.weight[n] = 1.0f - 0.75f * dist2 / (r * r);
      d.inlier[n] = true;
      d.saturated[n] = cut.saturated;
      // The texture shift where it can be read (see k_texture); each cut's own, so that its
      // noise stays independent from cut to cut and shows in the fit's residuals.
      d.texture_px[n] = cut.texture_valid && static_cast<float>(k) >= k_texture ? cut.texture_shift_px : 0.0f;
      d.across_px[n] -= d.texture_px[n];
      const float dev = cut.across_px - pred;
      if (track_n < 2 || (dev < 1.0f && dev > -1.0f)) {
        track_a[track_n % 5] = static_cast<float>(a);
        track_c[track_n % 5] = cut.across_px;
        ++track_n;
        gap = 0;
      } else if (++gap > cfg.max_gap_cuts) {
        break;
      }
    }
  }
}

/// Fits one strip: the quadratic with outlier removal, then the line where the curvature term
/// is not significant. Returns false when too few centres or a fit fails (d.degree tells which:
/// 0 when no fit was made).
inline bool rcm_fit_strip(rcm_strip_detail& d, const rcm_config& cfg, bool& singular) noexcept {
  singular = false;
  if (d.count < cfg.min_centres) return false;
  // A strip seen on one side only is extrapolated to the crossing: a line, never a quadratic.
  bool neg = false, pos = false;
  for (std::int32_t i = 0; i < d.count; ++i) (d.along_px[i] < d.origin_px ? neg : pos) = true;
  const int p0 = cfg.max_degree == 2 && neg && pos && d.count >= cfg.min_centres + 2 ? 3 : 2;
  if (!rcm_fit_robust(d, p0, cfg)) {
    singular = d.degree == 0;
    return false;
  }
  if (d.inliers < cfg.min_centres) return false;

  if (p0 == 3) {
    const float sd2 = d.coef_cov[2][2];
    const float c2 = d.coef[2];
    if (!(c2 * c2 > cfg.curvature_t * cfg.curvature_t * sd2)) {
      if (!rcm_fit_robust(d, 2, cfg)) return false;
      if (d.inliers < cfg.min_centres) return false;
    }
  }
  return true;
}

/// A weighted line through one side's centres (side -1: along < origin, +1: along > origin)
/// with one trimmed pass (those beyond 3 robust sigmas of the first fit dropped): its value c0
/// and its variance var0 at the origin, from the residuals, and (when asked) the robust sigma of
/// the residuals after the trim, px. Returns the number of centres used, 0 when too few or
/// singular.
inline std::int32_t rcm_half_line(const rcm_strip_detail& d, int side, const rcm_config& cfg,
                                  float& c0, float& c1, float& var0, float* residual_sigma_px = nullptr) noexcept {
  float lim = 1e30f;
  std::int32_t n = 0;
  for (int pass = 0; pass < 2; ++pass) {
    float m00 = 0.0f, m01 = 0.0f, m11 = 0.0f, b0 = 0.0f, b1 = 0.0f;
    n = 0;
    for (std::int32_t i = 0; i < d.count; ++i) {
      const float x = (d.along_px[i] - d.origin_px) / d.scale_px;
      if ((side < 0) != (x < 0.0f)) continue;
      if (pass == 1) {
        const float r = d.across_px[i] - (c0 + c1 * x);
        if (r > lim || r < -lim) continue;
      }
      const float w = d.weight[i];
      m00 += w;
      m01 += w * x;
      m11 += w * x * x;
      b0 += w * d.across_px[i];
      b1 += w * x * d.across_px[i];
      ++n;
    }
    const float det = m00 * m11 - m01 * m01;
    if (n < cfg.min_centres || !(det > 1e-6f * m00 * m11)) return 0;
    c0 = (m11 * b0 - m01 * b1) / det;
    c1 = (m00 * b1 - m01 * b0) / det;
    float absr[rcm_max_centres];
    std::int32_t k = 0;
    float swr2 = 0.0f, sw = 0.0f;
    for (std::int32_t i = 0; i < d.count; ++i) {
      const float x = (d.along_px[i] - d.origin_px) / d.scale_px;
      if ((side < 0) != (x < 0.0f)) continue;
      const float r = d.across_px[i] - (c0 + c1 * x);
      if (pass == 1 && (r > lim || r < -lim)) continue;
      absr[k++] = r < 0.0f ? -r : r;
      swr2 += d.weight[i] * r * r;
      sw += d.weight[i];
    }
    // var(c0) of a weighted line at x = 0 (unit weights' form, enough for a test): s^2 m11 / det.
    var0 = swr2 / sw * static_cast<float>(n) / static_cast<float>(n - 2) * m11 / det * sw / static_cast<float>(n);
    float sigma = 1.4826f * rcm_select(absr, k, k / 2);
    if (sigma < cfg.min_residual_sigma_px) sigma = cfg.min_residual_sigma_px;
    lim = 3.0f * sigma;
    if (residual_sigma_px != nullptr) *residual_sigma_px = sigma;
  }
  return n;
}

/// Keeps only one side's centres of d (side as in rcm_half_line); returns how many it dropped.
inline std::int32_t rcm_keep_side(rcm_strip_detail& d, int side) noexcept {
  std::int32_t n = 0;
  const std::int32_t before = d.count;
  for (std::int32_t i = 0; i < d.count; ++i) {
    const bool neg = d.along_px[i] < d.origin_px;
    if ((side < 0) != neg) continue;
    d.along_px[n] = d.along_px[i];
    d.across_px[n] = d.across_px[i];
    d.weight[n] = d.weight[i];
    d.inlier[n] = true;
    d.saturated[n] = d.saturated[i];
    d.texture_px[n] = d.texture_px[i];
    ++n;
  }
  d.count = n;
  return before - n;
}

/// Where the line across = c0 + c1 (along - origin) / scale of strip s (horizontal: v(u);
/// vertical: u(v)) meets the other strip's fit o; false when they do not meet.
inline bool rcm_meet(const rcm_strip_detail& s, float c0, float c1, bool s_horizontal,
                     const rcm_strip_detail& o, float& u, float& v) noexcept {
  // Work in (along_s, across_s): the other strip gives along_s = o.value_at(across_s).
  float a = s.origin_px, c = c0;
  for (int it = 0; it < 8; ++it) {
    const float hs = c1 / s.scale_px, gs = o.slope_at(c);
    const float det = hs * gs - 1.0f;
    if (!(det > 1e-3f || det < -1e-3f)) return false;
    const float f1 = c0 + c1 * (a - s.origin_px) / s.scale_px - c, f2 = o.value_at(c) - a;
    a += -(gs * f1 + f2) / det;
    c += -(f1 + hs * f2) / det;
  }
  u = s_horizontal ? a : c;
  v = s_horizontal ? c : a;
  return std::isfinite(u) && std::isfinite(v);
}

/// The arm bits (crossing_point::arms) of strip d's inlier centres: minus_bit when one lies
/// before its origin, plus_bit when one lies after it.
inline std::uint8_t rcm_arm_bits(const rcm_strip_detail& d, int minus_bit, int plus_bit) noexcept {
  std::uint8_t bits = 0;
  for (std::int32_t i = 0; i < d.count; ++i)
    if (d.inlier[i]) bits |= static_cast<std::uint8_t>(1u << (d.along_px[i] < d.origin_px ? minus_bit : plus_bit));
  return bits;
}

/// The side a strip with arm bits `bits` was seen on alone: -1 (minus_bit only), +1 (plus_bit
/// only), 0 (both arms, or none).
inline int rcm_one_side(std::uint8_t bits, int minus_bit, int plus_bit) noexcept {
  return bits == (1u << minus_bit) ? -1 : (bits == (1u << plus_bit) ? +1 : 0);
}

/// The sum of the 3 x 3 pixels around (u, v) (0 outside the image).
template <typename Pixel>
inline std::int32_t rcm_brightness(image_view<Pixel> img, float u, float v) noexcept {
  const std::int32_t x = static_cast<std::int32_t>(std::floor(u + 0.5f));
  const std::int32_t y = static_cast<std::int32_t>(std::floor(v + 0.5f));
  if (x < 1 || y < 1 || x + 1 >= img.width_px() || y + 1 >= img.height_px()) return 0;
  std::int32_t sum = 0;
  for (std::int32_t dy = -1; dy <= 1; ++dy)
    for (std::int32_t dx = -1; dx <= 1; ++dx) sum += static_cast<std::int32_t>(img.row(y + dy)[x + dx]);
  return sum;
}

/// The brightness (rcm_brightness) where the line across = c0 + c1 (along - origin) / scale of
/// strip s meets the other strip's fit o; -1 when they do not meet.
template <typename Pixel>
inline std::int32_t rcm_meet_brightness(image_view<Pixel> img, const rcm_strip_detail& s, float c0, float c1,
                                        bool s_horizontal, const rcm_strip_detail& o) noexcept {
  float u = 0.0f, v = 0.0f;
  return rcm_meet(s, c0, c1, s_horizontal, o, u, v) ? rcm_brightness(img, u, v) : -1;
}

}  // namespace detail

/// The robust correction with a checked configuration and its Steger kernels, built once.
class rcm_refiner {
 public:
  /// Checks cfg's ranges (see rcm_config) and computes the kernels. Returns invalid_argument
  /// when a field is out of range or not finite.
  static result<rcm_refiner> create(const rcm_config& cfg) noexcept {
    auto in = [](float x, float lo, float hi) { return x >= lo && x <= hi; };  // false for NaN
    rcm_config c = cfg;
    if (!in(c.strip_sigma_px, 0.5f, 5.0f)) return status::invalid_argument;
    if (c.smoothing_sigma_px == 0.0f) c.smoothing_sigma_px = c.strip_sigma_px < 1.0f ? 1.0f : c.strip_sigma_px;
    if (!in(c.smoothing_sigma_px, 0.5f, 5.33f)) return status::invalid_argument;
    if (!in(c.roi_radius_px, 4.0f, static_cast<float>(rcm_max_roi_radius_px)))
      return status::invalid_argument;
    if (!in(c.max_candidate_error_px, 0.0f, 16.0f)) return status::invalid_argument;
    if (c.exclusion_radius_px == 0.0f)
      c.exclusion_radius_px = 3.0f * c.strip_sigma_px + c.max_candidate_error_px;
    if (!in(c.exclusion_radius_px, 0.0f, c.roi_radius_px - 3.0f)) return status::invalid_argument;
    if (!in(c.min_contrast_dn, 0.0f, 1e6f)) return status::invalid_argument;
    if (!in(c.outlier_k, 1e-3f, 1e3f)) return status::invalid_argument;
    if (!in(c.min_residual_sigma_px, 0.0f, 10.0f)) return status::invalid_argument;
    if (!in(c.curvature_t, 1e-3f, 1e3f)) return status::invalid_argument;
    if (!in(c.max_residual_sigma_px, 1e-4f, 100.0f)) return status::invalid_argument;
    if (c.max_degree < 1 || c.max_degree > 2) return status::invalid_argument;
    if (c.min_centres < 3 || c.min_centres > rcm_max_centres) return status::invalid_argument;
    if (c.max_gap_cuts < 1 || c.max_gap_cuts > 64) return status::invalid_argument;
    if (c.max_move_px == 0.0f) c.max_move_px = 2.0f * c.max_candidate_error_px + 2.0f;
    if (!in(c.max_move_px, 0.0f, c.roi_radius_px)) return status::invalid_argument;
    const std::int32_t arm_third =
        static_cast<std::int32_t>(std::ceil((c.roi_radius_px - c.exclusion_radius_px) / 3.0f));
    if (c.min_centres < arm_third) c.min_centres = arm_third;
    const std::int32_t sigma_q8 = static_cast<std::int32_t>(c.smoothing_sigma_px * 256.0f + 0.5f);
    const result<steger_config> sc = steger_config::create(sigma_q8, 0);
    if (!sc) return status::invalid_argument;
    return rcm_refiner(c, sc.value().kernels(), static_cast<float>(sigma_q8) / 256.0f);
  }

  /// The configuration with the automatic fields (smoothing sigma, exclusion radius, largest
  /// move, fewest centres) resolved.
  const rcm_config& config() const noexcept { return cfg_; }

  /// Refines one candidate. Returns invalid_argument when img has no pixels or a bit depth above
  /// 16, or the candidate lies outside it; otherwise a crossing_point whose outcome says whether
  /// it is usable:
  ///  - ok: u_px, v_px, the covariance (px^2), the slopes, the counts and the arms are set;
  ///  - too_few_horizontal / too_few_vertical: that strip gave fewer than min_centres inlier
  ///    centres (occluded, dim, out of the image, or its centres disagree);
  ///  - fit_failed: a weighted fit met a singular system, or a strip's fit leaves a residual
  ///    sigma above max_residual_sigma_px (the model does not describe it);
  ///  - parallel_strips: the fits cross at less than rcm_min_crossing_angle_rad;
  ///  - moved_too_far: their intersection lies farther than max_move_px from the candidate;
  ///  - strip_ends: a strip has inlier centres on one side of the candidate only, and the
  ///    intersection (unless at full scale) is not brighter than the other strip next to it by
  ///    a quarter of the one-sided strip's contrast on its arm (both one-sided: than the
  ///    brighter arm, by a quarter of the dimmer one's contrast): the strip ends short of the
  ///    other (a T-junction where a strip leaves its face at a step or shadow edge, seen against
  ///    a strip on another face).
  /// On a failure u_px, v_px are the candidate's, the covariance is 0 and the counts say how far
  /// it got. detail, when not null, receives both strips' centres and fits.
  template <typename Pixel>
  result<crossing_point> refine(image_view<Pixel> img, const crossing_candidate& cand,
                                rcm_detail* detail = nullptr) const noexcept {
    if (img.data() == nullptr || img.width_px() <= 0 || img.height_px() <= 0 || img.bit_depth() > 16)
      return status::invalid_argument;
    if (cand.u_px < 0 || cand.v_px < 0 || cand.u_px >= img.width_px() || cand.v_px >= img.height_px())
      return status::invalid_argument;
    rcm_detail local;
    rcm_detail& dd = detail != nullptr ? *detail : local;
    const std::uint32_t mask = (std::uint32_t{1} << img.bit_depth()) - 1u;
    const std::ptrdiff_t stride = img.stride_px();
    crossing_point out;
    out.u_px = static_cast<float>(cand.u_px);
    out.v_px = static_cast<float>(cand.v_px);
    out.candidate_u_px = cand.u_px;
    out.candidate_v_px = cand.v_px;
    // The horizontal strip: along = u (step 1), across = v (step stride); the vertical: swapped.
    detail::rcm_collect(img.data(), 1, stride, img.width_px(), img.height_px(), mask, cand.u_px,
                        cand.v_px, cfg_, kernels_, sigma_s_, dd.horizontal);
    detail::rcm_collect(img.data(), stride, 1, img.height_px(), img.width_px(), mask, cand.v_px,
                        cand.u_px, cfg_, kernels_, sigma_s_, dd.vertical);
    bool singular_h = false, singular_v = false;
    bool ok_h = detail::rcm_fit_strip(dd.horizontal, cfg_, singular_h);
    bool ok_v = detail::rcm_fit_strip(dd.vertical, cfg_, singular_v);
    // A strip broken at the crossing (a step edge, an occlusion: its two sides' lines miss each
    // other at the candidate by more than 2 px and 6 sigma; a fold's kink near the crossing
    // parts them by up to about 1.5 px, the simulator's steps by 4.7 px and more) is fitted on one side only: the side
    // whose line meets the other strip where the image is brighter, the crossing itself (both
    // strips' light), not where only the other strip shines.
    std::int32_t dropped = 0;
    // Keeps one side (-1 / +1) of strip s's centres and fits it again.
    const auto refit_side = [&](int s, int side) {
      rcm_strip_detail& d = s == 0 ? dd.horizontal : dd.vertical;
      dropped += detail::rcm_keep_side(d, side);
      (s == 0 ? ok_h : ok_v) = detail::rcm_fit_strip(d, cfg_, s == 0 ? singular_h : singular_v);
    };
    for (int s = 0; s < 2; ++s) {
      rcm_strip_detail& d = s == 0 ? dd.horizontal : dd.vertical;
      const rcm_strip_detail& o = s == 0 ? dd.vertical : dd.horizontal;
      const bool other_ok = s == 0 ? ok_v : ok_h;
      if (!other_ok) continue;
      float c0[2] = {}, c1[2] = {}, var[2] = {};
      const std::int32_t nl = detail::rcm_half_line(d, -1, cfg_, c0[0], c1[0], var[0]);
      const std::int32_t nr = detail::rcm_half_line(d, +1, cfg_, c0[1], c1[1], var[1]);
      if (nl == 0 || nr == 0) continue;
      const float gap = c0[0] - c0[1];
      if (!(gap * gap > 4.0f && gap * gap > 36.0f * (var[0] + var[1]))) continue;
      const std::int32_t bright[2] = {detail::rcm_meet_brightness(img, d, c0[0], c1[0], s == 0, o),
                                      detail::rcm_meet_brightness(img, d, c0[1], c1[1], s == 0, o)};
      if (bright[0] < 0 && bright[1] < 0) continue;
      refit_side(s, bright[0] >= bright[1] ? -1 : +1);
    }
    // A strip that bends at the crossing (one arm on another face: a silhouette, a fold or a
    // step edge seen at an angle) is one line on each arm but not one curve through both.
    // Where its fit leaves a residual sigma above max_residual_sigma_px, or above twice that of
    // a line on either arm alone with the arms' slopes rcm_min_kink or more apart (a kink that
    // the quadratic smooths over, moving the crossing by a pixel or more), one arm is taken
    // alone: the one whose line describes its centres (where both do, the one that meets the
    // other strip at the brighter point, as a broken strip's). The strip is fitted again on that
    // side and must pass the same tests below. A smoothly curved strip fits each half worse
    // than the quadratic does, and a straight one (textured or not) has no turn between its
    // arms: neither is cut. The halves are fitted only when the residual exceeds twice the
    // floor min_residual_sigma_px.
    for (int s = 0; s < 2; ++s) {
      rcm_strip_detail& d = s == 0 ? dd.horizontal : dd.vertical;
      const bool ok = s == 0 ? ok_h : ok_v;
      if (!ok || !(d.residual_sigma_px > 2.0f * cfg_.min_residual_sigma_px)) continue;
      float c0[2] = {0.0f, 0.0f}, c1[2] = {0.0f, 0.0f}, var = 0.0f, sigma[2] = {1e30f, 1e30f};
      for (int h = 0; h < 2; ++h)
        if (detail::rcm_half_line(d, h == 0 ? -1 : +1, cfg_, c0[h], c1[h], var, &sigma[h]) == 0) sigma[h] = 1e30f;
      int keep = sigma[0] <= sigma[1] ? 0 : 1;
      // Both arms straight: the one on the crossing's own face meets the other strip where
      // both strips shine (the brighter point, as for a broken strip above).
      const bool other_ok = s == 0 ? ok_v : ok_h;
      if (other_ok && sigma[0] <= cfg_.max_residual_sigma_px && sigma[1] <= cfg_.max_residual_sigma_px) {
        const rcm_strip_detail& o = s == 0 ? dd.vertical : dd.horizontal;
        const std::int32_t bright[2] = {detail::rcm_meet_brightness(img, d, c0[0], c1[0], s == 0, o),
                                        detail::rcm_meet_brightness(img, d, c0[1], c1[1], s == 0, o)};
        if (bright[0] >= 0 || bright[1] >= 0) keep = bright[0] >= bright[1] ? 0 : 1;
      }
      const float worst_half = sigma[0] > sigma[1] ? sigma[0] : sigma[1];
      const float turn = std::fabs(c1[0] - c1[1]) / d.scale_px;  // px/px between the arms' lines
      const bool kinked = worst_half < 1e29f && d.residual_sigma_px > 2.0f * worst_half && turn > rcm_min_kink;
      if (!(d.residual_sigma_px > cfg_.max_residual_sigma_px || kinked)) continue;
      if (!(sigma[keep] <= cfg_.max_residual_sigma_px)) continue;
      refit_side(s, keep == 0 ? -1 : +1);
    }
    out.horizontal_centres = static_cast<std::uint16_t>(dd.horizontal.inliers);
    out.vertical_centres = static_cast<std::uint16_t>(dd.vertical.inliers);
    out.outliers_removed = static_cast<std::uint16_t>(
        dropped + (dd.horizontal.degree > 0 ? dd.horizontal.count - dd.horizontal.inliers : 0) +
        (dd.vertical.degree > 0 ? dd.vertical.count - dd.vertical.inliers : 0));
    if (singular_h || singular_v) {
      out.outcome = refine_outcome::fit_failed;
      return out;
    }
    if ((ok_h && dd.horizontal.residual_sigma_px > cfg_.max_residual_sigma_px) ||
        (ok_v && dd.vertical.residual_sigma_px > cfg_.max_residual_sigma_px)) {
      out.outcome = refine_outcome::fit_failed;
      return out;
    }
    if (!ok_h) {
      out.outcome = refine_outcome::too_few_horizontal;
      return out;
    }
    if (!ok_v) {
      out.outcome = refine_outcome::too_few_vertical;
      return out;
    }
    const rcm_strip_detail& H = dd.horizontal;  // v = H(u)
    const rcm_strip_detail& G = dd.vertical;    // u = G(v)
    // Newton on F = (H(u) - v, G(v) - u); exact in one step for two lines.
    float u = static_cast<float>(cand.u_px), v = static_cast<float>(cand.v_px);
    float hs = 0.0f, gs = 0.0f, det = -1.0f;
    for (int it = 0; it < 8; ++it) {
      hs = H.slope_at(u);
      gs = G.slope_at(v);
      det = hs * gs - 1.0f;
      const float dir = std::sqrt((1.0f + hs * hs) * (1.0f + gs * gs));
      if (!(std::fabs(det) >= rcm_min_crossing_sin * dir)) {
        out.outcome = refine_outcome::parallel_strips;
        return out;
      }
      const float f1 = H.value_at(u) - v, f2 = G.value_at(v) - u;
      // J = [[hs, -1], [-1, gs]], J^-1 = [[gs, 1], [1, hs]] / det.
      const float du = -(gs * f1 + f2) / det, dv = -(f1 + hs * f2) / det;
      u += du;
      v += dv;
      if (std::fabs(du) + std::fabs(dv) < 1e-4f) break;
    }
    const float cu = u - static_cast<float>(cand.u_px), cv = v - static_cast<float>(cand.v_px);
    if (!(cu * cu + cv * cv <= cfg_.max_move_px * cfg_.max_move_px)) {
      out.outcome = refine_outcome::moved_too_far;
      return out;
    }
    // Both strips light a true crossing, also where one of them is seen on one side only (its
    // other arm on another face or in shadow); a strip that ends short of the other (a
    // T-junction) leaves the intersection with the other strip's light alone. The test, for a
    // strip e whose inlier centres lie on one side only (the arms crossing_point::arms reports):
    // the intersection must be brighter than the strip c seen on both sides is next to it (3
    // strip sigmas + 1 px either way along c, past e's light), by
    // a quarter of e's own contrast on its arm (just outside the exclusion disc, over the
    // background between the arms). Near a silhouette the shading changes fast along an arm,
    // so c is sampled close. With both strips on one side only, the intersection must
    // outshine the brighter arm by a quarter of the dimmer one's contrast. A saturated
    // intersection passes. Brightness: 3 x 3 sums (rcm_brightness).
    const std::uint8_t arms_h = detail::rcm_arm_bits(H, along_minus_u, along_plus_u);
    const std::uint8_t arms_v = detail::rcm_arm_bits(G, along_minus_v, along_plus_v);
    const int side_h = detail::rcm_one_side(arms_h, along_minus_u, along_plus_u);
    const int side_v = detail::rcm_one_side(arms_v, along_minus_v, along_plus_v);
    if (side_h != 0 || side_v != 0) {
      const float b0 = static_cast<float>(detail::rcm_brightness(img, u, v));
      const float full = 9.0f * 0.95f * static_cast<float>(mask);
      const float reach = cfg_.exclusion_radius_px + 1.0f, near = 3.0f * cfg_.strip_sigma_px + 1.0f;
      // A strip's brightness on its centre line at `dist` from the intersection, on `side`
      // (0: the mean of both sides).
      const auto along_strip = [&](int s, int side, float dist) {
        const rcm_strip_detail& d = s == 0 ? H : G;
        const float at = s == 0 ? u : v;
        float sum = 0.0f;
        int n = 0;
        for (int k = -1; k <= 1; k += 2) {
          if (side != 0 && k != side) continue;
          const float p = at + static_cast<float>(k) * dist, q = d.value_at(p);
          sum += static_cast<float>(s == 0 ? detail::rcm_brightness(img, p, q) : detail::rcm_brightness(img, q, p));
          ++n;
        }
        return sum / static_cast<float>(n);
      };
      // The background: the darkest of the four points between the arms, `reach` from both.
      const float nh = 1.0f / std::sqrt(1.0f + hs * hs), ng = 1.0f / std::sqrt(1.0f + gs * gs);
      float bg = 1e30f;
      for (int k = 0; k < 4; ++k) {
        const float a1 = (k & 1) ? reach : -reach, a2 = (k & 2) ? reach : -reach;
        const float pu = u + a1 * nh + a2 * gs * ng, pv = v + a1 * hs * nh + a2 * ng;
        const float x = static_cast<float>(detail::rcm_brightness(img, pu, pv));
        bg = x < bg ? x : bg;
      }
      bool lit = b0 >= full;
      if (!lit && (side_h == 0 || side_v == 0)) {
        const int e = side_h != 0 ? 0 : 1;
        const float arm = along_strip(e, e == 0 ? side_h : side_v, reach);
        lit = b0 - along_strip(1 - e, 0, near) >= 0.25f * (arm - bg);
      } else if (!lit) {
        const float arm_h = along_strip(0, side_h, reach) - bg, arm_v = along_strip(1, side_v, reach) - bg;
        const float amax = arm_h > arm_v ? arm_h : arm_v, amin = arm_h > arm_v ? arm_v : arm_h;
        lit = b0 - bg >= amax + 0.25f * amin;
      }
      if (!lit) {
        out.outcome = refine_outcome::strip_ends;
        return out;
      }
    }
    hs = H.slope_at(u);
    gs = G.slope_at(v);
    det = hs * gs - 1.0f;
    // delta x = -J^-1 delta F with delta F = (delta H(u), delta G(v)), independent strips.
    const float vh = H.value_variance_at(u), vg = G.value_variance_at(v);
    const float a00 = gs / det, a01 = 1.0f / det, a10 = 1.0f / det, a11 = hs / det;
    out.u_px = u;
    out.v_px = v;
    out.cov_uu_px2 = a00 * a00 * vh + a01 * a01 * vg;
    out.cov_uv_px2 = a00 * a10 * vh + a01 * a11 * vg;
    out.cov_vv_px2 = a10 * a10 * vh + a11 * a11 * vg;
    out.horizontal_slope = hs;
    out.vertical_slope = gs;
    out.arms = static_cast<std::uint8_t>(arms_h | arms_v);
    out.outcome = refine_outcome::ok;
    return out;
  }

  /// Refines candidates[0..count) into out[0..count) (same order; each with its outcome).
  /// Returns invalid_argument when candidates or out is null with count > 0, out_capacity <
  /// count, or img is as refine() refuses (nothing written then); a candidate outside the image
  /// gets outcome too_few_horizontal with its candidate position. ok otherwise. ok_count, when
  /// not null, receives the number with outcome ok.
  template <typename Pixel>
  status refine_all(image_view<Pixel> img, const crossing_candidate* candidates, std::size_t count,
                    crossing_point* out, std::size_t out_capacity,
                    std::size_t* ok_count = nullptr) const noexcept {
    if (count > 0 && (candidates == nullptr || out == nullptr)) return status::invalid_argument;
    if (out_capacity < count) return status::invalid_argument;
    if (img.data() == nullptr || img.width_px() <= 0 || img.height_px() <= 0 || img.bit_depth() > 16)
      return status::invalid_argument;
    std::size_t good = 0;
    for (std::size_t i = 0; i < count; ++i) {
      const result<crossing_point> r = refine(img, candidates[i]);
      if (r) {
        out[i] = r.value();
      } else {
        out[i] = crossing_point{};
        out[i].u_px = static_cast<float>(candidates[i].u_px);
        out[i].v_px = static_cast<float>(candidates[i].v_px);
        out[i].candidate_u_px = candidates[i].u_px;
        out[i].candidate_v_px = candidates[i].v_px;
        out[i].outcome = refine_outcome::too_few_horizontal;
      }
      if (out[i].outcome == refine_outcome::ok) ++good;
    }
    if (ok_count != nullptr) *ok_count = good;
    return status::ok;
  }

 private:
  rcm_refiner(const rcm_config& cfg, const steger_kernels& kr, float sigma_s) noexcept
      : cfg_(cfg), kernels_(kr), sigma_s_(sigma_s) {}

  rcm_config cfg_;
  steger_kernels kernels_;
  float sigma_s_;
};

}  // namespace grid
}  // namespace ridgeline

#endif  // RIDGELINE_GRID_RCM_HPP
