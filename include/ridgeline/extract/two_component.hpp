// ridgeline: a stripe with a merged second line (the substrate's reflection seen through a
// transparent bead), resolved by fitting two profiles of the stripe's own width to one
// candidate region (issue 12, centre_estimator::two).
//
// The model. Along the line, a region that holds the stripe and a second line of the same
// width is
//     I(x) = F + A1 g(x - m1) + A2 g(x - m2),   g(u) = exp(-u^2 / (2 s^2)),
// with s the stripe's own spread, known (measured on the frame's single regions by
// stripe_width_tracker), and five unknowns: the centres m1, m2 (px), the heights A1, A2 (DN)
// and the floor F (DN). A pixel integrates the light over its footprint; a pixel-integrated
// Gaussian of std sigma is, to within 0.08 % of its height for sigma >= 1 px (0.005 % at 2 px),
// a point Gaussian of std sqrt(sigma^2 + 1/12), and that is the s the fit takes (what the
// single regions' second moment measures, once the floor's cut is undone: single_sigma_px). Least squares with equal weights is the maximum-likelihood fit under
// additive Gaussian noise, and its error comes close to the Cramer-Rao bound of this model
// (tests/extract/two_component_test.cpp measures it; docs/extraction.md has the tables).
//
// The fit. The start comes from the window's moments by the method of moments for two equal
// widths (Pearson's): with the excess spread E = Var - s_ref^2 and the skewness t = mu3 / E^1.5,
// the second component's share q solves t = (1 - 2q) / sqrt(q (1 - q)) and the separation is
// sqrt(E / (q (1 - q))); the heights and floor then come from linear least squares with the two
// centres fixed. Then at most two_component_max_iterations Gauss-Newton steps on all five
// parameters (5 x 5 normal equations, Cholesky), each centre step limited to s. Two lines must
// then be separated by more than the noise can blur, and (optionally) explain the pixels better
// than one line of free width. The outcome is a value (two_fit_outcome): two components, or one
// of the documented reasons to keep one.
//
// Arithmetic. Single-precision float: a Cortex-M4F (or M7, M33 with FPU) runs it in hardware.
// A Cortex-M0+ has no FPU and runs it in soft float (the compiler's libgcc routines), about 30
// to 80 cycles per float operation instead of 1 to 3, so a fit that takes about 10 k cycles on
// an M4F takes about 300 k on an M0+ (some 5 ms at 64 MHz; estimates from the operation count,
// not measured on hardware): there, leave centre == cog, or flag rarely. Cost per fit: one pass over the window's pixels per iteration (the Gaussians by
// a recurrence: three exp per component and iteration, two multiplies per pixel), 20
// multiply-adds per pixel for the normal equations, and one 5 x 5 Cholesky per iteration; no
// heap, no recursion, the window at most max_region_width_limit_px + 2 * 8 pixels.
#ifndef RIDGELINE_EXTRACT_TWO_COMPONENT_HPP
#define RIDGELINE_EXTRACT_TWO_COMPONENT_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/floor_cut_table.hpp"

namespace ridgeline {

/// The most Gauss-Newton steps of one fit (each one pass over the window).
inline constexpr int two_component_max_iterations = 8;
/// The widest window fit_two_components takes, px (the widest region and a margin of 8 each side).
inline constexpr std::int32_t two_component_max_window_px = max_region_width_limit_px + 16;

/// What fit_two_components found. Every outcome but `two` means: keep the region's one centre.
enum class two_fit_outcome : std::uint8_t {
  two = 0,         ///< two components, both heights > 0, separated by >= the minimum
  too_close,       ///< the centres converged closer than the minimum separation, or than the
                   ///< noise can resolve (one line)
  no_second,       ///< a height converged to <= 0 (no second line), or the moments gave no start
  no_convergence,  ///< the centres still moved after two_component_max_iterations steps
  one_line,        ///< one line of another width explains the pixels as well (min_gain_z)
  singular,        ///< the normal equations were singular (a component outside the window)
  outside,         ///< a centre left the window
  bad_input,       ///< an empty or too wide window, or a spread s <= 0
};

constexpr const char* to_string(two_fit_outcome o) noexcept {
  switch (o) {
    case two_fit_outcome::two: return "two";
    case two_fit_outcome::too_close: return "too_close";
    case two_fit_outcome::no_second: return "no_second";
    case two_fit_outcome::no_convergence: return "no_convergence";
    case two_fit_outcome::one_line: return "one_line";
    case two_fit_outcome::singular: return "singular";
    case two_fit_outcome::outside: return "outside";
    case two_fit_outcome::bad_input: return "bad_input";
  }
  return "unknown";
}

/// The result of fit_two_components. Centres in 1/256 px along the line (pixel centres at
/// integers), heights and floor in DN. Component 1 is the brighter (a1_dn >= a2_dn) whatever
/// the outcome; the values are the last iterate's (meaningful only for outcome two).
///
/// The fit computes in coordinates relative to its window's first pixel and adds that pixel in
/// integers, so the same pixels give the same centres wherever the window lies in the line
/// (the column stream's windows are cut from a ring of rows).
struct two_fit {
  subpixel m1{};         ///< the brighter component's centre
  subpixel m2{};         ///< the other's
  float a1_dn = 0.0f;    ///< the brighter component's height above the floor
  float a2_dn = 0.0f;    ///< the other's
  float floor_dn = 0.0f; ///< the fitted floor
  std::int32_t iterations = 0;  ///< Gauss-Newton steps taken
  two_fit_outcome outcome = two_fit_outcome::bad_input;

