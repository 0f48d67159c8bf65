// ridgeline: the centre of a stripe beside a one-sided halo (edge diffusion), by fitting the
// stripe and the halo together (issue 12, centre_estimator::robust).
//
// The model. Over a window along the line (the candidate region widened by
// halo_fit_margin_px each side, within the line),
//     I(x) = F + A g(x - c) + B t(x - c),   g(u) = exp(-u^2 / (2 s^2)),
//     t(u) = integral over the pixel [u - 1/2, u + 1/2] of exp(-side v / L) [side v > 0] dv
//          = L (exp(-max(d - 1/2, 0) / L) - exp(-(d + 1/2) / L)),  d = side u  (0 for d <= -1/2),
// a stripe of spread s and a one-sided exponential tail of decay L that starts at the stripe's
// centre c and runs towards `side` (+1: larger x). Six unknowns: c, s, L (nonlinear) and the
// heights A, B and the floor F (linear). The tail is integrated over the pixel exactly (its
// onset is a step at c, which a point sample would make a discontinuous function of c); the
// pixel-integrated Gaussian of std sigma is, to within 0.08 % of its height for sigma >= 1 px, a
// point Gaussian of s = sqrt(sigma^2 + 1/12) (see two_component.hpp), and s is free here.
// Least squares with equal weights: the maximum-likelihood fit under additive Gaussian noise.
//
// Why a model: the halo adds light on one flank only, so every estimator that reads the
// profile's shape at fixed levels (a centre of gravity, any crossing level from 30 to 70 %) is
// pulled towards it by the halo's level over the flank's slope, +0.29 to +0.36 px at a halo of
// 25 % with a 6 px decay beside a stripe of sigma 2 px (docs/extraction.md). A fit of the clean
// flank alone is unbiased on paper but extrapolates its centre (+0.17 px, 0.31 px RMS measured).
// Fitting both terms uses every pixel and leaves the tail's light to B.
//
// The fit. The window ends, on a side, at the valley before the first pixel that rises more
// than 1/8 of the stripe's height above the lowest pixel between it and the peak (a second line
// beside the stripe, which the tail would otherwise absorb). The start: c from the half-level
// crossing midpoint (region_half_level_centre), s from the crossing on the side away from the
// tail, L from the mean distance of the light beyond 2.5 s on the tail's side (an exponential
// is memoryless), the heights and floor by linear least squares. The side: that of the
// window's third moment about the start (a tail makes it positive towards itself). Then at
// most halo_fit_max_iterations Levenberg-Marquardt steps on all six parameters (6 x 6 normal
// equations with Marquardt's diagonal scaling, Cholesky; L held for the first
// halo_fit_frozen_decay_steps; a trust region of s / 2 on c and a factor of 2 on s and L), s in
// [halo_fit_min_spread_px, window], L in [halo_fit_min_decay_px, window], c in the window.
// The result replaces the half-level centre only when the tail is there: B > 0 and B over its
// standard error (linearised covariance) >= halo_fit_min_z, with the centre moved away from
// the tail by at most half the clean half-width (towards it by at most 1/4 px) and inside the
// region. A fit with B <= 0 (no halo on that side) is redone on the other side. Every other
// outcome (singular, A <= 0, an insignificant tail, a window under 6 pixels) keeps the
// half-level centre, which is unbiased on a symmetric stripe.
//
// Arithmetic. The fit works in the window's own coordinates, so the column stream (which
// passes a window of the column) and the line extractor (the whole line) compute the same.
// Single-precision float, like the two-component fit (two_component.hpp): a
// Cortex-M4F runs it in hardware; a Cortex-M0+ runs it in soft float, roughly 30 to 80 cycles per
// float operation (estimate, not measured on hardware), where it is best left off (centre cog).
// Per pass over the window: five exp (three for the Gaussian, two for the tail, both by
// recurrences) and 27 multiply-adds per pixel for the normal equations; at most
// 2 (halo_fit_max_iterations + 2) passes per region (measured 13 on lines like halo_glints',
// 20 on clean stripes; 6-9 us per region on x86-64, bench_extract_speed). No heap, no
// recursion, no exceptions; the window is at most halo_fit_max_window_px pixels.
#ifndef RIDGELINE_EXTRACT_HALO_FIT_HPP
#define RIDGELINE_EXTRACT_HALO_FIT_HPP

