// ridgeline: correction of the secondary reflection of a transparent part on a planar substrate,
// per frame, after extraction: on the points and the region records (region_record.hpp) that
// the extractor made while it had the pixels (frame_extractor::extract with records,
// column_stream_extractor::finish with records). It reads no pixels itself.
//
// The reflection. Light of the laser sheet that enters a transparent adhesive lights the
// substrate under it; the camera sees that spot through the adhesive. The spot lies in the
// laser plane on the substrate, so its image lies on the image of the substrate's stripe: where
// the stripe would be without the part (the "ground line"). Close to the part's edges (low
// heights) it merges with the stripe into one candidate region, which equation 7 cannot split,
// and its light pulls the centre of gravity towards the ground line: a height error of up to
// the full distance between them times the reflection's share of the light.
//
// The correction (method of moments for a mixture of two equal-width profiles, one of known
// position). Along the line, a region that holds the stripe at m and the reflection at the
// ground line g, both with the stripe's spread s^2, has, with linear weights (I - T) and the
// reflection's share q of the light:
//     C   = (1 - q) m + q g                       (centre of gravity)
//     Var = s^2 + q (1 - q) (m - g)^2             (spread about C)
// so that, with D = C - g = (1 - q)(m - g):
//     m = C + (Var - s^2) / D.
// s^2 is measured in the same frame on the ground points (those on the ground line), times
// (1 + f slope^2) for a stripe that crosses the line obliquely (its profile along the line is
// wider by 1 / cos for f = 1; more where a part's rim bends it, hence f = 1.5 by default, and
// no correction at all beyond max_slope_q8); the moments are taken over the candidate region
// widened by moment_margin_px (the gradient test's region cuts the reflection's outer tail),
// and q is refined once in the widths' mix (the reflection is flat, the stripe sloped). The
// ground line is a robust straight-line fit to the frame's points,
// refined at each point by interpolating the residuals of the nearest ground points on either
// side (lens distortion bends it a little). The correction is applied only where the region
// spans the ground line (the reflection is inside it), the point lies at least min_offset_q8
// from the ground line on the part's side, and Var exceeds the stripe's own spread; it is
// limited to |D| (a reflection share of at most one half).
//
// Beyond the moments' range (a reflection carrying more than fit_above_share_permille of the
// light, default 0.4: the moments stop at one half) reflection_method::fit takes over: the
// region's pixels against two profiles of the ground's spread, the reflection's on the ground
// line, the stripe's position searched and both amplitudes solved by least squares
// (detail::fit_merged_pair, single precision). The fit also takes a region that ends short of
// the ground line but whose widened span comes within two ground sigmas of it (a dim stripe
// beside a faint reflection: the gradient test cuts them apart, the reflection's tail still
// pulls the centre, 0.03 .. 0.24 px in reflection_test.cpp): there the floor the record
// subtracts holds that tail too, so a constant joins the two profiles in the least squares.
//
// What it assumes: the substrate is a plane (or bends slowly across the frame) and is the
// ground line's only support; the stripe's profile has the same width on the part as on the
// substrate, up to the slope factor; one reflection per region. Measured on the scan simulator
// at the profiler-resolution scene (bench_volume): see docs/volume.md.
//
// Integer only (64-bit sums) but for the fit (single-precision float, std::exp: an M4F has the
// FPU, an M0+ runs it in soft float); no heap; four passes over the points to fit the line, one for the
// ground's spread and one to correct (the nearest ground points tracked as it goes): O(lines +
// pixels of the fitted regions) per frame. The fit needs the records' pixels: records without
// them (a MaxSamples smaller than the span) leave such a point alone (reflection_stats::unfitted_points).
#ifndef RIDGELINE_EXTRACT_REFLECTION_HPP
#define RIDGELINE_EXTRACT_REFLECTION_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/enum_names.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/baseline_math.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/region_record.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {

/// Where the substrate's reflection lies relative to a part's stripe along the line: the side
/// of larger or smaller x. For a camera looking down at a part on a substrate, it is the side
/// to which the stripe moves when the height falls.
enum class reflection_side : std::uint8_t {
  none = 0,  ///< no correction
  after,     ///< the ground line has larger x than the part's stripe
  before,    ///< the ground line has smaller x
  /// From the sensor's geometry: the end of the line opposite calib::rising_end. Resolved by
  /// scan_volume::begin (reflection_side_for); correct_reflection itself refuses it.
  automatic,
};