  constexpr bool resolved() const noexcept { return outcome == two_fit_outcome::two; }
};

/// Moments of a window's profile above its floor (linear weights I - T clamped at 0, T the
/// brighter of the window's two end pixels), for deciding which regions to fit and for the
/// fit's start.
struct region_shape {
  std::int32_t first_px = 0;  ///< the window's first pixel
  float mean_offset_px = 0.0f;  ///< centre of gravity, px from first_px
  float spread_px2 = 0.0f;  ///< second central moment, px^2
  float third_px3 = 0.0f;   ///< third central moment, px^3
  float fourth_px4 = 0.0f;  ///< fourth central moment, px^4
  float mass_dn = 0.0f;     ///< sum of the weights, DN px
  std::uint32_t floor_dn = 0;  ///< T
  std::uint32_t peak_dn = 0;   ///< the brightest pixel of the window
  std::uint32_t low_end_dn = 0;  ///< the dimmer of the window's two end pixels
  std::int32_t size_px = 0;    ///< the window's pixels
  /// The skewness mu3 / spread^1.5 (0 for a spread of 0).
  float skew() const noexcept {
    return spread_px2 > 0.0f ? third_px3 / (spread_px2 * std::sqrt(spread_px2)) : 0.0f;
  }
  /// The kurtosis mu4 / spread^2 (3 for an uncut Gaussian; 0 for a spread of 0).
  float kurtosis() const noexcept { return spread_px2 > 0.0f ? fourth_px4 / (spread_px2 * spread_px2) : 0.0f; }
};

/// The shape of window [first_px, last_px] of `line` (size_px pixels). Integer sums (64-bit),
/// float moments. False (out unchanged) for an empty window, one outside the line, one wider
/// than two_component_max_window_px, or one with nothing above its floor.
template <typename Pixel>
inline bool measure_region_shape(const Pixel* line, std::int32_t size_px, std::int32_t first_px,
                                 std::int32_t last_px, region_shape& out) noexcept {
  if (line == nullptr || first_px < 0 || last_px >= size_px || last_px < first_px ||
      last_px - first_px + 1 > two_component_max_window_px)
    return false;
  // The floor from the window's own end pixels: the column stream has no row beyond them yet.
  const std::uint32_t left = line[first_px], right = line[last_px];
  const std::uint32_t floor_dn = left > right ? left : right;
  // Coordinates about the window's middle keep the sums small: |k| <= 40, w < 2^16, n <= 80:
  // s4 < 40^4 * 2^16 * 80 < 2^44. Relative coordinates only (see two_fit).
  const std::int32_t mid = (last_px - first_px) / 2;
  std::int64_t s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  std::uint32_t peak = 0;
  for (std::int32_t x = first_px; x <= last_px; ++x) {
    const std::uint32_t v = line[x];
    peak = v > peak ? v : peak;
    if (v <= floor_dn) continue;
    const std::int64_t w = static_cast<std::int64_t>(v - floor_dn);
    const std::int64_t k = x - first_px - mid;
    s0 += w;
    s1 += w * k;
    s2 += w * k * k;
    s3 += w * k * k * k;
    s4 += w * k * k * k * k;
  }
  if (s0 == 0) return false;
  const float n = static_cast<float>(s0);
  const float e1 = static_cast<float>(s1) / n;
  const float e2 = static_cast<float>(s2) / n;
  const float e3 = static_cast<float>(s3) / n;
  out.first_px = first_px;
  out.mean_offset_px = static_cast<float>(mid) + e1;
  out.spread_px2 = e2 - e1 * e1;
  const float e4 = static_cast<float>(s4) / n;
  out.third_px3 = e3 - 3.0f * e1 * e2 + 2.0f * e1 * e1 * e1;
  out.fourth_px4 = e4 - 4.0f * e1 * e3 + 6.0f * e1 * e1 * e2 - 3.0f * e1 * e1 * e1 * e1;
  out.mass_dn = n;
  out.floor_dn = floor_dn;
  out.peak_dn = peak;
  out.low_end_dn = left < right ? left : right;
  out.size_px = last_px - first_px + 1;
  return true;
}

namespace detail {

// Factors the N x N symmetric positive definite a = L L^T in place (a's lower triangle becomes
// L). False when a pivot is not clearly positive (singular or indefinite).
template <int N>
inline bool cholesky_factor(float (&a)[N][N]) noexcept {
  for (int j = 0; j < N; ++j) {
    float d = a[j][j];
    for (int k = 0; k < j; ++k) d -= a[j][k] * a[j][k];
    if (!(d > 1e-6f * (a[j][j] > 0.0f ? a[j][j] : 1.0f)) || !(d > 0.0f)) return false;
    const float l = std::sqrt(d);
    a[j][j] = l;
    for (int i = j + 1; i < N; ++i) {
      float s = a[i][j];
      for (int k = 0; k < j; ++k) s -= a[i][k] * a[j][k];
      a[i][j] = s / l;
    }
  }
  return true;
}

// Solves L L^T x = b with the factor of cholesky_factor.
template <int N>
inline void cholesky_apply(const float (&l)[N][N], const float (&b)[N], float (&x)[N]) noexcept {
  float y[N];
  for (int i = 0; i < N; ++i) {
    float s = b[i];
    for (int k = 0; k < i; ++k) s -= l[i][k] * y[k];
    y[i] = s / l[i][i];
  }
  for (int i = N - 1; i >= 0; --i) {
    float s = y[i];
    for (int k = i + 1; k < N; ++k) s -= l[k][i] * x[k];
    x[i] = s / l[i][i];
  }
}

template <int N>
inline bool cholesky_solve(float (&a)[N][N], const float (&b)[N], float (&x)[N]) noexcept {
  if (!cholesky_factor<N>(a)) return false;
  cholesky_apply<N>(a, b, x);
  return true;
}

// g(x) = exp(-(x - m)^2 / (2 s^2)) for x = first .. first + n - 1 into out, by the recurrence
// g(x + 1) = g(x) r(x), r(x + 1) = r(x) c, c = exp(-1 / s^2), walked outwards from the pixel
// nearest m (so that nothing underflows before it is negligible): three exp per call.
inline void gaussian_row(float m, float inv_s2, std::int32_t first, std::int32_t n, float* out) noexcept {
  std::int32_t p = static_cast<std::int32_t>(std::floor(m + 0.5f)) - first;
  p = p < 0 ? 0 : (p >= n ? n - 1 : p);
  const float u = static_cast<float>(first + p) - m;
  const float c = std::exp(-inv_s2);
  out[p] = std::exp(-0.5f * u * u * inv_s2);
  // Upwards: r(x) = g(x + 1) / g(x) = exp(-(2u + 1) / (2 s^2)).
  float r = std::exp(-(u + 0.5f) * inv_s2);
  for (std::int32_t i = p + 1; i < n; ++i) {
    out[i] = out[i - 1] * r;
    r *= c;
  }
  // Downwards: g(x - 1) / g(x) = exp((2u - 1) / (2 s^2)) = 1 / r(x - 1), and it shrinks by c.
  float rd = std::exp((u - 0.5f) * inv_s2);
  for (std::int32_t i = p - 1; i >= 0; --i) {
    out[i] = out[i + 1] * rd;
    rd *= c;
  }
}

}  // namespace detail

namespace detail {

// The residual sum of squares of the best single line of free width over the window (pixels
// 0 .. n - 1 of `v`): I(x) = F + A exp(-(x - m)^2 / (2 w^2)), four parameters by at most
// two_component_max_iterations Gauss-Newton steps from the window's moments. A very large value
// when the steps fail (singular, or the line leaves the window): then it explains nothing.
template <typename Pixel>
inline float single_line_rss(const Pixel* v, std::int32_t n, const region_shape& shape, float* g) noexcept {
  float p[4] = {shape.mean_offset_px, static_cast<float>(shape.peak_dn) - static_cast<float>(shape.floor_dn),
                std::sqrt(shape.spread_px2 > 0.0f ? 1.08f * shape.spread_px2 : 1.0f),
                static_cast<float>(shape.floor_dn)};  // m, A, w, F
  constexpr float failed = 3.0e38f;
  float rss = failed;
  for (int it = 0; it <= two_component_max_iterations; ++it) {
    const float inv_w2 = 1.0f / (p[2] * p[2]);
    gaussian_row(p[0], inv_w2, 0, n, g);
    float a[4][4] = {}, b[4] = {}, dx[4] = {};
    float sum = 0.0f;
    for (std::int32_t i = 0; i < n; ++i) {
      const float u = static_cast<float>(i) - p[0];
      const float res = static_cast<float>(v[i]) - (p[3] + p[1] * g[i]);
      const float j[4] = {p[1] * g[i] * u * inv_w2, g[i], p[1] * g[i] * u * u * inv_w2 / p[2], 1.0f};
      sum += res * res;
      for (int r = 0; r < 4; ++r) {
        b[r] += j[r] * res;
        for (int c = 0; c <= r; ++c) a[r][c] += j[r] * j[c];
      }
    }
    rss = sum < rss ? sum : rss;  // the best iterate's
    if (it == two_component_max_iterations) break;
    for (int r = 0; r < 4; ++r)
      for (int c = r + 1; c < 4; ++c) a[r][c] = a[c][r];
    if (!cholesky_solve<4>(a, b, dx)) break;
    const float w = p[2];
    dx[0] = dx[0] > w ? w : (dx[0] < -w ? -w : dx[0]);
    dx[2] = dx[2] > 0.5f * w ? 0.5f * w : (dx[2] < -0.5f * w ? -0.5f * w : dx[2]);
    for (int k = 0; k < 4; ++k) p[k] += dx[k];
    if (!(p[0] >= 0.0f && p[0] <= static_cast<float>(n - 1) && p[2] > 0.25f)) break;
    if (std::fabs(dx[0]) < 1.0f / 512.0f && std::fabs(dx[2]) < 1.0f / 512.0f) {
      // One more pass gives the residuals at the converged parameters.
      const float inv = 1.0f / (p[2] * p[2]);
      gaussian_row(p[0], inv, 0, n, g);
      float s2 = 0.0f;
      for (std::int32_t i = 0; i < n; ++i) {
        const float res = static_cast<float>(v[i]) - (p[3] + p[1] * g[i]);
        s2 += res * res;
      }
      rss = s2 < rss ? s2 : rss;
      break;
    }
  }
  return rss;
}

}  // namespace detail

/// Fits I(x) = F + A1 g(x - m1) + A2 g(x - m2) (g a point Gaussian of std sigma_px, see the
/// header comment) to the pixels [first_px, last_px] of `line`, starting from the window's
/// moments (`shape`, as measure_region_shape gives them) and `single_spread_px2`, the same
/// moment of a lone stripe's region (the reference that the excess spread is measured against).
/// `min_separation_sigma` is the smallest |m1 - m2| / sigma_px that counts as two lines, and
/// `min_separation_z` the smallest |m1 - m2| in standard deviations of its own estimate (from
/// the residuals and the inverse normal matrix of the last step): two lines closer than the
/// noise can tell apart are one. `min_gain_z` > 0: two lines must also reduce the residual sum
/// of squares below that of the best single line of free width (four parameters, at most
/// two_component_max_iterations more steps) by more than min_gain_z^2 residual variances, or
/// the outcome is one_line (one line of another width than the stripe's, not two).
///
/// Outcomes (two_fit::outcome): two; too_close (|m1 - m2| < min_separation_sigma * sigma_px,
/// or < min_separation_z of its standard deviations);
/// no_second (a height <= 0, or no excess spread and no skew to start from); one_line (see
/// min_gain_z); no_convergence
/// (after two_component_max_iterations steps the centres still moved by more than 1/512 px);
/// singular; outside (a centre left the window by more than sigma_px); bad_input (an empty or
/// too wide window, a window outside the line, sigma_px not > 0). Bounded: at most
/// 2 two_component_max_iterations + 4 passes over the window.
template <typename Pixel>
inline two_fit fit_two_components(const Pixel* line, std::int32_t size_px, std::int32_t first_px,
                                  std::int32_t last_px, float sigma_px, const region_shape& shape,
                                  float single_spread_px2, float min_separation_sigma,
                                  float min_separation_z = 0.0f, float min_gain_z = 0.0f) noexcept {
  two_fit r;
  const std::int32_t n = last_px - first_px + 1;
  if (line == nullptr || first_px < 0 || last_px >= size_px || n < 5 || n > two_component_max_window_px ||
      !(sigma_px > 0.0f))
    return r;
  const float inv_s2 = 1.0f / (sigma_px * sigma_px);
  // The start (method of moments, equal widths).
  float excess = shape.spread_px2 - single_spread_px2;
  const float min_excess = 0.25f * single_spread_px2;
  if (!(excess > min_excess)) excess = min_excess;  // flagged for its skew alone: a small separation
  const float t = shape.third_px3 / (excess * std::sqrt(excess));
  const float h = 0.5f * (1.0f - std::fabs(t) / std::sqrt(4.0f + t * t));  // the minority's share
  const float q = t >= 0.0f ? h : 1.0f - h;  // the share of the component at +delta
  if (!(q > 0.0f && q < 1.0f)) {
    r.outcome = two_fit_outcome::no_second;
    return r;
  }
  float delta = std::sqrt(excess / (q * (1.0f - q)));
  const float max_delta = static_cast<float>(n);
  delta = delta > max_delta ? max_delta : delta;
  // Window coordinates: pixel first_px + i at i. The shape must be of this window.
  const float mean = shape.mean_offset_px + static_cast<float>(shape.first_px - first_px);
  region_shape shape_here = shape;
  shape_here.mean_offset_px = mean;
  float p[5] = {mean - q * delta, 0.0f, mean + (1.0f - q) * delta, 0.0f,
                static_cast<float>(shape.floor_dn)};  // m1, A1, m2, A2, F
  float g1[two_component_max_window_px], g2[two_component_max_window_px];

  // Heights and floor by linear least squares with the centres fixed.
  {
    detail::gaussian_row(p[0], inv_s2, 0, n, g1);
    detail::gaussian_row(p[2], inv_s2, 0, n, g2);
    float a[3][3] = {}, b[3] = {}, x[3] = {};
    for (std::int32_t i = 0; i < n; ++i) {
      const float v = static_cast<float>(line[first_px + i]);
      const float j[3] = {g1[i], g2[i], 1.0f};
      for (int u = 0; u < 3; ++u) {
        b[u] += j[u] * v;
        for (int w = 0; w <= u; ++w) a[u][w] += j[u] * j[w];
      }
    }
    for (int u = 0; u < 3; ++u)
      for (int w = u + 1; w < 3; ++w) a[u][w] = a[w][u];
    if (!detail::cholesky_solve<3>(a, b, x)) {
      r.outcome = two_fit_outcome::singular;
      return r;
    }
    p[1] = x[0];
    p[3] = x[1];
    p[4] = x[2];
  }

  const float lo = -sigma_px;
  const float hi = static_cast<float>(n - 1) + sigma_px;
  bool converged = false;
  float sep_var = 0.0f;  // the variance of m1 - m2 at the last step: s_res^2 e^T (J^T J)^-1 e
  for (int it = 0; it < two_component_max_iterations; ++it) {
    detail::gaussian_row(p[0], inv_s2, 0, n, g1);
    detail::gaussian_row(p[2], inv_s2, 0, n, g2);
    float a[5][5] = {}, b[5] = {}, dx[5] = {};
    float rss = 0.0f;
    for (std::int32_t i = 0; i < n; ++i) {
      const float x = static_cast<float>(i);
      const float v = static_cast<float>(line[first_px + i]);
      const float res = v - (p[4] + p[1] * g1[i] + p[3] * g2[i]);
      const float j[5] = {p[1] * g1[i] * (x - p[0]) * inv_s2, g1[i], p[3] * g2[i] * (x - p[2]) * inv_s2, g2[i],
                          1.0f};
      rss += res * res;
      for (int u = 0; u < 5; ++u) {
        b[u] += j[u] * res;
        for (int w = 0; w <= u; ++w) a[u][w] += j[u] * j[w];
      }
    }
    for (int u = 0; u < 5; ++u)
      for (int w = u + 1; w < 5; ++w) a[u][w] = a[w][u];
    r.iterations = it + 1;
    if (!detail::cholesky_factor<5>(a)) {
      r.outcome = two_fit_outcome::singular;
      break;
    }
    detail::cholesky_apply<5>(a, b, dx);
    {
      const float e[5] = {1.0f, 0.0f, -1.0f, 0.0f, 0.0f};
      float z[5] = {};
      detail::cholesky_apply<5>(a, e, z);
      sep_var = (z[0] - z[2]) * rss / static_cast<float>(n - 5);
    }
    // A centre moves by at most sigma per step (far from the optimum the linearisation is poor).
    for (int k : {0, 2}) dx[k] = dx[k] > sigma_px ? sigma_px : (dx[k] < -sigma_px ? -sigma_px : dx[k]);
    for (int k = 0; k < 5; ++k) p[k] += dx[k];
    if (!(p[0] >= lo && p[0] <= hi && p[2] >= lo && p[2] <= hi)) {
      r.outcome = two_fit_outcome::outside;
      break;
    }
    if (std::fabs(dx[0]) < 1.0f / 512.0f && std::fabs(dx[2]) < 1.0f / 512.0f) {
      converged = true;
      break;
    }
  }
  const bool first_brighter = p[1] >= p[3];
  const float m1 = first_brighter ? p[0] : p[2];
  const float m2 = first_brighter ? p[2] : p[0];
  auto q8 = [&](float rel) noexcept {
    const float c = rel < -64.0f ? -64.0f : (rel > 256.0f ? 256.0f : rel);  // finite, for the cast
    return subpixel::from_q8(first_px * subpixel::one_px_q8 + static_cast<std::int32_t>(std::floor(c * 256.0f + 0.5f)));
  };
  r.m1 = q8(m1 == m1 ? m1 : 0.0f);
  r.m2 = q8(m2 == m2 ? m2 : 0.0f);
  r.a1_dn = first_brighter ? p[1] : p[3];
  r.a2_dn = first_brighter ? p[3] : p[1];
  r.floor_dn = p[4];
  if (r.outcome == two_fit_outcome::singular || r.outcome == two_fit_outcome::outside) return r;
  if (!(r.a2_dn > 0.0f)) r.outcome = two_fit_outcome::no_second;
  else if (!(std::fabs(m1 - m2) >= min_separation_sigma * sigma_px) ||
           !((m1 - m2) * (m1 - m2) >= min_separation_z * min_separation_z * sep_var))
    r.outcome = two_fit_outcome::too_close;
  else if (!converged) r.outcome = two_fit_outcome::no_convergence;
  else r.outcome = two_fit_outcome::two;
  if (r.outcome != two_fit_outcome::two || !(min_gain_z > 0.0f)) return r;
  // Two lines of the stripe's width, or one line of another width (a wider reflection in a
  // region of its own, a defocused stretch)? Two must explain min_gain_z^2 residual variances
  // more than the best single line of free width.
  detail::gaussian_row(p[0], inv_s2, 0, n, g1);
  detail::gaussian_row(p[2], inv_s2, 0, n, g2);
  float rss2 = 0.0f;
  for (std::int32_t i = 0; i < n; ++i) {
    const float res = static_cast<float>(line[first_px + i]) - (p[4] + p[1] * g1[i] + p[3] * g2[i]);
    rss2 += res * res;
  }
  const float rss1 = detail::single_line_rss(line + first_px, n, shape_here, g1);
  const float var = rss2 / static_cast<float>(n - 5);
  if (!(rss1 - rss2 > min_gain_z * min_gain_z * var)) r.outcome = two_fit_outcome::one_line;
  return r;
}

namespace detail {
// Below this alpha^2 the cut leaves M0 under 1e-3 (M0 ~ (2/3) alpha^3, alpha 0.1145): a window
// that ends at its own centre of gravity, where neither function is taken as meaningful.
inline constexpr float floor_cut_min_u = 0.0131f;

// A table of floor_cut_table.hpp at u in [0, 64), by the cubic through its four nearest entries
// (Catmull-Rom).
inline float floor_cut_interpolate(const float (&table)[floor_cut_table_size], float u) noexcept {
  const float x = u * static_cast<float>(floor_cut_table_per_u);
  const auto k = static_cast<std::int32_t>(x);  // at most 64 per_u - 1: p[3] is the last entry
  const float t = x - static_cast<float>(k);
  const float* p = table + k;  // p[1] is the entry at u = k / per_u
  return p[1] + 0.5f * t * ((p[2] - p[0]) + t * ((2.0f * p[0] - 5.0f * p[1] + 4.0f * p[2] - p[3]) +
                                                 t * (3.0f * (p[1] - p[2]) + p[3] - p[0])));
}

// floor_cut_spread_ratio of alpha = sqrt(u): the same function without a square root.
inline float floor_cut_spread_ratio_u(float u) noexcept {
  if (!(u < 64.0f) || !(u >= floor_cut_min_u)) return 1.0f;
  const float r = floor_cut_interpolate(floor_cut_ratio_table, u);
  return r > 0.05f ? r : 0.05f;
}

// floor_cut_kurtosis of alpha = sqrt(u).
inline float floor_cut_kurtosis_u(float u) noexcept {
  if (!(u < 64.0f) || !(u >= floor_cut_min_u)) return 3.0f;
  return floor_cut_interpolate(floor_cut_kurtosis_table, u);
}
}  // namespace detail

/// The share of a Gaussian's second moment that survives measuring it above a floor at its own
/// level at +-alpha standard deviations (measure_region_shape's floor on a lone stripe): with
/// e = exp(-alpha^2 / 2) and M0 = sqrt(2 pi) erf(alpha / sqrt 2) - 2 alpha e,
///     spread / s^2 = 1 - (2/3) alpha^3 e / M0,
/// read from a table in alpha^2 (floor_cut_table.hpp, which gives the series it is computed by):
/// no exp or erf per region, within 1e-6 of the formula. 1 for alpha >= 8 (or NaN) and below
/// alpha 0.1145 (M0 under 1e-3: a degenerate window); at least 0.05; 0.92 at alpha 3, 0.99 at 4.
inline float floor_cut_spread_ratio(float alpha) noexcept {
  if (!(alpha < 8.0f)) return 1.0f;
  return detail::floor_cut_spread_ratio_u(alpha >= 0.0f ? alpha * alpha : 0.0f);
}

/// The kurtosis a Gaussian keeps measured above a floor at its own level at +-alpha standard
/// deviations (as floor_cut_spread_ratio): M4 M0 / M2^2 with, e = exp(-alpha^2 / 2) and
/// I0 = sqrt(2 pi) erf(alpha / sqrt 2), M0 = I0 - 2 alpha e, M2 = M0 - (2/3) alpha^3 e,
/// M4 = 3 I0 - (2 alpha^3 + 6 alpha) e - (2/5) alpha^5 e, read from a table as
/// floor_cut_spread_ratio (within 2e-6). 3 for alpha >= 8 (or NaN) and below alpha 0.1145;
/// 15/7 as alpha -> 0.
inline float floor_cut_kurtosis(float alpha) noexcept {
  if (!(alpha < 8.0f)) return 3.0f;
  return detail::floor_cut_kurtosis_u(alpha >= 0.0f ? alpha * alpha : 0.0f);
}

/// Where the floor of a window (`shape`) cuts a lone stripe of spread s_px centred at the
/// window's centre of gravity, in units of s: the nearer of the window's end (the floor is an
/// end pixel) and the level of the floor above the dimmer end, taken as the background (a
/// neighbour's tail can lift one end): alpha = min(cut / s, sqrt(2 ln((peak - low) / (T - low)))).
namespace detail {
// The two bounds of floor_cut_alpha: the distance to the nearer end (px), and the level's
// (squared, as floor_cut_u takes it).
inline float floor_cut_px(const region_shape& shape) noexcept {
  const float far_end = static_cast<float>(shape.size_px - 1) - shape.mean_offset_px;
  const float cut = shape.mean_offset_px < far_end ? shape.mean_offset_px : far_end;
  return cut > 0.0f ? cut : 0.0f;
}
// The level's bound squared, 2 ln((peak - low) / (T - low)); 64 (alpha 8) without one.
inline float floor_level_u(const region_shape& shape) noexcept {
  if (!(shape.floor_dn > shape.low_end_dn && shape.peak_dn > shape.floor_dn)) return 64.0f;
  return 2.0f * std::log(static_cast<float>(shape.peak_dn - shape.low_end_dn) /
                         static_cast<float>(shape.floor_dn - shape.low_end_dn));
}
// floor_cut_alpha squared, for a stripe of variance s2_px2.
inline float floor_cut_u(const region_shape& shape, float s2_px2) noexcept {
  const float cut = floor_cut_px(shape);
  const float u = cut * cut / s2_px2;
  const float level = floor_level_u(shape);
  return level < u ? level : u;
}
}  // namespace detail

inline float floor_cut_alpha(const region_shape& shape, float s_px) noexcept {
  return std::sqrt(detail::floor_cut_u(shape, s_px * s_px));
}

/// The spread (px^2) a lone stripe of spread s_px would show in a window like `shape`'s:
/// s^2 floor_cut_spread_ratio(floor_cut_alpha). The flag's and the fit's start's reference.
inline float single_spread_px2(const region_shape& shape, float s_px) noexcept {
  const float s2 = s_px * s_px;
  return s2 * detail::floor_cut_spread_ratio_u(detail::floor_cut_u(shape, s2));
}

/// The spread s (px) of the lone stripe whose window `shape` is: the spread with the floor's
/// cut undone, s^2 = spread / floor_cut_spread_ratio(alpha(s)), by four fixed-point steps (the
/// ratio changes slowly with s; a step that leaves s^2 as it was ends them, since every later one
/// would too: when the floor's level is the nearer bound, or the cut is past 8 s). 0 for a shape
/// without spread.
inline float single_sigma_px(const region_shape& shape) noexcept {
  if (!(shape.spread_px2 > 0.0f)) return 0.0f;
  const float cut = detail::floor_cut_px(shape), level = detail::floor_level_u(shape);
  const float cut2 = cut * cut;
  float s2 = shape.spread_px2;
  for (int k = 0; k < 4; ++k) {
    const float u = cut2 / s2;
    const float next = shape.spread_px2 / detail::floor_cut_spread_ratio_u(level < u ? level : u);
    if (next == s2) break;
    s2 = next;
  }
  return std::sqrt(s2);
}

/// The running measurement of the single stripe's width that centre_estimator::two needs: a
/// histogram of one frame's single-stripe widths (single_sigma_px of each line's brightest
/// region, when it is symmetric, unclipped and well above the noise: detail::width_sample),
/// whose median, latched by begin_frame(), is the width the next frame's fits use.
///
/// Why per frame and not a ring of the latest regions: the column stream finds a frame's
/// regions in another order (as rows arrive, across all columns) than the line extractor (one
/// column after the other); a histogram does not depend on the order, so both extractors fit
/// with the same width and give the same points. The stripe's width changes slowly from frame
/// to frame (focus, the surface), so one frame's delay costs little.
///
/// Which regions are samples (detail::width_sample): one per line, its brightest region, when
/// it is one line: it looks single against the width in use, or it was flagged (wider) and its
/// fit found one line of another width better than two of the width in use (a stripe wider
/// than the default, or after a change of focus, is so measured rather than flagged for ever).
/// Regions resolved into two never are, and a frame's median is taken only when its samples
/// come from at least half of the lines that offered one, so a frame whose lines mostly hold
/// merged pairs keeps the width in use.
///
/// Early: until a frame has contributed min_width_regions samples (so in the first frame after
/// reset(), which the extractors call when configure() changes centre or two, and in
/// reset_width()), the width in use is two_component_config::default_sigma_q8 (as a pixel-integrated
/// sigma: sqrt(sigma^2 + 1/12)). A frame with fewer keeps the width in use.
///
/// Fixed size (256 bins of 1/32 px up to 8 px, counts saturate at 65535); no heap.
class stripe_width_tracker {
 public:
  static constexpr int bins = 256;
  static constexpr float bin_px = 1.0f / 32.0f;