#include <cmath>
#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/centre_fit.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"
#include "ridgeline/extract/two_component.hpp"

namespace ridgeline {

/// Pixels each side of the candidate region that the halo fit adds (within the line): the tail
/// of the halo reaches beyond the region the gradient test draws.
inline constexpr std::int32_t halo_fit_margin_px = 6;
/// The least significance of the tail (its height over its standard error) for the fit's
/// centre to replace the half-level centre: below it the window holds no halo that the noise
/// cannot also explain, and the six-parameter fit would only add variance (a z of 3: the
/// conventional significance, not fitted to any scenario).
inline constexpr float halo_fit_min_z = 2.0f;
/// The most Levenberg-Marquardt steps of one side's fit (each one pass over the window).
inline constexpr int halo_fit_max_iterations = 16;
/// The first steps of a fit, which keep the decay L at its start (see fit_halo_side).
inline constexpr int halo_fit_frozen_decay_steps = 4;
/// The widest window region_halo_fit takes, px.
inline constexpr std::int32_t halo_fit_max_window_px = max_region_width_limit_px + 2 * halo_fit_margin_px;
/// The least spread s and decay L the fit allows, px (a narrower stripe is below a pixel: the
/// pixel model, not the fit, then decides).
inline constexpr float halo_fit_min_spread_px = 0.3f;
/// The least decay L the fit allows, px: a tail shorter than a pixel is a spike at the centre,
/// which the pixel cannot tell from the stripe itself.
inline constexpr float halo_fit_min_decay_px = 1.0f;

/// The outcome of one side's fit (detail of region_halo_fit, exposed for the tests).
struct halo_fit_result {
  bool ok = false;      ///< ended at a stripe (A > 0) with its centre strictly inside the window
  float centre_px = 0;  ///< c, px along the line
  float spread_px = 0;  ///< s, px (the point Gaussian's; sigma = sqrt(s^2 - 1/12) for a pixel-integrated one)
  float decay_px = 0;   ///< L, px
  float stripe_dn = 0;  ///< A, DN
  float halo_dn = 0;    ///< B, DN (the tail's height at its onset)
  float floor_dn = 0;   ///< F, DN
  float rss_dn2 = 0;    ///< the residual sum of squares, DN^2
  float halo_z = 0;     ///< B over its standard error (the tail's significance)
};

namespace detail {

// The model's value and its six derivatives (c, s, L, A, B, F) at pixel x.
struct halo_model_row {
  float value;
  float d[6];
};

// One pass over the window v[0 .. n-1] (pixels first .. first + n - 1) at parameters p = (c, s,
// L, A, B, F): the residual sum of squares, and the normal equations jtj (lower triangle and
// diagonal) and jtr of the linearised problem. g is scratch of n floats.
template <typename Pixel>
inline float halo_pass(const Pixel* v, std::int32_t first, std::int32_t n, int side, const float (&p)[6],
                       float* g, float (&jtj)[6][6], float (&jtr)[6]) noexcept {
  const float c = p[0], s = p[1], L = p[2], A = p[3], B = p[4], F = p[5];
  const float inv_s2 = 1.0f / (s * s), inv_L = 1.0f / L;
  gaussian_row(c, inv_s2, first, n, g);
  for (int i = 0; i < 6; ++i) {
    jtr[i] = 0.0f;
    for (int j = 0; j < 6; ++j) jtj[i][j] = 0.0f;
  }
  float rss = 0.0f;
  // The pixels in the order of d = side u (towards the tail), so that the tail's exponentials
  // follow by one recurrence: e0 of a pixel is e1 of the one before it, e1 shrinks by
  // q = exp(-1 / L) per pixel (two exp per pass, none per pixel).
  const float q = std::exp(-inv_L);
  bool onset = false;
  float e1_prev = 0.0f;
  for (std::int32_t k = 0; k < n; ++k) {
    const std::int32_t i = side > 0 ? k : n - 1 - k;
    const float u = static_cast<float>(first + i) - c;
    const float d = side > 0 ? u : -u;
    // The tail and its derivatives in d and L: t = L (e0 - e1), e0 = exp(-max(d - 1/2, 0) / L),
    // e1 = exp(-(d + 1/2) / L); dt/dd = -e0 [d > 1/2] + e1; dt/dL = e0 (1 + u0 / L) - e1 (1 + u1 / L)
    // with u0 = max(d - 1/2, 0), u1 = d + 1/2 (dd/dc = -side).
    float t = 0.0f, dt_dd = 0.0f, dt_dl = 0.0f;
    const float u1 = d + 0.5f;
    if (u1 > 0.0f) {
      const float u0 = d > 0.5f ? d - 0.5f : 0.0f;
      float e0 = 1.0f, e1 = 0.0f;
      if (!onset) {
        e0 = d > 0.5f ? std::exp(-u0 * inv_L) : 1.0f;  // d <= 1/2 unless c is at the window's end
        e1 = std::exp(-u1 * inv_L);
        onset = true;
      } else {
        e0 = e1_prev;
        e1 = e1_prev * q;
      }
      e1_prev = e1;
      t = L * (e0 - e1);
      dt_dd = (d > 0.5f ? -e0 : 0.0f) + e1;
      dt_dl = e0 * (1.0f + u0 * inv_L) - e1 * (1.0f + u1 * inv_L);
    }
    const float gi = g[i];
    const float r = static_cast<float>(v[i]) - (F + A * gi + B * t);
    rss += r * r;
    const float j[6] = {A * gi * u * inv_s2 + B * dt_dd * static_cast<float>(-side),
                        A * gi * u * u * inv_s2 / s,
                        B * dt_dl,
                        gi,
                        t,
                        1.0f};
    for (int a = 0; a < 6; ++a) {
      jtr[a] += j[a] * r;
      for (int b = 0; b <= a; ++b) jtj[a][b] += j[a] * j[b];
    }
  }
  return rss;
}

// The heights and floor (A, B, F) by linear least squares with c, s, L fixed (the fit's start).
// False when singular.
inline bool halo_linear_start(float (&p)[6], const float (&jtj)[6][6], const float (&jtr)[6]) noexcept {
  // At the current p, jtr = J^T (v - model); the linear part's normal matrix is jtj[3..5][3..5]
  // and its right-hand side J_lin^T v = jtr_lin + jtj_lin * (A, B, F).
  float a[3][3], b[3], x[3];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) a[i][k] = i >= k ? jtj[3 + i][3 + k] : jtj[3 + k][3 + i];
    b[i] = jtr[3 + i];
    for (int k = 0; k < 3; ++k) b[i] += a[i][k] * p[3 + k];
  }
  if (!cholesky_solve<3>(a, b, x)) return false;
  p[3] = x[0];
  p[4] = x[1];
  p[5] = x[2];
  return true;
}

}  // namespace detail