/// The reflection's side for a sensor whose stripe rises towards `rising` (calib::rising_end):
/// the substrate lies on the other end.
constexpr reflection_side reflection_side_for(line_end rising) noexcept {
  return rising == line_end::low_x ? reflection_side::after : reflection_side::before;
}

/// How a merged region's stripe centre is recovered.
enum class reflection_method : std::uint8_t {
  /// Least squares over the region's pixels of two profiles of the ground's measured width,
  /// the reflection's fixed on the ground line: the stripe's position by a search with both
  /// amplitudes solved at each step (works for any share of the reflection). Default.
  fit = 0,
  /// The method of moments (header comment): integer only; limited to a reflection share of
  /// one half.
  moments,
};

constexpr const char* to_string(reflection_side s) noexcept {
  switch (s) {
    case reflection_side::none: return "none";
    case reflection_side::after: return "after";
    case reflection_side::before: return "before";
    case reflection_side::automatic: return "auto";
  }
  return "unknown";
}

/// The side named `name` ("none", "after", "before", "auto", as to_string writes them) into `out`;
/// false (out unchanged) for any other text or null.
constexpr bool reflection_side_from_string(const char* name, reflection_side& out) noexcept {
  return enum_from_string(name, reflection_side::automatic, out);
}

/// The largest frame correct_reflection takes, lines and pixels per line (its 64-bit sums are
/// proven for this; records are made on lines of at most max_record_line_px, the same).
inline constexpr std::int32_t max_reflection_lines = 8192;
static_assert(max_record_line_px == max_reflection_lines, "the records' line length is the correction's");

/// Settings of correct_reflection.
struct reflection_config {
  reflection_side side = reflection_side::none;
  /// Points within this distance of the fitted ground line are ground, 1/256 px, >= 1.
  std::int32_t ground_tolerance_q8 = 77;  // 0.3 px
  /// Points nearer the ground line than this are left alone (the two profiles coincide and the
  /// division by D is noise), 1/256 px, >= 1.
  std::int32_t min_offset_q8 = 128;  // 0.5 px
  /// How far along the frame the nearest ground points are looked for on either side, lines,
  /// 1..65535; beyond it the fitted line alone is the ground line.
  std::int32_t max_bridge_lines = 512;
  /// The fewest ground points a frame needs for a correction, >= 2.
  std::int32_t min_ground_points = 16;
  /// Pixels added on each side of a candidate region for its moments, 0..8 (the records must be
  /// made with this margin: region_record::margin_px): equation 7's region
  /// ends where the intensity stops falling by K per pixel, which cuts a merged reflection's
  /// outer tail and so its share of the spread (measured on the scan simulator: the correction
  /// left +0.13..0.16 px of the bias at 3-5 px from the ground line with 0, within +-0.06 px with
  /// 2, more noise with 4).
  std::int32_t moment_margin_px = 2;
  /// Points where the stripe crosses the line more steeply than this are left alone, 1/256 px
  /// per line, 0..4096: on a part's steep rim the stripe's own profile along the line widens
  /// more than the slope factor says (curvature, blur along the stripe) and would pass for a
  /// reflection.
  std::int32_t max_slope_q8 = 256;  // 1 px per line
  /// The stripe's own spread along the line is taken as s^2 (1 + f slope^2) with f this / 1000,
  /// 1000..4000: 1000 is a straight stripe's exact widening (1 / cos^2); a part's rim bends the
  /// stripe, which widens it more (measured on the scan simulator: with 1000, reflection-free
  /// scans gain +0.15..0.2 % of volume from rims taken for reflections; 1500 keeps most of the
  /// correction and halves that).
  std::int32_t slope_factor_permille = 1500;
  /// How a merged region is resolved.
  reflection_method method = reflection_method::fit;
  /// fit: a reflection fitted weaker than this share of the stripe's amplitude is taken as
  /// none and the point left alone (a region that spans the ground line without a reflection:
  /// an opaque part's rim), per-mille, 0..1000.
  std::int32_t min_reflection_share_permille = 60;
  /// fit: regions whose moments give a reflection share below this keep the moments' centre
  /// (they are exact there and cheaper); the fit takes the rest, per-mille, 0..1000.
  std::int32_t fit_above_share_permille = 400;
};