  /// Forgets every measurement and uses the configured default width.
  void reset(const two_component_config& c) noexcept {
    const float sigma = static_cast<float>(c.default_sigma_q8) / 256.0f;
    sigma_px_ = std::sqrt(sigma * sigma + 1.0f / 12.0f);
    min_regions_ = static_cast<std::uint32_t>(c.min_width_regions);
    measured_ = false;
    clear();
  }

  /// Ends the frame measured so far: when it had at least min_width_regions samples, and
  /// samples from at least half of the lines that offered one (offer(): the single lines are
  /// the majority, and their median is the single stripe's width), that median becomes the
  /// width in use. Then starts an empty frame.
  void begin_frame() noexcept {
    if (count_ >= min_regions_ && count_ > 0 && 2u * count_ >= offered_) {
      sigma_px_ = frame_median_px();
      measured_ = true;
    }
    clear();
  }

  /// Counts a line whose brightest region could have been a sample (bright enough, unclipped),
  /// whether it was one or not.
  void offer() noexcept { ++offered_; }

  /// Adds one line's single-stripe width, px (ignored unless > 0).
  void add(float sigma_px) noexcept {
    if (!(sigma_px > 0.0f)) return;
    const float f = sigma_px / bin_px;
    const int b = f >= static_cast<float>(bins - 1) ? bins - 1 : static_cast<int>(f);
    if (hist_[b] < 0xFFFFu) {
      ++hist_[b];
      ++count_;
    }
  }