/// One side's fit of the halo model (see the header's comment) to window v[0 .. n-1], pixels
/// first .. first + n - 1 of the line, from centre start_px and spread start_spread_px, the
/// tail towards `side` (+1 larger x, -1 smaller). n <= halo_fit_max_window_px.
template <typename Pixel>
inline halo_fit_result fit_halo_side(const Pixel* v, std::int32_t first, std::int32_t n, int side, float start_px,
                                     float start_spread_px) noexcept {
  halo_fit_result res{};
  if (n < 6 || n > halo_fit_max_window_px || !(start_spread_px > 0.0f)) return res;
  float g[halo_fit_max_window_px];
  const float lo = static_cast<float>(first), hi = static_cast<float>(first + n - 1);
  const float max_len = static_cast<float>(n);
  // L's start: the exponential is memoryless, so the light beyond any point of the tail lies on
  // average L beyond it. The point: 2.5 s past the start's centre (the stripe is below 5 % of
  // its height there); the light over the window's lowest pixel. The window's end cuts the tail,
  // so this is low for a long tail; it only starts the fit.
  float vmin = static_cast<float>(v[0]);
  for (std::int32_t i = 1; i < n; ++i) vmin = static_cast<float>(v[i]) < vmin ? static_cast<float>(v[i]) : vmin;
  float mass = 0.0f, moment = 0.0f;
  for (std::int32_t i = 0; i < n; ++i) {
    const float d = static_cast<float>(side) * (static_cast<float>(first + i) - start_px) - 2.5f * start_spread_px;
    if (d <= 0.0f) continue;
    const float a = static_cast<float>(v[i]) - vmin;
    mass += a;
    moment += a * d;
  }
  float l0 = mass > 0.0f ? moment / mass + 0.5f : 2.0f * start_spread_px;
  l0 = l0 < halo_fit_min_decay_px ? halo_fit_min_decay_px : (l0 > max_len ? max_len : l0);
  float p[6] = {start_px, start_spread_px, l0, 0.0f, 0.0f, 0.0f};
  float jtj[6][6], jtr[6];
  float rss = detail::halo_pass(v, first, n, side, p, g, jtj, jtr);
  if (!detail::halo_linear_start(p, jtj, jtr)) return res;
  rss = detail::halo_pass(v, first, n, side, p, g, jtj, jtr);
  float lambda = 1e-3f;
  for (int it = 0; it < halo_fit_max_iterations; ++it) {
    float a[6][6], b[6], dx[6];
    for (int i = 0; i < 6; ++i) {
      b[i] = jtr[i];
      for (int k = 0; k <= i; ++k) a[i][k] = jtj[i][k];
      // Marquardt's scaling, and a floor under the diagonal for a parameter the data do not see
      // (L when B is 0).
      a[i][i] = jtj[i][i] * (1.0f + lambda) + 1e-6f;
    }
    // The first halo_fit_frozen_decay_steps steps keep L at its start: from a centre that is
    // still off (the start is pulled towards the halo), a free L first shrinks to explain the
    // asymmetry at the core and can end at halo_fit_min_decay_px (measured on noiseless draws).
    if (it < halo_fit_frozen_decay_steps) {
      for (int k = 0; k < 6; ++k) a[2][k] = a[k][2] = 0.0f;
      a[2][2] = 1.0f;
      b[2] = 0.0f;
    }
    for (int i = 0; i < 6; ++i)
      for (int k = i + 1; k < 6; ++k) a[i][k] = a[k][i];
    if (!detail::cholesky_solve<6>(a, b, dx)) {
      lambda *= 10.0f;
      if (lambda > 1e6f) break;
      continue;
    }
    // A trust region on the nonlinear parameters: c moves by at most s / 2, s and L by at most
    // a factor of 2 per step (a linearised step on L from a poor start can overshoot to a tail
    // narrower than a pixel, a spurious minimum); the linear ones follow the step as it is.
    const float max_dc = 0.5f * p[1];
    dx[0] = dx[0] > max_dc ? max_dc : (dx[0] < -max_dc ? -max_dc : dx[0]);
    for (int i = 1; i <= 2; ++i) dx[i] = dx[i] > p[i] ? p[i] : (dx[i] < -0.5f * p[i] ? -0.5f * p[i] : dx[i]);
    float q[6];
    for (int i = 0; i < 6; ++i) q[i] = p[i] + dx[i];
    // Bounds: c in the window, s in [min spread, window length], L in [min decay, window length].
    q[0] = q[0] < lo ? lo : (q[0] > hi ? hi : q[0]);
    q[1] = q[1] < halo_fit_min_spread_px ? halo_fit_min_spread_px : (q[1] > max_len ? max_len : q[1]);
    q[2] = q[2] < halo_fit_min_decay_px ? halo_fit_min_decay_px : (q[2] > max_len ? max_len : q[2]);
    float jtj_q[6][6], jtr_q[6];
    const float rss_q = detail::halo_pass(v, first, n, side, q, g, jtj_q, jtr_q);
    if (rss_q <= rss) {
      const float step_c = q[0] - p[0];
      for (int i = 0; i < 6; ++i) p[i] = q[i];
      for (int i = 0; i < 6; ++i) {
        jtr[i] = jtr_q[i];
        for (int k = 0; k <= i; ++k) jtj[i][k] = jtj_q[i][k];
      }
      rss = rss_q;
      lambda = lambda > 1e-6f ? lambda * 0.1f : lambda;
      if (std::fabs(step_c) < 1.0f / 1024.0f && it >= halo_fit_frozen_decay_steps) {
        break;
      }
    } else {
      lambda *= 10.0f;
      if (lambda > 1e6f) {
        break;  // no step lowers the residual: p is the minimum to float precision
      }
    }
  }
  // The tail's significance: B over its standard error, sqrt(rss / (n - 6) [(J^T J)^-1]_BB)
  // (the linearised covariance at the minimum, the noise level estimated from the residual).
  {
    float a[6][6], e[6] = {0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}, col[6];
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k <= i; ++k) a[i][k] = a[k][i] = jtj[i][k];
    if (detail::cholesky_solve<6>(a, e, col) && col[4] > 0.0f && rss > 0.0f) {
      const float var_b = col[4] * rss / static_cast<float>(n - 6);
      res.halo_z = p[4] / std::sqrt(var_b);
    } else {
      res.halo_z = rss > 0.0f ? 0.0f : 1e30f;  // singular: no tail to speak of; exact: certain
    }
  }
  res.centre_px = p[0];
  res.spread_px = p[1];
  res.decay_px = p[2];
  res.stripe_dn = p[3];
  res.halo_dn = p[4];
  res.floor_dn = p[5];
  res.rss_dn2 = rss;
  res.ok = p[3] > 0.0f && p[0] > lo && p[0] < hi;
  return res;
}

