// ridgeline: stripe -> world mapping by a precomputed ray table, integer only per point (a
// Cortex-M without FPU runs it). For every image line of the extraction axis (a column u for
// axis cols, a row v for axis rows) the table holds the world X and Z of the pixel positions
// along the line, every 2^pitch_shift px; a stripe centre at a sub-pixel position between two
// nodes is interpolated by the cubic (4-node Lagrange) polynomial through its neighbours, in
// int64. Built once per calibration on the host (calib/mapping.hpp: build_ray_table, from
// map_to_world in double precision); evaluated here without floating point or Eigen.
//
// Nodes hold X and Z in 1/256 um (int32: +-8.39 m), so that the table's own rounding stays far
// below the 1 um of the profile's integer micrometres. The mapping along one line is smooth
// (a ray-plane intersection of the undistorted ray), so the cubic through 1-px nodes is exact
// to a few 1/1000 um and the result is the double path's integer micrometre for all but the
// points that lie within that much of a rounding boundary. Measured on random sensors
// (tests/calib/ray_table_test.cpp, docs/calibration.md): pitch 1 px identical for 99.8 % of
// points and never more than 1 um off; 2 px 99.5 %, 4 px 95 %, both never more than 1 um off.
//
// Memory: 8 bytes per node, nodes_per_line x lines, nodes_per_line = ((length - 1) >> shift) + 4
// (the line's nodes plus one before its start and two past its end, so that the cubic has its
// four nodes up to the image border). Pitch 1 px along columns: 640 x 480: 2.47 MB; 1280 x 256:
// 2.65 MB; 1280 x 1024: 10.5 MB. Time (1280 points, the head's: no world-Y range): on x86-64
// with AVX2, four points at a time (detail::map_ray_avx2), 2.9 ns a point in bench_chain (3.7 us
// a profile, 7.0 before) and 1.7 ns with the table and the points in cache; the scalar loop
// 5.5 ns (8.7 us a profile before the Y range could be left out, 10.4 before evaluate() was
// forced inline, 13.2 before the weights at 1 px came from a table); the double path about 78 ns.
//
// Compared with calib/fixed_lut.hpp (a coarse 2-D grid with bilinear blends, 39.5 KB at 8 px
// cells and up to 39 um off in the measuring range): the ray table is for heads with memory,
// where the profile has to be the double path's to the micrometre.
//
// World Y: a point on the laser plane has Y = y0 + yx X + yz Z (the plane's equation in the
// world frame), so the table keeps those three numbers instead of a Y per node, and the
// per-profile Y spread (profile_mapping.hpp's statistic: the laser plane's tilt) costs two
// multiplications per point. Exact to 0.5 (|yx| + |yz|) um (from the rounded X and Z).
#ifndef RIDGELINE_CALIB_RAY_TABLE_HPP
#define RIDGELINE_CALIB_RAY_TABLE_HPP

#include <cstddef>
#include <cstdint>
#include <limits>