  /// The std of the point Gaussian the fits of this frame use (sqrt(sigma^2 + 1/12) of the
  /// pixel-integrated profile), px.
  float sigma_px() const noexcept { return sigma_px_; }
  /// False while the default width is in use.
  bool measured() const noexcept { return measured_; }
  /// Samples added in the current frame.
  std::uint32_t frame_regions() const noexcept { return count_; }
  /// The median of the current frame's samples so far (linear within its bin), px; 0 when empty.
  float frame_median_px() const noexcept {
    if (count_ == 0) return 0.0f;
    const float half = 0.5f * static_cast<float>(count_);
    std::uint32_t below = 0;
    for (int b = 0; b < bins; ++b) {
      if (hist_[b] > 0 && static_cast<float>(below + hist_[b]) >= half)
        return bin_px * (static_cast<float>(b) + (half - static_cast<float>(below)) / static_cast<float>(hist_[b]));
      below += hist_[b];
    }
    return bin_px * bins;
  }

 private:
  void clear() noexcept {
    for (std::uint16_t& h : hist_) h = 0;
    count_ = 0;
    offered_ = 0;
  }

  std::uint16_t hist_[bins] = {};
  std::uint32_t count_ = 0;
  std::uint32_t offered_ = 0;
  std::uint32_t min_regions_ = 16;
  float sigma_px_ = 2.0207259f;
  bool measured_ = false;
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_TWO_COMPONENT_HPP