/// Checks every field against its documented range.
constexpr status validate(const reflection_config& c) noexcept {
  const bool ok = static_cast<std::uint8_t>(c.side) <= static_cast<std::uint8_t>(reflection_side::before) &&
                  static_cast<std::uint8_t>(c.method) <= static_cast<std::uint8_t>(reflection_method::moments) &&
                  c.min_reflection_share_permille >= 0 && c.min_reflection_share_permille <= 1000 &&
                  c.fit_above_share_permille >= 0 && c.fit_above_share_permille <= 1000 &&
                  c.ground_tolerance_q8 >= 1 && c.min_offset_q8 >= 1 && c.max_bridge_lines >= 1 &&
                  c.max_bridge_lines <= 65535 && c.min_ground_points >= 2 &&
                  c.moment_margin_px >= 0 && c.moment_margin_px <= max_region_margin_px && c.max_slope_q8 >= 0 &&
                  c.max_slope_q8 <= 4096 && c.slope_factor_permille >= 1000 && c.slope_factor_permille <= 4000;
  return ok ? status::ok : status::invalid_argument;
}

/// What correct_reflection did to one frame.
struct reflection_stats {
  std::uint32_t measured_points = 0;  ///< points with source measured
  std::uint32_t ground_points = 0;    ///< of them on the ground line
  std::uint32_t corrected_points = 0;
  std::int32_t ground_spread_q8 = 0;  ///< the stripe's spread s^2 on the ground, 1/256 px^2
  /// Points the fit would have taken whose record holds no pixels (left alone).
  std::uint32_t unfitted_points = 0;
  bool ground_found = false;          ///< false: too few ground points; nothing corrected
};