#include "ridgeline/calib/profile_point.hpp"
#include "ridgeline/config.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/event_scan.hpp"  // the scan path (AVX2 where the CPU has it) and its target
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {
namespace calib {

namespace detail {
/// v / 2^k rounded to nearest, halves away from zero, without shifting negative numbers.
constexpr std::int64_t round_shift(std::int64_t v, std::int32_t k) noexcept {
  if (k <= 0) return v * (std::int64_t{1} << -k);
  const std::int64_t half = std::int64_t{1} << (k - 1);
  return v >= 0 ? (v + half) >> k : -((-v + half) >> k);
}
/// a / b rounded to nearest, halves away from zero, for b > 0.
constexpr std::int64_t div_round(std::int64_t a, std::int64_t b) noexcept {
  return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b);
}

/// The cubic's Lagrange weights of the nodes at -1, 0, 2 for the position t / S, S = 2^s, in
/// 2^-24 (the node at 1 takes 1 minus their sum, so that the four sum to 1 exactly):
/// w-1 = -t (t - S)(t - 2S) / 6S^3, w0 = (t + S)(t - S)(t - 2S) / 2S^3,
/// w2 = (t + S) t (t - S) / 6S^3; each within +-2^24.
struct cubic_weights {
  std::int32_t wm = 0, w0 = 0, w2 = 0;
};
constexpr cubic_weights cubic_weights_at(std::int64_t t, std::int32_t s) noexcept {
  const std::int64_t S = std::int64_t{1} << s;
  const std::int32_t down = 3 * s - 24;
  cubic_weights w;
  w.wm = static_cast<std::int32_t>(div_round(round_shift(-t * (t - S) * (t - 2 * S), down), 6));
  w.w0 = static_cast<std::int32_t>(div_round(round_shift((t + S) * (t - S) * (t - 2 * S), down), 2));
  w.w2 = static_cast<std::int32_t>(div_round(round_shift((t + S) * t * (t - S), down), 6));
  return w;
}
struct cubic_weight_table {
  cubic_weights w[256];
};
constexpr cubic_weight_table make_cubic_weights_1px() noexcept {
  cubic_weight_table table{};
  for (std::int32_t t = 0; t < 256; ++t) table.w[t] = cubic_weights_at(t, 8);
  return table;
}
/// cubic_weights_at(t, 8), t = 0 .. 255: the weights at the pitch of 1 px (the head's), 3 KB of
/// constants instead of 4 multiplications and 3 divisions per point.
inline constexpr cubic_weight_table cubic_weights_1px = make_cubic_weights_1px();

/// The four weights (w-1, w0, w1, w2) of cubic_weights_1px, w1 = 2^24 minus the others as
/// ray_table::evaluate takes it: one 16-byte load per point for the vector mapping.
struct alignas(16) cubic_weights4 {
  std::int32_t w[4] = {0, 0, 0, 0};
};
struct cubic_weight4_table {
  cubic_weights4 w[256];
};
constexpr cubic_weight4_table make_cubic_weights4_1px() noexcept {
  cubic_weight4_table table{};
  for (std::int32_t t = 0; t < 256; ++t) {
    const cubic_weights c = cubic_weights_1px.w[t];
    table.w[t].w[0] = c.wm;
    table.w[t].w[1] = c.w0;
    table.w[t].w[2] = (std::int32_t{1} << 24) - c.wm - c.w0 - c.w2;
    table.w[t].w[3] = c.w2;
  }
  return table;
}
inline constexpr cubic_weight4_table cubic_weights4_1px = make_cubic_weights4_1px();
}  // namespace detail

/// A view of a ray table in caller storage. Line l (0 <= l < lines(): columns for axis cols,
/// rows for axis rows) has nodes_per_line nodes; node k (k = -1 .. nodes_per_line - 2) lies at
/// position k << pitch_shift px along the line and holds (X, Z) in 1/256 um at
/// nodes[2 * (l * nodes_per_line + k + 1) + 0 / 1]. A node whose pixel does not map to the
/// laser plane in front of the camera, or maps beyond +-2^31 / 256 um, holds `invalid_node`.
struct ray_table {
  static constexpr std::int32_t invalid_node = std::numeric_limits<std::int32_t>::min();
  static constexpr std::int32_t max_pitch_shift = 4;  ///< nodes up to 16 px apart
  static constexpr std::int32_t node_frac_bits = 8;   ///< nodes in 1/256 um
  static constexpr std::int32_t y_frac_bits = 20;     ///< yx, yz in 2^-20

  stripe_axis axis = stripe_axis::cols;
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t pitch_shift = 0;
  std::int32_t nodes_per_line = 0;
  const std::int32_t* nodes = nullptr;
  /// World Y (um) of a point = y0_um + (yx_q20 X + yz_q20 Z) / 2^20; y_known false when the
  /// laser plane contains (or nearly contains) the world Y axis, or the slopes exceed 1024.
  bool y_known = false;
  std::int64_t y0_um = 0;
  std::int64_t yx_q20 = 0;
  std::int64_t yz_q20 = 0;

  /// Lines along `axis` of a width x height image.
  static constexpr std::int32_t lines_for(stripe_axis a, std::int32_t width_px, std::int32_t height_px) noexcept {
    return a == stripe_axis::cols ? width_px : height_px;
  }
  /// Pixels along one line.
  static constexpr std::int32_t length_for(stripe_axis a, std::int32_t width_px, std::int32_t height_px) noexcept {
    return a == stripe_axis::cols ? height_px : width_px;
  }
  /// Nodes per line of `length_px` pixels at a pitch of 2^shift px.
  static constexpr std::int32_t nodes_per_line_for(std::int32_t length_px, std::int32_t shift) noexcept {
    return ((length_px - 1) >> shift) + 4;
  }
  /// int32 values a table needs (2 per node); 0 for a non-positive size or a bad shift.
  static constexpr std::size_t values_for(stripe_axis a, std::int32_t width_px, std::int32_t height_px,
                                          std::int32_t shift) noexcept {
    return width_px <= 0 || height_px <= 0 || shift < 0 || shift > max_pitch_shift
               ? 0u
               : 2u * static_cast<std::size_t>(lines_for(a, width_px, height_px)) *
                     static_cast<std::size_t>(nodes_per_line_for(length_for(a, width_px, height_px), shift));
  }

  std::int32_t lines() const noexcept { return lines_for(axis, width_px, height_px); }
  std::int32_t length_px() const noexcept { return length_for(axis, width_px, height_px); }

  /// World X and Z (um, rounded to nearest) of the stripe on image line `line` (whole px) at
  /// `position_q8` along it (1/256 px, pixel centres at multiples of 256). Integer only.
  /// invalid_argument for an unset table or a point outside the image (line not in
  /// [0, lines()), position not in [0, (length_px() - 1) * 256]); not_found when one of the two
  /// nodes around the position is invalid (a pixel that does not map). Next to a third invalid
  /// node (or none) the interpolation is linear between the two.
  /// Forced inline into map_profile_ray_um's loop: GCC kept it a call, and the call, its
  /// results through memory and the loop's values spilled around it took a third of the
  /// mapping (1280 points in bench_chain: 10.4 -> 8.7 us a profile).
  RIDGELINE_ALWAYS_INLINE status evaluate(std::int32_t line, std::int32_t position_q8, std::int32_t& x_um,
                                          std::int32_t& z_um) const noexcept {
    if (nodes == nullptr || line < 0 || line >= lines() || position_q8 < 0 || position_q8 > (length_px() - 1) * 256)
      return status::invalid_argument;
    const std::int32_t s = pitch_shift + 8;
    const std::int32_t i = position_q8 >> s;                  // node at or below the position
    const std::int64_t t = position_q8 - (i << s);           // in 2^-s node intervals
    const std::int32_t* n = nodes + 2 * (static_cast<std::ptrdiff_t>(line) * nodes_per_line + i + 1);
    if (n[0] == invalid_node) return status::not_found;
    if (t == 0) {
      x_um = static_cast<std::int32_t>(round_shift(n[0], node_frac_bits));
      z_um = static_cast<std::int32_t>(round_shift(n[1], node_frac_bits));
      return status::ok;
    }
    if (n[2] == invalid_node) return status::not_found;
    if (n[-2] == invalid_node || n[4] == invalid_node) {
      // Linear between the two nodes: (1 - t) a + t b in 2^-s.
      x_um = static_cast<std::int32_t>(round_shift(n[0] * ((std::int64_t{1} << s) - t) + n[2] * t, s + node_frac_bits));
      z_um = static_cast<std::int32_t>(round_shift(n[1] * ((std::int64_t{1} << s) - t) + n[3] * t, s + node_frac_bits));
      return status::ok;
    }
    // The cubic's weights (cubic_weights); at the pitch of 1 px (s = 8, the head's) read from a
    // table of the 256 positions made by the same function at compile time.
    const detail::cubic_weights cw = s == 8 ? detail::cubic_weights_1px.w[t] : detail::cubic_weights_at(t, s);
    const std::int64_t wm = cw.wm, w0 = cw.w0, w2 = cw.w2;
    const std::int64_t w1 = (std::int64_t{1} << 24) - wm - w0 - w2;
    x_um = static_cast<std::int32_t>(
        round_shift(wm * n[-2] + w0 * n[0] + w1 * n[2] + w2 * n[4], 24 + node_frac_bits));
    z_um = static_cast<std::int32_t>(
        round_shift(wm * n[-1] + w0 * n[1] + w1 * n[3] + w2 * n[5], 24 + node_frac_bits));
    return status::ok;
  }

  /// The linear part of world Y, (yx X + yz Z) in 2^-20 um; y0_um + this / 2^20 is Y.
  std::int64_t y_linear_q20(std::int32_t x_um, std::int32_t z_um) const noexcept {
    return yx_q20 * x_um + yz_q20 * z_um;
  }

  /// v / 2^k rounded to nearest, halves away from zero, without shifting negative numbers.
  static constexpr std::int64_t round_shift(std::int64_t v, std::int32_t k) noexcept { return detail::round_shift(v, k); }
  /// a / b rounded to nearest, halves away from zero, for b > 0.
  static constexpr std::int64_t div_round(std::int64_t a, std::int64_t b) noexcept { return detail::div_round(a, b); }
};

/// What happened to the points of one profile mapped through a ray table: lines == mapped +
/// no_point + gap_filled + map_failed + outside_image. Integer only.
struct ray_mapping_stats {
  std::uint32_t lines = 0;
  std::uint32_t mapped = 0;         ///< written to the profile
  std::uint32_t no_point = 0;       ///< the line has no stripe point
  std::uint32_t gap_filled = 0;     ///< the extractor's interpolated points, left out (measured only)
  std::uint32_t map_failed = 0;     ///< a node around the point is invalid (the pixel does not map)
  std::uint32_t outside_image = 0;  ///< the point lies outside the table's image
  std::int64_t y_min_um = 0, y_max_um = 0;  ///< world Y range of the mapped points (when the table knows Y)
  std::int64_t y_spread_um() const noexcept { return mapped ? y_max_um - y_min_um : 0; }
};

namespace detail {
/// map_profile_ray_um's running outputs (locals of the loop: the stores into `out` could alias
/// a member of the caller's stats, and the compiler stored the counts at every point).
struct ray_map_counts {
  std::size_t count = 0;
  std::uint32_t no_point = 0, gap_filled = 0, map_failed = 0, outside_image = 0;
  std::int64_t y_lo = std::numeric_limits<std::int64_t>::max(), y_hi = std::numeric_limits<std::int64_t>::min();
};
/// The world-Y range of a mapped point (t.y_known).
RIDGELINE_ALWAYS_INLINE void ray_y_range(const ray_table& t, const profile_point_um& q, ray_map_counts& c) noexcept {
  const std::int64_t y = t.y_linear_q20(q.x_um, q.z_um);
  c.y_lo = y < c.y_lo ? y : c.y_lo;
  c.y_hi = y > c.y_hi ? y : c.y_hi;
}
/// One line's point through evaluate() into out[c.count], or counted where it has none.
RIDGELINE_ALWAYS_INLINE void map_ray_point(const ray_table& t, std::size_t line, const stripe_point& p,
                                           profile_point_um* out, ray_map_counts& c) noexcept {
  if (p.source != point_source::measured) {
    if (p.source == point_source::none) ++c.no_point;
    else ++c.gap_filled;
    return;
  }
  std::int32_t x_um = 0, z_um = 0;
  const status s = t.evaluate(static_cast<std::int32_t>(line), p.x.q8, x_um, z_um);
  if (s != status::ok) {
    if (s == status::not_found) ++c.map_failed;
    else ++c.outside_image;
    return;
  }
  out[c.count] = profile_point_um{x_um, z_um};
  if (t.y_known) ray_y_range(t, out[c.count], c);
  ++c.count;
}

#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
static_assert(sizeof(profile_point_um) == 8 && offsetof(profile_point_um, x_um) == 0 &&
                  offsetof(profile_point_um, z_um) == 4,
              "map_ray_avx2 stores profile_point_um as x_um, z_um pairs");
/// The sums of the four int64 lanes of v[0] .. v[3], in lanes 0 .. 3.
RIDGELINE_DETAIL_TARGET_AVX2 RIDGELINE_ALWAYS_INLINE __m256i ray_sum4(const __m256i* v) noexcept {
  const __m256i a = _mm256_add_epi64(_mm256_unpacklo_epi64(v[0], v[1]), _mm256_unpackhi_epi64(v[0], v[1]));
  const __m256i b = _mm256_add_epi64(_mm256_unpacklo_epi64(v[2], v[3]), _mm256_unpackhi_epi64(v[2], v[3]));
  return _mm256_add_epi64(_mm256_permute2x128_si256(a, b, 0x20), _mm256_permute2x128_si256(a, b, 0x31));
}
/// Four lines at a time on AVX2, for a table at the pitch of 1 px: where all four points are
/// measured, inside the image, between two nodes (not on one) and have four valid nodes around
/// them (evaluate()'s cubic, its usual case), their 4 x 8 node values are four 32-byte loads
/// (a point's nodes -1 .. 2 lie together: X, Z, X, Z, ...), the products weight x node are
/// exact 32 x 32 -> 64-bit multiplications (vpmuldq), and the rounding of evaluate()'s
/// round_shift(v, 32) is the high half of v + 2^31 - (v < 0) (the same integer: for v < 0,
/// -floor((-v + 2^31) / 2^32) = floor((v + 2^31 - 1) / 2^32)). Any other group of four goes
/// through evaluate() point by point. The same points and counts as the scalar loop, bit for
/// bit (tests/calib/ray_table_test.cpp forces each path). 1280 points: 7.0 -> 3.7 us in bench_chain,
/// 6.6 -> 2.2 us with the table and the points in cache.
RIDGELINE_DETAIL_TARGET_AVX2 inline void map_ray_avx2(const ray_table& t, const stripe_point* points,
                                                      std::size_t line_count, profile_point_um* out,
                                                      ray_map_counts& c) noexcept {
  const std::uint32_t last_q8 = static_cast<std::uint32_t>(t.length_px() - 1) * 256u;
  const std::ptrdiff_t line_values = 2 * static_cast<std::ptrdiff_t>(t.nodes_per_line);
  const __m256i invalid = _mm256_set1_epi32(ray_table::invalid_node);
  const __m256i half = _mm256_set1_epi64x(std::int64_t{1} << 31);
  const __m256i zero = _mm256_setzero_si256();
  std::size_t line = 0;
  for (; line + 4 <= line_count; line += 4) {
    const stripe_point* p = points + line;
    std::int32_t pos[4];
    bool usual = true;
    for (int k = 0; k < 4; ++k) {
      pos[k] = p[k].x.q8;
      usual = usual & (p[k].source == point_source::measured) & (static_cast<std::uint32_t>(pos[k]) <= last_q8) &
              ((pos[k] & 255) != 0);
    }
    if (usual) {
      // Node -1 of the point's interval (value index 2 (line x nodes_per_line + i)).
      const std::int32_t* base = t.nodes + line_values * static_cast<std::ptrdiff_t>(line);
      __m256i r[4];
      __m256i bad = zero;
      for (int k = 0; k < 4; ++k) {
        r[k] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(base + k * line_values + 2 * (pos[k] >> 8)));
        bad = _mm256_or_si256(bad, _mm256_cmpeq_epi32(r[k], invalid));
      }
      if ((_mm256_movemask_ps(_mm256_castsi256_ps(bad)) & 0x55) == 0) {  // the X of the four nodes
        __m256i px[4], pz[4];
        for (int k = 0; k < 4; ++k) {
          const __m256i w = _mm256_cvtepi32_epi64(
              _mm_load_si128(reinterpret_cast<const __m128i*>(cubic_weights4_1px.w[pos[k] & 255].w)));
          px[k] = _mm256_mul_epi32(r[k], w);                          // X of the nodes: the low halves
          pz[k] = _mm256_mul_epi32(_mm256_srli_epi64(r[k], 32), w);  // Z: the high halves
        }
        __m256i sx = ray_sum4(px), sz = ray_sum4(pz);
        sx = _mm256_add_epi64(_mm256_add_epi64(sx, half), _mm256_cmpgt_epi64(zero, sx));
        sz = _mm256_add_epi64(_mm256_add_epi64(sz, half), _mm256_cmpgt_epi64(zero, sz));
        // The high halves: X to the even int32 lanes, Z stays in the odd ones.
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + c.count),
                            _mm256_blend_epi32(_mm256_srli_epi64(sx, 32), sz, 0xAA));
        if (t.y_known)
          for (int k = 0; k < 4; ++k) ray_y_range(t, out[c.count + static_cast<std::size_t>(k)], c);
        c.count += 4;
        continue;
      }
    }
    for (int k = 0; k < 4; ++k) map_ray_point(t, line + static_cast<std::size_t>(k), p[k], out, c);
  }
  for (; line < line_count; ++line) map_ray_point(t, line, points[line], out, c);
}
#endif
}  // namespace detail