/// The centre of region [first_px, last_px] beside a one-sided halo (centre_estimator::robust):
/// the stripe-plus-tail fit of the header's comment over the region widened by
/// halo_fit_margin_px each side (within the line), from the half-level crossing midpoint
/// (region_half_level_centre). Regions with no halo (the tail's height <= 0 on both sides, or
/// below halo_fit_min_z standard errors), fits that fail or move the centre beyond the bounds of
/// the header's comment, and regions without a window of 6 pixels keep the half-level centre
/// (unbiased on a symmetric stripe); saturated
/// regions (the brightest pixel at or above `saturation_dn`) keep region_centroid's flank
/// midpoint (via region_half_level_centre). Returns false (out unchanged) when the region has no
/// structure above its floor; `*peak_out` as region_centroid.
template <typename Pixel>
inline bool region_halo_fit(const Pixel* line, std::int32_t line_size_px, std::int32_t first_px, std::int32_t last_px,
                            density_weight<Pixel> weight, std::uint32_t saturation_dn, subpixel& out,
                            std::uint32_t* peak_out = nullptr) noexcept {
  std::int32_t crossings_q8[2] = {0, 0};
  bool crossed = false;
  if (!region_half_level_centre(line, line_size_px, first_px, last_px, weight, saturation_dn, out, peak_out,
                                crossings_q8, &crossed))
    return false;
  if (!crossed) return true;  // saturated (or no level): region_centroid's centre stands
  const std::int32_t left_q8 = crossings_q8[0], right_q8 = crossings_q8[1];
  std::int32_t w_first = first_px - halo_fit_margin_px > 0 ? first_px - halo_fit_margin_px : 0;
  std::int32_t w_last =
      last_px + halo_fit_margin_px < line_size_px - 1 ? last_px + halo_fit_margin_px : line_size_px - 1;
  // A halo falls monotonically away from the stripe: where a pixel rises more than 1/8 of the
  // stripe's height above the lowest pixel between it and the brightest, the window ends, on
  // that side, at that lowest pixel (the valley before a second line, such as a reflection
  // beside the stripe, or a glint, which the model would take for the tail).
  {
    const std::int32_t p = detail::brightest_px(line, first_px, last_px);
    const std::uint32_t fl = detail::region_floor_dn(line, line_size_px, first_px, last_px);
    const std::uint32_t rise_dn = line[p] > fl ? (line[p] - fl) / 8u : 0u;
    std::uint32_t run = line[p];
    std::int32_t at = p;
    for (std::int32_t x = p - 1; x >= w_first; --x) {
      if (line[x] > run + rise_dn) {
        w_first = at;
        break;
      }
      if (line[x] < run) run = line[x], at = x;
    }
    run = line[p];
    at = p;
    for (std::int32_t x = p + 1; x <= w_last; ++x) {
      if (line[x] > run + rise_dn) {
        w_last = at;
        break;
      }
      if (line[x] < run) run = line[x], at = x;
    }
  }
  const std::int32_t n = w_last - w_first + 1;
  if (n < 6 || n > halo_fit_max_window_px) return true;
  const Pixel* v = line + w_first;
  // The fit works in the window's own coordinates (pixel 0 = w_first), so that the same pixels
  // give the same float arithmetic wherever the window lies (the column stream passes a window
  // of the column, the line extractor the whole line).
  const float c0 = static_cast<float>(out.q8 - w_first * subpixel::one_px_q8) / 256.0f;
  // The side: the sign of the window's third moment about c0 over its lowest pixel.
  std::uint32_t vmin = v[0];
  for (std::int32_t i = 1; i < n; ++i) vmin = v[i] < vmin ? v[i] : vmin;
  float m3 = 0.0f;
  for (std::int32_t i = 0; i < n; ++i) {
    const float u = static_cast<float>(i) - c0;
    m3 += static_cast<float>(v[i] - vmin) * u * u * u;
  }
  const int side = m3 >= 0.0f ? 1 : -1;
  // s from the crossing away from the tail: the half-level half-width is s sqrt(2 ln 2).
  constexpr float half_width_per_spread = 1.1774100225154747f;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int sd = attempt == 0 ? side : -side;
    const float clean_half_q8 = sd > 0 ? static_cast<float>(out.q8 - left_q8) : static_cast<float>(right_q8 - out.q8);
    float s0 = clean_half_q8 / (256.0f * half_width_per_spread);
    s0 = s0 < 0.5f ? 0.5f : s0;
    const halo_fit_result f = fit_halo_side(v, 0, n, sd, c0, s0);
    if (!f.ok || !(f.halo_dn > 0.0f)) continue;
    if (f.halo_z < halo_fit_min_z) return true;  // a tail the noise explains: no halo to remove
    if (f.centre_px < static_cast<float>(first_px - w_first) || f.centre_px > static_cast<float>(last_px - w_first))
      return true;
    // A halo pulls the half-level centre towards itself by less than half the clean flank's
    // half-width (measured at most +0.5 px for halos up to 40 % beside sigma 1-3 px); a fit that
    // moves it further, or towards the tail by more than 1/4 px, has explained something else
    // (speckle on the flanks, a glint in the window): the half-level centre stands.
    const float moved_px = static_cast<float>(sd) * (f.centre_px - c0);
    if (moved_px > 0.25f || -moved_px > 0.5f * clean_half_q8 / 256.0f) return true;
    out = subpixel::from_q8(static_cast<std::int32_t>(std::lround(f.centre_px * 256.0f)) + w_first * subpixel::one_px_q8);
    return true;
  }
  return true;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_HALO_FIT_HPP