namespace detail {

// The fit of reflection_method::fit over the n pixels y_dn of positions b .. b + n - 1 (floor
// subtracted; with free_offset a constant is fitted too, for a floor that is not the
// background; the grid only over offsets from_t_px .. to_t_px from g where given): the
// stripe's centre m on the part's side of g (sign +1: m > g), profiles exp(-(x - c)^2 / (2 s^2))
// with s^2 = var_m (stripe) and var_g (reflection), both amplitudes solved by linear least
// squares at each m (the reflection's clamped at >= 0). A grid of 1/4 px from g to the span's
// end, then three parabolic refinements of the best step. Single precision: the largest span
// is 80 px, sums of 80 squares of <= 65535 DN fit a float's range; the result is needed to
// about 1/256 px of a few-pixel offset. False when no m gives a positive stripe amplitude;
// else m (px) and the reflection's share A2 / A1.
inline bool fit_merged_pair(const std::uint16_t* y_dn, std::int32_t b, std::int32_t n, float floor_dn, float g_px,
                            float var_m, float var_g, int sign, float& m_px, float& share,
                            float* cost_out = nullptr, bool free_offset = false, float from_t_px = 0.0f,
                            float to_t_px = 1e30f) noexcept {
  constexpr std::int32_t cap = static_cast<std::int32_t>(region_record_full_samples);
  float y[cap];
  float eg[cap];  // the reflection's profile: fixed
  const std::int32_t d = b + n - 1;
  if (n < 3 || n > cap || !(var_m > 0.0f) || !(var_g > 0.0f)) return false;
  for (std::int32_t k = 0; k < n; ++k) {
    y[k] = static_cast<float>(y_dn[k]) - floor_dn;
    const float u = static_cast<float>(b + k) - g_px;
    eg[k] = std::exp(-u * u / (2.0f * var_g));
  }
  float gg = 0.0f, yg = 0.0f, yy = 0.0f, g1 = 0.0f, y1 = 0.0f;
  for (std::int32_t k = 0; k < n; ++k) {
    gg += eg[k] * eg[k];
    yg += y[k] * eg[k];
    yy += y[k] * y[k];
    g1 += eg[k];
    y1 += y[k];
  }
  // Residual sum of squares at stripe centre m (yy - the projection), with the amplitudes.
  // The stripe's profile at m by the Gaussian's recurrence from the sample nearest m outwards,
  // e(u + 1) = e(u) exp(-(2u + 1) / 2 var) with that ratio shrinking by exp(-1 / var) a sample:
  // three exponentials a profile instead of one a sample (the fit's cost; within 1e-5 of
  // std::exp per sample over a record's 80).
  const float shrink = std::exp(-1.0f / var_m);
  float em[cap];
  auto cost = [&](float m, float& a1, float& a2) noexcept {
    std::int32_t k0 = static_cast<std::int32_t>(std::floor(m - static_cast<float>(b) + 0.5f));
    k0 = k0 < 0 ? 0 : (k0 > n - 1 ? n - 1 : k0);
    const float u0 = static_cast<float>(b + k0) - m;
    em[k0] = std::exp(-u0 * u0 / (2.0f * var_m));
    float e = em[k0], r = std::exp(-(2.0f * u0 + 1.0f) / (2.0f * var_m));
    for (std::int32_t k = k0 + 1; k < n; ++k) {
      e *= r;
      r *= shrink;
      em[k] = e;
    }
    e = em[k0];
    r = std::exp((2.0f * u0 - 1.0f) / (2.0f * var_m));
    for (std::int32_t k = k0 - 1; k >= 0; --k) {
      e *= r;
      r *= shrink;
      em[k] = e;
    }
    float mm = 0.0f, mg = 0.0f, ym = 0.0f, m1 = 0.0f;
    for (std::int32_t k = 0; k < n; ++k) {
      mm += em[k] * em[k];
      mg += em[k] * eg[k];
      ym += y[k] * em[k];
      m1 += em[k];
    }
    if (free_offset) {
      // a1 e + a2 eg + c (the floor under a span that ends short of the reflection holds its
      // tail): the 3 x 3 normal equations by Cramer's rule.
      const float nn = static_cast<float>(n);
      const float M[3][3] = {{mm, mg, m1}, {mg, gg, g1}, {m1, g1, nn}};
      const float rhs[3] = {ym, yg, y1};
      const auto det3 = [](const float (&A)[3][3]) noexcept {
        return A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
               A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
      };
      const float dm = det3(M);
      a1 = 0.0f;
      a2 = 0.0f;
      float c0 = 0.0f;
      if (dm > 1e-7f * mm * gg * nn) {
        float sol[3];
        for (int j = 0; j < 3; ++j) {
          float A[3][3];
          for (int r = 0; r < 3; ++r)
            for (int q = 0; q < 3; ++q) A[r][q] = q == j ? rhs[r] : M[r][q];
          sol[j] = det3(A) / dm;
        }
        a1 = sol[0];
        a2 = sol[1];
        c0 = sol[2];
      }
      if (!(a2 > 0.0f)) {  // no reflection: the stripe alone and the offset
        a2 = 0.0f;
        const float d2 = mm * nn - m1 * m1;
        a1 = d2 > 1e-7f * mm * nn ? (ym * nn - y1 * m1) / d2 : 0.0f;
        c0 = d2 > 1e-7f * mm * nn ? (mm * y1 - m1 * ym) / d2 : 0.0f;
      }
      if (!(a1 > 0.0f)) return yy;
      return yy - 2.0f * (a1 * ym + a2 * yg + c0 * y1) + a1 * a1 * mm + a2 * a2 * gg + c0 * c0 * nn +
             2.0f * (a1 * a2 * mg + a1 * c0 * m1 + a2 * c0 * g1);
    }
    const float det = mm * gg - mg * mg;
    a1 = 0.0f;
    a2 = 0.0f;
    if (det > 1e-6f * mm * gg) {
      a1 = (ym * gg - yg * mg) / det;
      a2 = (yg * mm - ym * mg) / det;
    }
    if (!(a2 > 0.0f)) {  // no reflection: the stripe alone
      a2 = 0.0f;
      a1 = mm > 0.0f ? ym / mm : 0.0f;
    }
    if (!(a1 > 0.0f)) return yy;
    // |y - a1 e - a2 eg|^2 expanded.
    return yy - 2.0f * (a1 * ym + a2 * yg) + a1 * a1 * mm + 2.0f * a1 * a2 * mg + a2 * a2 * gg;
  };
  const float end_px = sign > 0 ? static_cast<float>(d) : static_cast<float>(b);
  const float span_px = (end_px - g_px) * static_cast<float>(sign);
  if (!(span_px > 0.25f)) return false;
  const std::int32_t steps = static_cast<std::int32_t>(span_px * 4.0f);
  float best_c = 0.0f, best_t = -1.0f, a1 = 0.0f, a2 = 0.0f;
  float best_a1 = 0.0f, best_a2 = 0.0f;  // the amplitudes at best_t
  // The grid's steps k / 4 px within [from_t_px, to_t_px] (all of 1 .. steps by default).
  const std::int32_t k_first = from_t_px > 0.25f ? static_cast<std::int32_t>(std::ceil(from_t_px * 4.0f)) : 1;
  const std::int32_t k_last = to_t_px < 0.25f * static_cast<float>(steps) ? static_cast<std::int32_t>(std::floor(to_t_px * 4.0f)) : steps;
  // The costs at the best step's neighbours on the grid, for the first parabola (the same t,
  // so the same values as evaluating them again: 0.25 k - 0.25 is exact in a float).
  float prev_c = 0.0f, best_left = 0.0f, best_right = 0.0f;
  std::int32_t best_k = -1;
  for (std::int32_t k = k_first; k <= k_last; ++k) {
    const float t = 0.25f * static_cast<float>(k);
    const float c = cost(g_px + static_cast<float>(sign) * t, a1, a2);
    if (k == best_k + 1) best_right = c;
    if (a1 > 0.0f && (best_t < 0.0f || c < best_c)) {
      best_c = c;
      best_t = t;
      best_a1 = a1;
      best_a2 = a2;
      best_k = k;
      best_left = prev_c;
    }
    prev_c = c;
  }
  if (best_t < 0.0f) return false;
  float h = 0.25f;
  for (int it = 0; it < 3; ++it) {  // a parabola through t - h, t, t + h
    float q1 = 0.0f, q2 = 0.0f;
    const bool on_grid = it == 0 && best_k > k_first && best_k < k_last;
    const float cl = on_grid ? best_left : cost(g_px + static_cast<float>(sign) * (best_t - h), q1, q2);
    const float cr = on_grid ? best_right : cost(g_px + static_cast<float>(sign) * (best_t + h), q1, q2);
    const float den = cl - 2.0f * best_c + cr;
    if (den > 0.0f) {
      float step = 0.5f * h * (cl - cr) / den;
      step = step > h ? h : (step < -h ? -h : step);
      const float t = best_t + step;
      const float c = cost(g_px + static_cast<float>(sign) * t, q1, q2);
      if (q1 > 0.0f && c <= best_c) {
        best_c = c;
        best_t = t;
        best_a1 = q1;
        best_a2 = q2;
      }
    }
    h *= 0.35f;
  }
  a1 = best_a1;
  a2 = best_a2;
  if (!(a1 > 0.0f)) return false;
  m_px = g_px + static_cast<float>(sign) * best_t;
  share = a2 / a1;
  if (cost_out != nullptr) *cost_out = best_c;
  return true;
}

}  // namespace detail