/// Maps points[0 .. line_count) (one per image line of the table's axis: for axis cols line = u
/// and the point's x = v, for axis rows line = v and x = u) into out[0 .. count), as
/// profile_mapping.hpp's map_profile_um does with the double path: measured points only, in
/// line order, integer micrometres. Returns invalid_argument (nothing written) for an unset
/// table, null pointers, out_capacity < line_count or line_count > the table's lines; ok
/// otherwise, with `count` and `stats` filled. y_range false leaves the world-Y range out of
/// `stats` (y_min_um = y_max_um = 0): two products and two comparisons a point, 1.4 us of the
/// 8.4 a 1280-point profile took (bench_chain, before the AVX2 path), for a caller that does not report it.
/// On x86-64 with AVX2 (at run time: the scan path of detail/event_scan.hpp, which
/// set_scan_path forces) a table at the pitch of 1 px is mapped four points at a time
/// (detail::map_ray_avx2), with the same results.
inline status map_profile_ray_um(const ray_table& table, const stripe_point* points, std::size_t line_count,
                                 profile_point_um* out, std::size_t out_capacity, std::size_t& count,
                                 ray_mapping_stats& stats, bool y_range = true) noexcept {
  count = 0;
  stats = ray_mapping_stats{};
  if (table.nodes == nullptr || (line_count > 0 && (points == nullptr || out == nullptr)) ||
      out_capacity < line_count || line_count > static_cast<std::size_t>(table.lines()))
    return status::invalid_argument;
  // The table as a local: the stores into `out` could alias a member of the caller's table,
  // and the compiler reloaded the table's fields at every point.
  ray_table t = table;
  t.y_known = t.y_known && y_range;
  detail::ray_map_counts c;
#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
  if (t.pitch_shift == 0 && ::ridgeline::detail::active_scan_path() >= ::ridgeline::detail::scan_path::avx2)
    detail::map_ray_avx2(t, points, line_count, out, c);
  else
#endif
    for (std::size_t line = 0; line < line_count; ++line) detail::map_ray_point(t, line, points[line], out, c);
  count = c.count;
  stats.no_point = c.no_point;
  stats.gap_filled = c.gap_filled;
  stats.map_failed = c.map_failed;
  stats.outside_image = c.outside_image;
  stats.lines = static_cast<std::uint32_t>(line_count);
  stats.mapped = static_cast<std::uint32_t>(count);
  if (count > 0 && t.y_known) {
    stats.y_min_um = table.y0_um + ray_table::round_shift(c.y_lo, ray_table::y_frac_bits);
    stats.y_max_um = table.y0_um + ray_table::round_shift(c.y_hi, ray_table::y_frac_bits);
  }
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_RAY_TABLE_HPP