/// Corrects the points of one frame (points[i] the point of line i, regions[i] its region's
/// record, both count long: one per line of the frame) for the substrate's reflection, in
/// place: a corrected point keeps its source (measured) and region and gets the new centre; a
/// point whose region the extractor resolved into two (second_amplitude_dn > 0), or whose
/// record is not valid, is left alone. Returns invalid_argument (validate(cfg) fails, also for
/// side automatic, which needs the calibration: reflection_side_for(calib::rising_end(cal,
/// axis)), as scan_volume::begin resolves it; null pointers, count 0 or above
/// max_reflection_lines, a measured point beyond max_reflection_lines px, a valid record made
/// with another margin than cfg.moment_margin_px), ok otherwise, also when the frame has too few
/// ground points (stats->ground_found false, nothing changed) or cfg.side is none (nothing
/// done). `stats` may be null.
template <std::size_t MaxSamples>
status correct_reflection(stripe_point* points, const region_record<MaxSamples>* regions, std::size_t count,
                          const reflection_config& cfg, reflection_stats* stats = nullptr) noexcept {
  reflection_stats st;
  auto done = [&]() noexcept {  // every ok outcome: the counts so far
    if (stats != nullptr) *stats = st;
    return status::ok;
  };
  if (validate(cfg) != status::ok || points == nullptr || regions == nullptr || count == 0 ||
      count > static_cast<std::size_t>(max_reflection_lines))
    return status::invalid_argument;
  const std::int32_t n = static_cast<std::int32_t>(count);
  auto measured = [&](std::int32_t i) noexcept { return points[i].source == point_source::measured; };
  for (std::int32_t i = 0; i < n; ++i) {
    if (measured(i) && (points[i].x.q8 < 0 || points[i].x.q8 >= max_reflection_lines * 256)) return status::invalid_argument;
    if (regions[i].valid() && regions[i].margin_px != cfg.moment_margin_px) return status::invalid_argument;
  }
  if (cfg.side == reflection_side::none) return done();
  for (std::int32_t i = 0; i < n; ++i) st.measured_points += measured(i) ? 1u : 0u;

  // Robust line x = a + b (i - ic) over the measured points: four least-squares passes, the
  // first over all of them (then shifted to the densest band of residuals), each next one over
  // the points within `keep` of the line before (4 px, 1 px, then 2 x the tolerance).
  // Centred sums keep every product in 64 bits: n, |i - ic| <= 2^13, x < 2^21 (q8 of 8192 px),
  // so |su sx| < 2^26 * 2^34, s0 suu < 2^13 * 2^39.
  std::int64_t a_q8 = 0, b_q16 = 0;  // b in 1/256 px per line, times 256
  std::int64_t ic = 0;
  {
    std::int64_t si = 0, m = 0;
    for (std::int32_t i = 0; i < n; ++i)
      if (measured(i)) { si += i; ++m; }
    if (m < cfg.min_ground_points) return done();
    ic = si / m;
  }
  auto predict_q8 = [&](std::int64_t i) noexcept { return a_q8 + (b_q16 * (i - ic)) / 256; };
  const std::int64_t keeps_q8[3] = {4 * 256, 256, 2 * static_cast<std::int64_t>(cfg.ground_tolerance_q8)};
  for (int pass = 0; pass < 4; ++pass) {
    std::int64_t s0 = 0, su = 0, suu = 0, sx = 0, sux = 0;
    for (std::int32_t i = 0; i < n; ++i) {
      if (!measured(i)) continue;
      const std::int64_t x = points[i].x.q8;
      if (pass > 0) {
        const std::int64_t r = x - predict_q8(i);
        if (r > keeps_q8[pass - 1] || r < -keeps_q8[pass - 1]) continue;
      }
      const std::int64_t u = i - ic;
      s0 += 1;
      su += u;
      suu += u * u;
      sx += x;
      sux += u * x;
    }
    if (s0 < cfg.min_ground_points) return done();
    const std::int64_t den = s0 * suu - su * su;  // < 2^13 * 2^39
    if (den <= 0) return done();
    // b = (s0 sux - su sx) / den in q8 per line, with both divided by s0 first.
    const std::int64_t num = sux - (su * sx) / s0;   // = (s0 sux - su sx) / s0
    const std::int64_t dd = den / s0;                // = suu - su^2 / s0
    b_q16 = dd > 0 ? (num * 256) / dd : 0;
    a_q8 = (sx - (b_q16 * su) / 256) / s0;
    if (pass == 0) {
      // A part over much of the line pulls the first fit off the ground (a quarter of the line
      // raised by 5 px moves it 1.25 px, and the 1 px pass would then keep nothing): move it to
      // the densest 1/4 px band of residuals within +-8 px, where the ground's points lie.
      std::uint32_t hist[64] = {};
      for (std::int32_t i = 0; i < n; ++i) {
        if (!measured(i)) continue;
        const std::int64_t r = static_cast<std::int64_t>(points[i].x.q8) - predict_q8(i) + 8 * 256;
        if (r >= 0 && r < 16 * 256) ++hist[r / 64];
      }
      std::int32_t best = 32;
      for (std::int32_t k = 0; k < 64; ++k) {
        const std::int32_t dk = k > 32 ? k - 32 : 32 - k, db = best > 32 ? best - 32 : 32 - best;
        if (hist[k] > hist[best] || (hist[k] == hist[best] && dk < db)) best = k;
      }
      a_q8 += static_cast<std::int64_t>(best) * 64 + 32 - 8 * 256;
    }
  }
  auto residual_q8 = [&](std::int32_t i) noexcept { return static_cast<std::int64_t>(points[i].x.q8) - predict_q8(i); };
  auto is_ground = [&](std::int32_t i) noexcept {
    if (!measured(i)) return false;
    const std::int64_t r = residual_q8(i);
    return r <= cfg.ground_tolerance_q8 && r >= -cfg.ground_tolerance_q8;
  };
  // The stripe's spread on the ground.
  std::int64_t spread_sum = 0;
  for (std::int32_t i = 0; i < n; ++i) {
    if (!is_ground(i) || !regions[i].valid()) continue;
    spread_sum += regions[i].spread_q8;
    ++st.ground_points;
  }
  if (st.ground_points < static_cast<std::uint32_t>(cfg.min_ground_points)) return done();
  const std::int64_t spread_q8 = spread_sum / st.ground_points;
  st.ground_spread_q8 = static_cast<std::int32_t>(spread_q8);
  // Two ground sigmas, q8 px: the square root of (2 sigma)^2 in q16.
  const std::int64_t tail_q8 =
      spread_q8 > 0 ? static_cast<std::int64_t>(detail::isqrt_u64(static_cast<std::uint64_t>(4 * spread_q8 * 256))) : 0;
  st.ground_found = true;

  // The part's side: residual < 0 for side after (the part's stripe at smaller x).
  const std::int64_t sign = cfg.side == reflection_side::after ? -1 : 1;
  // The nearest ground points before and after line i, kept up to date as i grows (each index
  // is visited once by each: O(lines)). Corrected points move away from the ground line, so
  // they never turn into ground.
  std::int32_t last_ground = -1, next_ground = 0;
  for (std::int32_t i = 0; i < n; ++i) {
    if (next_ground <= i) {
      next_ground = i + 1;
      while (next_ground < n && !is_ground(next_ground)) ++next_ground;
    }
    if (is_ground(i)) last_ground = i;
    if (!measured(i)) continue;
    const std::int64_t r = residual_q8(i);
    if (r * sign < cfg.min_offset_q8) continue;  // on the ground or on the other side
    // The ground line here: the fit plus the residuals of the nearest ground points, linearly
    // interpolated (or the one found, or none).
    const std::int32_t il = last_ground >= 0 && i - last_ground <= cfg.max_bridge_lines ? last_ground : -1;
    const std::int32_t ir = next_ground < n && next_ground - i <= cfg.max_bridge_lines ? next_ground : -1;
    std::int64_t g_q8 = predict_q8(i);
    if (il >= 0 && ir >= 0)
      g_q8 += residual_q8(il) + (residual_q8(ir) - residual_q8(il)) * (i - il) / (ir - il);
    else if (il >= 0)
      g_q8 += residual_q8(il);
    else if (ir >= 0)
      g_q8 += residual_q8(ir);
    const stripe_point& p = points[i];
    const region_record<MaxSamples>& rec = regions[i];
    // A region the extractor resolved into two (centre_estimator::two) is already taken apart.
    if (p.second_amplitude_dn > 0 || !rec.valid()) continue;
    // A region that spans the ground line holds the reflection; one whose widened span ends
    // within two ground sigmas of it holds the reflection's tail, which pulls its centre as
    // much on a dim stripe (a region of its own, or cut short of the ground line by the
    // gradient test): the fit takes that out (below).
    const std::int64_t first_q8 = static_cast<std::int64_t>(rec.first_px) * 256;
    const std::int64_t last_q8 = static_cast<std::int64_t>(rec.first_px + rec.width_px - 1) * 256;
    const bool spans = !(g_q8 < first_q8 || g_q8 > last_q8);
    const std::int64_t span_first_q8 = static_cast<std::int64_t>(rec.span_first_px) * 256 - tail_q8;
    const std::int64_t span_last_q8 = static_cast<std::int64_t>(rec.span_first_px + rec.span_px - 1) * 256 + tail_q8;
    if (!spans && (cfg.method != reflection_method::fit || g_q8 < span_first_q8 || g_q8 > span_last_q8)) continue;
    const std::int64_t c_q8 = rec.centre_q8, var_q8 = rec.spread_q8;
    const std::int64_t d_q8 = c_q8 - g_q8;  // (1 - q)(m - g): on the part's side
    if (d_q8 * sign < cfg.min_offset_q8) continue;
    // The stripe's slope across the line from the neighbours two lines away (q8 px per line).
    std::int64_t slope_q8 = 0;
    if (i >= 2 && i + 2 < n && measured(i - 2) && measured(i + 2))
      slope_q8 = (static_cast<std::int64_t>(points[i + 2].x.q8) - points[i - 2].x.q8) / 4;
    if (slope_q8 > cfg.max_slope_q8 || slope_q8 < -cfg.max_slope_q8) continue;
    // Var = q s_r^2 + (1 - q) s_m^2 + q (1 - q)(m - g)^2, the reflection's own spread s_r^2 that
    // of the ground (it lies on the ground line), the stripe's s_m^2 = s^2 (1 + f slope^2).
    // First with q = 0, then once more with the q that gives.
    const std::int64_t tilt_q8 = (spread_q8 * slope_q8 * slope_q8) / 65536 * cfg.slope_factor_permille / 1000;
    std::int64_t corr_q8 = 0;
    bool have = false;
    for (int it = 0; it < 2; ++it) {
      // q = corr / (m - g) = corr / (D + corr), in 1/256.
      const std::int64_t m_g_q8 = d_q8 + corr_q8;
      const std::int64_t q_q8 = it == 0 || m_g_q8 == 0 ? 0 : (corr_q8 * 256) / m_g_q8;
      const std::int64_t own_q8 = spread_q8 + (tilt_q8 * (256 - q_q8)) / 256;
      const std::int64_t excess_q8 = var_q8 - own_q8;  // q (1 - q)(m - g)^2
      if (excess_q8 <= 0) break;
      corr_q8 = (excess_q8 * 256) / d_q8;
      if (corr_q8 * sign > d_q8 * sign) corr_q8 = d_q8;  // a share of at most one half
      have = true;
    }
    // The moments hold for a reflection share well below one half; beyond it the fit decides.
    // No excess spread: no reflection, nothing to fit.
    const std::int64_t share_q8 = have && d_q8 + corr_q8 != 0 ? (corr_q8 * 256) / (d_q8 + corr_q8) : 0;
    if (cfg.method == reflection_method::fit &&
        (!spans || share_q8 * 1000 >= 256 * static_cast<std::int64_t>(cfg.fit_above_share_permille))) {
      if (rec.samples_px == 0) {  // the record holds no pixels to fit
        ++st.unfitted_points;
        continue;
      }
      float m_px = 0.0f, share = 0.0f;
      const float var_g = static_cast<float>(spread_q8) / 256.0f;
      const float var_m = static_cast<float>(spread_q8 + tilt_q8) / 256.0f;
      // A tail pulls the centre towards g by a fraction of a pixel: the stripe lies a little
      // beyond the centre of gravity, so the grid searches from just inside it to 1.5 px past.
      // In a region that spans g the stripe's centre lies inside the region, not in the
      // margin its record adds (the gradient test's region ends on the stripe's outer flank):
      // the grid stops at the region's end.
      const float tail_from_px = static_cast<float>(d_q8 * sign) / 256.0f - 0.25f;
      const float g_px = static_cast<float>(g_q8) / 256.0f;
      const float region_end_px =
          sign > 0 ? static_cast<float>(rec.first_px + rec.width_px - 1) : static_cast<float>(rec.first_px);
      const float to_px = spans ? (region_end_px - g_px) * static_cast<float>(sign) : tail_from_px + 1.75f;
      if (!detail::fit_merged_pair(rec.samples, rec.span_first_px, rec.samples_px, static_cast<float>(rec.floor_dn),
                                   g_px, var_m, var_g, static_cast<int>(sign), m_px, share, nullptr, !spans,
                                   spans ? 0.0f : tail_from_px, to_px))
        continue;
      if (share * 1000.0f < static_cast<float>(cfg.min_reflection_share_permille)) continue;
      points[i].x = subpixel::from_q8(static_cast<std::int32_t>(std::lround(m_px * 256.0f)));
      ++st.corrected_points;
      continue;
    }
    if (!have) continue;
    points[i].x = subpixel::from_q8(static_cast<std::int32_t>(c_q8 + corr_q8));
    ++st.corrected_points;
  }
  return done();
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_REFLECTION_HPP
