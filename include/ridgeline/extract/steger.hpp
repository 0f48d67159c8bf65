// ridgeline: Steger's Hessian-based line (ridge) centre in fixed point, the second baseline the
// DWMF extractor is compared against.
//
// C. Steger, "An unbiased detector of curvilinear structures", IEEE PAMI 20(2), 1998: smooth
// the image with Gaussian derivative kernels, take the Hessian at each pixel; the normal n of a
// bright line is the eigenvector of the most negative eigenvalue; along n the second-order
// Taylor polynomial has its maximum at t n with
//   t = -(r_x n_x + r_y n_y) / (r_xx n_x^2 + 2 r_xy n_x n_y + r_yy n_y^2),
// and the pixel is a line point when |t n_x| <= 1/2 and |t n_y| <= 1/2 (the maximum falls in the
// pixel; the limit is configurable, see steger_config::create) and the eigenvalue is below
// -threshold.
//
// Everything here is integer arithmetic: the kernels are computed once by steger_config (a
// fixed-point exp, no floating point), convolution is int32 with the bounds written below, the
// eigen decomposition uses an integer square root, and the per-candidate algebra uses int64.
#ifndef RIDGELINE_EXTRACT_STEGER_HPP
#define RIDGELINE_EXTRACT_STEGER_HPP

#include <array>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/baseline_math.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {

/// The largest kernel half-width in pixels; the half-width is ceil(3 sigma).
constexpr std::int32_t steger_max_half_width_px = 16;
/// The smallest supported sigma, 1/256 px (0.5 px).
constexpr std::int32_t steger_min_sigma_q8 = 128;
/// The largest supported sigma, 1/256 px (5.33 px, so that ceil(3 sigma) <= 16).
constexpr std::int32_t steger_max_sigma_q8 = 1365;
/// The largest accepted curvature threshold, 1/256 DN/px^2 (65536 DN/px^2).
constexpr std::int32_t steger_max_curvature_q8 = std::int32_t{1} << 24;
/// The default line-point offset limit, 1/256 px (1/2 px: Steger's test).
constexpr std::int32_t steger_default_max_offset_q8 = 128;
/// The largest accepted line-point offset limit, 1/256 px (1 px).
constexpr std::int32_t steger_largest_max_offset_q8 = 256;
/// Kernel weights are integers in units of 2^-12: the smoothing kernel sums to about 4096.
constexpr int steger_weight_bits = 12;

/// The three integer kernels, one-sided: tap k = 0..half_width_px (h = ceil(3 sigma)), with
/// g[-k] = g[k], g1[-k] = -g1[k], g2[-k] = g2[k], in units of 2^-12. They are the textbook
/// sampled Gaussian and its derivatives, scale-normalised (Lindeberg) so that all three have an
/// L1 norm near 1 whatever sigma is, with the continuous normalisation 1 / (sqrt(2 pi) sigma):
///  - g:  4096 G(k), G(x) = exp(-x^2 / 2 sigma^2) / (sqrt(2 pi) sigma); sums to about 4096
///        (less the 0.3 % of the Gaussian beyond 3 sigma);
///  - g1: 4096 sigma G'(-k) (the correlation weights of the derivative): a ramp of slope
///        1 DN/px gives about 4096 sigma;
///  - g2: 4096 sigma^2 G''(k); the truncation and rounding residue of its sum is taken off the
///        outermost tap pair (k = +-h), so a constant gives exactly 0 and a background level
///        cannot bias r_xx, while the response to a stripe narrower than the kernel stays that
///        of the untruncated kernel (the outermost taps see the background only).
/// Below sigma ~ 1 px the sampled kernels alias (the taps of g sum to more than 4096).
struct steger_kernels {
  std::int32_t half_width_px = 0;
  std::array<std::int32_t, steger_max_half_width_px + 1> g{};
  std::array<std::int32_t, steger_max_half_width_px + 1> g1{};
  std::array<std::int32_t, steger_max_half_width_px + 1> g2{};

  /// Sum of |weight| over all 2h+1 taps of g, g1 and g2 (the largest of the three).
  constexpr std::int32_t max_l1_norm() const noexcept {
    std::int32_t n0 = g[0] < 0 ? -g[0] : g[0], n1 = 0, n2 = g2[0] < 0 ? -g2[0] : g2[0];
    for (std::int32_t k = 1; k <= half_width_px; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      n0 += 2 * (g[i] < 0 ? -g[i] : g[i]);
      n1 += 2 * (g1[i] < 0 ? -g1[i] : g1[i]);
      n2 += 2 * (g2[i] < 0 ? -g2[i] : g2[i]);
    }
    const std::int32_t m = n0 > n1 ? n0 : n1;
    return m > n2 ? m : n2;
  }
};

/// The L1 bound the overflow analysis relies on: every kernel's taps sum in magnitude to at most
/// 2 * 4096. The supported sigmas stay below 1.6 * 4096 (sigma 0.5 px; below 1.1 * 4096 from
/// sigma 0.75 px); steger_config::create checks it.
constexpr std::int32_t steger_max_kernel_l1 = 2 << steger_weight_bits;

namespace detail {

/// Computes the kernels for sigma in 1/256 px (steger_min_sigma_q8..steger_max_sigma_q8).
/// Integer only: exp by detail::exp_neg_q30, products with 128-bit intermediates.
constexpr steger_kernels make_steger_kernels(std::int32_t sigma_q8) noexcept {
  steger_kernels kr;
  const std::int32_t h = (3 * sigma_q8 + 255) / 256;
  kr.half_width_px = h;
  const std::uint64_t sq = static_cast<std::uint64_t>(sigma_q8);
  const std::uint64_t s2 = sq * sq;
  constexpr std::uint64_t inv_sqrt_2pi_q30 = 428361012u;  // round(2^30 / sqrt(2 pi))
  std::int64_t sum2 = 0;
  for (std::int32_t k = 0; k <= h; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const std::uint64_t kk = static_cast<std::uint64_t>(k * k);
    // e = exp(-k^2 / (2 sigma^2)) in Q30; the exponent in Q30 is k^2 2^45 / sigma_q8^2.
    const std::uint64_t e = exp_neg_q30(((kk << 45) + s2 / 2) / s2);
    // q = e / sqrt(2 pi) in Q40 (< 2^39); then 4096 G(k) = 4096 q 2^-40 256 / sigma_q8.
    const std::uint64_t q = mul_div_round_u64(e, inv_sqrt_2pi_q30, std::uint64_t{1} << 20);
    kr.g[i] = static_cast<std::int32_t>((q + ((sq << 20) >> 1)) / (sq << 20));
    // 4096 sigma G'(-k) = 4096 (k / sigma) G(k) = k q / (sigma_q8^2 2^12).
    kr.g1[i] = static_cast<std::int32_t>(
        mul_div_round_u64(static_cast<std::uint64_t>(k), q, s2 << 12));
    // 4096 sigma^2 G''(k) = 4096 (k^2 / sigma^2 - 1) G(k)
    //                     = (k^2 2^16 - sigma_q8^2) q / (sigma_q8^3 2^20).
    const std::int64_t w = static_cast<std::int64_t>(kk << 16) - static_cast<std::int64_t>(s2);
    kr.g2[i] = static_cast<std::int32_t>(mul_div_round_i64(w, q, (s2 * sq) << 20));
    sum2 += (k == 0 ? 1 : 2) * static_cast<std::int64_t>(kr.g2[i]);
  }
  // Zero DC: half the residue off each outermost tap, an odd unit off the centre.
  const std::size_t hi = static_cast<std::size_t>(h);
  kr.g2[hi] -= static_cast<std::int32_t>(sum2 / 2);
  kr.g2[0] -= static_cast<std::int32_t>(sum2 - 2 * (sum2 / 2));
  return kr;
}

}  // namespace detail

/// Configuration of the Steger extractor: the scale and the threshold, and the integer kernels
/// computed from the scale. Built once (create() or the default), then used for every frame.
class steger_config {
 public:
  /// sigma 2 px (512 in 1/256 px), threshold 1 DN/px^2 (256 in 1/256 DN/px^2), offset limit
  /// 1/2 px (128 in 1/256 px).
  constexpr steger_config() noexcept : steger_config(512, 256, steger_default_max_offset_q8) {}

  /// sigma_q8: the Gaussian scale in 1/256 px, steger_min_sigma_q8..steger_max_sigma_q8
  /// (0.5..5.33 px); for a stripe of Gaussian width w_px Steger recommends sigma >= w/(2 sqrt 3),
  /// and sigma near the stripe's own sigma is a good start.
  /// min_curvature_q8: a pixel is a line point only when the Hessian's most negative eigenvalue
  /// (the second derivative across the line of the sigma-smoothed image) is below
  /// -min_curvature_q8 / 256 DN/px^2; 0..steger_max_curvature_q8.
  /// max_offset_q8: a pixel is a line point only when the Taylor maximum t n lies within this
  /// distance of the pixel centre in x and in y, 1/256 px; 1..steger_largest_max_offset_q8. Steger's
  /// test is 1/2 px (128, the default). The second-order model overshoots on a Gaussian profile
  /// (t = d / (1 - d^2 / sigma_total^2) for a true offset d), so with 1/2 px a ridge lying
  /// within about 0.01 px of the midpoint between two pixels passes neither pixel's test and
  /// leaves its line without a point; a slightly larger limit (e.g. 144 = 0.5625 px) closes that
  /// gap at the cost of sometimes two neighbouring candidates (the stronger one wins).
  /// Returns invalid_argument when any is out of range.
  static result<steger_config> create(
      std::int32_t sigma_q8, std::int32_t min_curvature_q8 = 256,
      std::int32_t max_offset_q8 = steger_default_max_offset_q8) noexcept {
    if (sigma_q8 < steger_min_sigma_q8 || sigma_q8 > steger_max_sigma_q8)
      return status::invalid_argument;
    if (min_curvature_q8 < 0 || min_curvature_q8 > steger_max_curvature_q8)
      return status::invalid_argument;
    if (max_offset_q8 < 1 || max_offset_q8 > steger_largest_max_offset_q8)
      return status::invalid_argument;
    const steger_config cfg(sigma_q8, min_curvature_q8, max_offset_q8);
    // Holds for every supported sigma; checked because the overflow analysis depends on it.
    if (cfg.kernels_.max_l1_norm() > steger_max_kernel_l1) return status::invalid_argument;
    return cfg;
  }

  constexpr std::int32_t sigma_q8() const noexcept { return sigma_q8_; }
  constexpr std::int32_t min_curvature_q8() const noexcept { return min_curvature_q8_; }
  constexpr std::int32_t max_offset_q8() const noexcept { return max_offset_q8_; }
  constexpr std::int32_t half_width_px() const noexcept { return kernels_.half_width_px; }
  constexpr const steger_kernels& kernels() const noexcept { return kernels_; }

 private:
  constexpr steger_config(std::int32_t sigma_q8, std::int32_t min_curvature_q8,
                          std::int32_t max_offset_q8) noexcept
      : sigma_q8_(sigma_q8), min_curvature_q8_(min_curvature_q8), max_offset_q8_(max_offset_q8),
        kernels_(detail::make_steger_kernels(sigma_q8)) {}

  std::int32_t sigma_q8_;
  std::int32_t min_curvature_q8_;
  std::int32_t max_offset_q8_;
  steger_kernels kernels_;
};

/// Pointers to a caller's scratch rows; what the implementation works on, so that it does not
/// depend on the capacity as a template parameter.
struct steger_scratch_ref {
  std::int32_t* v0 = nullptr;   ///< g across lines (smoothed)
  std::int32_t* v1 = nullptr;   ///< g1 across lines (first derivative across)
  std::int32_t* v2 = nullptr;   ///< g2 across lines (second derivative across)
  std::int32_t* rxx = nullptr;  ///< g2 along the line applied to v0: the 1-D pre-filter response
  std::size_t capacity_px = 0;
};

/// Row buffers for steger_frame: four int32 rows of MaxWidth pixels (16 * MaxWidth bytes), owned
/// by the caller (a static, a member, a linker section). MaxWidth is the longest line the
/// extractor accepts: the image width for axis rows, the image height for axis cols.
template <std::size_t MaxWidth>
class steger_scratch {
  static_assert(MaxWidth > 0, "steger_scratch needs a capacity MaxWidth of at least one pixel.");
  static_assert(MaxWidth <= 65535u,
                "steger_scratch supports lines of at most 65535 px; use a smaller MaxWidth.");

 public:
  static constexpr std::size_t max_width_px = MaxWidth;
  steger_scratch_ref ref() noexcept { return steger_scratch_ref{v0_, v1_, v2_, rxx_, MaxWidth}; }

 private:
  std::int32_t v0_[MaxWidth];
  std::int32_t v1_[MaxWidth];
  std::int32_t v2_[MaxWidth];
  std::int32_t rxx_[MaxWidth];
};

namespace detail {

// Overflow analysis of the integer convolution (B = image bit depth, 1..16; P = 2^B - 1).
//  Pass 1, across lines, int32: |v| <= P * L1 <= (2^16 - 1) * 8192 < 2^29 (L1 = the kernel's
//    sum of |weight|, <= steger_max_kernel_l1 = 8192, checked by steger_config::create). A
//    partial sum is bounded the same way. Pixels are masked to B bits, so a pixel with stray
//    high bits cannot break the bound.
//  Then v' = round(v / 2^R) with R = max(B - 3, 0): |v'| <= 2^(B + 13 - R) + 1 <= 2^16 + 1.
//  Pass 2, along the line, int32: |r| <= 8192 * (2^16 + 1) < 2^29 + 2^13.
//  So every response r_x, r_y, r_xx, r_xy, r_yy is below M = 2^29 + 2^13 in magnitude, in units
//  of 2^-(24 - R) DN times sigma (first derivatives) or sigma^2 (second derivatives).
//  Eigen step, int64: (r_xx - r_yy)^2 + 4 r_xy^2 <= 8 M^2 < 2^62; the normal's components
//  are below 4 M < 2^32 and are scaled below 2^30 before squaring; the dot product with the
//  gradient in Q14 is below 2 M 2^14 < 2^44, times 2 sigma_q8 (<= 2^12) below 2^57.

inline std::int32_t steger_clamp(std::int32_t i, std::int32_t n) noexcept {
  return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

/// sum_k w[|k|] v[i + k] for an even kernel, edge pixels replicated.
inline std::int32_t steger_even_at(const std::int32_t* v, std::int32_t n, std::int32_t i,
                                   const std::array<std::int32_t, steger_max_half_width_px + 1>& w,
                                   std::int32_t h) noexcept {
  std::int32_t acc = w[0] * v[i];
  if (i >= h && i + h < n) {
    for (std::int32_t k = 1; k <= h; ++k) acc += w[static_cast<std::size_t>(k)] * (v[i - k] + v[i + k]);
  } else {
    for (std::int32_t k = 1; k <= h; ++k)
      acc += w[static_cast<std::size_t>(k)] * (v[steger_clamp(i - k, n)] + v[steger_clamp(i + k, n)]);
  }
  return acc;
}

/// sum_k sign(k) w[|k|] v[i + k] for an odd kernel, edge pixels replicated.
inline std::int32_t steger_odd_at(const std::int32_t* v, std::int32_t n, std::int32_t i,
                                  const std::array<std::int32_t, steger_max_half_width_px + 1>& w,
                                  std::int32_t h) noexcept {
  std::int32_t acc = 0;
  if (i >= h && i + h < n) {
    for (std::int32_t k = 1; k <= h; ++k) acc += w[static_cast<std::size_t>(k)] * (v[i + k] - v[i - k]);
  } else {
    for (std::int32_t k = 1; k <= h; ++k)
      acc += w[static_cast<std::size_t>(k)] * (v[steger_clamp(i + k, n)] - v[steger_clamp(i - k, n)]);
  }
  return acc;
}

/// One candidate's outcome: twice the most negative eigenvalue (the ranking key) and the
/// sub-pixel crossing of the line with the image line in 1/256 px.
struct steger_hit {
  std::int64_t lambda2 = 0;
  std::int32_t x_q8 = 0;
};

/// The Hessian test at pixel i of the current line. Returns false when i is not a line point.
inline bool steger_point_at(const steger_scratch_ref& s, std::int32_t n, std::int32_t i,
                            const steger_kernels& kr, std::int32_t sigma_q8, std::int64_t thr,
                            std::int64_t max_offset_q8, steger_hit& hit) noexcept {
  const std::int32_t h = kr.half_width_px;
  const std::int64_t a = s.rxx[i];                              // r_xx (along the line)
  const std::int64_t c = steger_even_at(s.v2, n, i, kr.g, h);   // r_yy (across)
  const std::int64_t b = steger_odd_at(s.v1, n, i, kr.g1, h);   // r_xy
  if (a + c > 0) return false;  // the eigenvalue of largest magnitude is positive: not a bright line
  const std::int64_t d = a - c;
  const std::int64_t q = static_cast<std::int64_t>(
      isqrt_u64(static_cast<std::uint64_t>(d * d) + 4u * static_cast<std::uint64_t>(b * b)));
  const std::int64_t lambda2 = a + c - q;  // 2 * the most negative eigenvalue
  if (lambda2 >= -2 * thr) return false;
  // Eigenvector of lambda: (2 (lambda - c), 2b) or (2b, 2 (lambda - a)); take the one that is
  // not a difference of nearly equal numbers.
  std::int64_t nx = 0, ny = 0;
  if (a <= c) {
    nx = d - q;
    ny = 2 * b;
  } else {
    nx = 2 * b;
    ny = -d - q;
  }
  if (nx < 0) {
    nx = -nx;
    ny = -ny;
  }
  // The normal must point more along the line than across it: the ridge then crosses this
  // image line at a well-defined place (a stripe within 45 degrees of the axis).
  if (nx == 0 || nx < (ny < 0 ? -ny : ny)) return false;
  while (nx >= (std::int64_t{1} << 30)) {
    nx >>= 1;
    ny /= 2;
  }
  const std::int64_t norm = isqrt_u64(static_cast<std::uint64_t>(nx * nx + ny * ny));
  const std::int64_t nx14 = div_round_i64(nx << 14, norm);  // unit normal in Q14, nx14 >= 11585
  const std::int64_t ny14 = div_round_i64(ny * 16384, norm);
  const std::int64_t gx = steger_odd_at(s.v0, n, i, kr.g1, h);   // r_x
  const std::int64_t gy = steger_even_at(s.v1, n, i, kr.g, h);   // r_y
  const std::int64_t dot = gx * nx14 + gy * ny14;                // (grad . n) in Q14
  // t = -sigma (grad . n) / lambda (the sigma factors of the scale-normalised kernels), so
  // t_q8 = 2 sigma_q8 dot / (-lambda2 2^14).
  const std::int64_t num = 2 * static_cast<std::int64_t>(sigma_q8) * dot;
  const std::int64_t t_q8 = div_round_i64(num, -lambda2 * 16384);
  // max(|n_x|, |n_y|) >= 1/sqrt 2, so |t| > 2 max_offset cannot pass the test below (and the
  // products stay small: |t_q8 n14| <= 512 2^14).
  if (t_q8 > 2 * max_offset_q8 || t_q8 < -2 * max_offset_q8) return false;
  const std::int64_t lim = max_offset_q8 << 14;  // Q8 x Q14
  const std::int64_t tx = t_q8 * nx14, ty = t_q8 * ny14;
  if (tx > lim || tx < -lim || ty > lim || ty < -lim) return false;
  // Where the ridge crosses this image line: from (i, 0) + t n move along the tangent
  // (-n_y, n_x) back to the line, which gives i + t / n_x (one rounding, not two).
  hit.lambda2 = lambda2;
  hit.x_q8 = i * 256 + static_cast<std::int32_t>(div_round_i64(num, -lambda2 * nx14));
  return true;
}

template <typename Pixel, bool Transposed>
inline void steger_run(image_view<Pixel> img, const steger_config& cfg, const steger_scratch_ref& s,
                       stripe_point* out) noexcept {
  const steger_kernels& kr = cfg.kernels();
  const std::int32_t h = kr.half_width_px;
  const std::ptrdiff_t stride = img.stride_px();
  const std::ptrdiff_t pstep = Transposed ? stride : 1;  // next pixel along the line
  const std::ptrdiff_t lstep = Transposed ? 1 : stride;  // next line
  const std::int32_t lines = Transposed ? img.width_px() : img.height_px();
  const std::int32_t n = Transposed ? img.height_px() : img.width_px();
  const int bits = img.bit_depth();
  const std::uint32_t mask = bits >= 32 ? 0xFFFFFFFFu : (std::uint32_t{1} << bits) - 1u;
  const int r_shift = bits > 3 ? bits - 3 : 0;
  const std::int32_t r_half = r_shift > 0 ? (std::int32_t{1} << (r_shift - 1)) : 0;
  // Threshold in response units: lambda_int = lambda * sigma^2 * 2^(24 - R), lambda in DN/px^2,
  // so thr = min_curvature_q8 / 256 * sigma_q8^2 / 2^16 * 2^(24 - R) (< 2^45 before the shift).
  std::int64_t thr =
      (static_cast<std::int64_t>(cfg.min_curvature_q8()) * cfg.sigma_q8() * cfg.sigma_q8()) >> r_shift;
  if (thr > (std::int64_t{1} << 30)) thr = std::int64_t{1} << 30;  // unreachable by any response
  const Pixel* base = img.data();
  std::int32_t* const v0 = s.v0;
  std::int32_t* const v1 = s.v1;
  std::int32_t* const v2 = s.v2;
  std::int32_t* const rxx = s.rxx;

  for (std::int32_t line = 0; line < lines; ++line) {
    // Pass 1: across lines, edge lines replicated. Each tap pair is one vectorisable sweep.
    {
      const Pixel* c = base + static_cast<std::ptrdiff_t>(line) * lstep;
      const std::int32_t w0 = kr.g[0], w2 = kr.g2[0];
      for (std::int32_t i = 0; i < n; ++i) {
        const std::int32_t p = static_cast<std::int32_t>(c[i * pstep] & mask);
        v0[i] = w0 * p;
        v1[i] = 0;
        v2[i] = w2 * p;
      }
      for (std::int32_t k = 1; k <= h; ++k) {
        const Pixel* lo = base + static_cast<std::ptrdiff_t>(steger_clamp(line - k, lines)) * lstep;
        const Pixel* hi = base + static_cast<std::ptrdiff_t>(steger_clamp(line + k, lines)) * lstep;
        const std::int32_t a0 = kr.g[static_cast<std::size_t>(k)];
        const std::int32_t a1 = kr.g1[static_cast<std::size_t>(k)];
        const std::int32_t a2 = kr.g2[static_cast<std::size_t>(k)];
        for (std::int32_t i = 0; i < n; ++i) {
          const std::int32_t pl = static_cast<std::int32_t>(lo[i * pstep] & mask);
          const std::int32_t ph = static_cast<std::int32_t>(hi[i * pstep] & mask);
          v0[i] += a0 * (pl + ph);
          v1[i] += a1 * (ph - pl);
          v2[i] += a2 * (pl + ph);
        }
      }
      if (r_shift > 0) {
        // Arithmetic right shift of negative values: implementation-defined before C++20,
        // arithmetic on every compiler ridgeline supports (and defined so by C++20).
        for (std::int32_t i = 0; i < n; ++i) {
          v0[i] = (v0[i] + r_half) >> r_shift;
          v1[i] = (v1[i] + r_half) >> r_shift;
          v2[i] = (v2[i] + r_half) >> r_shift;
        }
      }
    }
    // Pass 2 for the pre-filter: r_xx along the line at every pixel.
    {
      const std::int32_t lo = h < n ? h : n;
      const std::int32_t hi = n - h > lo ? n - h : lo;  // interior [lo, hi)
      for (std::int32_t i = lo; i < hi; ++i) rxx[i] = kr.g2[0] * v0[i];
      for (std::int32_t k = 1; k <= h; ++k) {
        const std::int32_t w = kr.g2[static_cast<std::size_t>(k)];
        for (std::int32_t i = lo; i < hi; ++i) rxx[i] += w * (v0[i - k] + v0[i + k]);
      }
      for (std::int32_t i = 0; i < lo; ++i) rxx[i] = steger_even_at(v0, n, i, kr.g2, h);
      for (std::int32_t i = hi; i < n; ++i) rxx[i] = steger_even_at(v0, n, i, kr.g2, h);
    }
    // Scan: runs of pixels with r_xx < -thr/2 are the candidate regions; the full Hessian is
    // evaluated only inside them. The best line point (most negative eigenvalue) wins.
    stripe_point best;
    std::int64_t best_lambda2 = 0;
    bool in_run = false, run_has = false;
    std::int32_t run_start = 0;
    std::uint32_t run_peak = 0;
    steger_hit run_best;
    const Pixel* c = base + static_cast<std::ptrdiff_t>(line) * lstep;
    for (std::int32_t i = 0; i <= n; ++i) {
      const bool cand = i < n && 2 * static_cast<std::int64_t>(rxx[i]) < -thr;
      if (cand) {
        if (!in_run) {
          in_run = true;
          run_has = false;
          run_start = i;
          run_peak = 0;
        }
        const std::uint32_t p = c[i * pstep] & mask;
        run_peak = p > run_peak ? p : run_peak;
        steger_hit hit;
        if (steger_point_at(s, n, i, kr, cfg.sigma_q8(), thr, cfg.max_offset_q8(), hit) &&
            (!run_has || hit.lambda2 < run_best.lambda2)) {
          run_best = hit;
          run_has = true;
        }
      } else if (in_run) {
        in_run = false;
        if (run_has && (!best.valid() || run_best.lambda2 < best_lambda2)) {
          best_lambda2 = run_best.lambda2;
          best.x = subpixel::from_q8(run_best.x_q8);
          best.peak = static_cast<std::uint16_t>(run_peak);
          const std::int32_t w = i - run_start;
          best.width_px = static_cast<std::uint16_t>(w > 65535 ? 65535 : w);
          best.source = point_source::measured;
        }
      }
    }
    out[line] = best;
  }
}

template <typename Pixel>
inline status steger_frame_ref(image_view<Pixel> img, stripe_axis axis, const steger_config& cfg,
                               const steger_scratch_ref& scratch, stripe_point* out,
                               std::size_t out_count) noexcept {
  const bool rows = axis == stripe_axis::rows;
  const std::int32_t lines = rows ? img.height_px() : img.width_px();
  const std::int32_t n = rows ? img.width_px() : img.height_px();
  if (lines <= 0) return status::ok;
  if (out == nullptr || out_count < static_cast<std::size_t>(lines)) return status::invalid_argument;
  if (n < 0 || static_cast<std::size_t>(n) > scratch.capacity_px) return status::too_large;
  if (n == 0) {
    for (std::int32_t i = 0; i < lines; ++i) out[i] = stripe_point{};
    return status::ok;
  }
  if (rows)
    steger_run<Pixel, false>(img, cfg, scratch, out);
  else
    steger_run<Pixel, true>(img, cfg, scratch, out);
  return status::ok;
}

}  // namespace detail

/// Steger's line centre on every line of a frame.
///
/// axis rows (a roughly vertical stripe): out[y] is where the ridge crosses row y, x in 1/256 px
/// along the row; axis cols: out[x] is where it crosses column x, along the column (computed by
/// transposed, strided indexing: same results as axis rows on the transposed image).
///
/// Pre-filter: per line, the candidate regions are the runs of pixels whose sigma-smoothed
/// second derivative along the line, r_xx, is below -min_curvature / 2; the full 2-D Hessian
/// (r_x, r_y, r_xy, r_yy from the neighbouring lines) is evaluated only there. It loses no line
/// point whose other eigenvalue is <= 0 (then r_xx <= lambda n_x^2 and n_x^2 >= 1/2); a point on
/// a saddle-shaped spot with a positive second eigenvalue can be missed.
///
/// A pixel is a line point when the most negative eigenvalue lambda is below -min_curvature and
/// is the one of larger magnitude, the normal n is within 45 degrees of the line direction
/// (|n_x| >= |n_y|), and |t n_x|, |t n_y| <= max_offset (1/2 px by default). Of all line points
/// of the line the one with the most negative lambda is reported, at x = x_pixel + t / n_x: the
/// Taylor maximum (x_pixel, 0) + t n moved along the ridge's tangent onto the image line (exact
/// for a straight ridge; the y-offset t n_y is not neglected). peak = the brightest pixel of the
/// candidate run holding the point (DN), width_px = that run's length in px.
///
/// Frame edges are handled by replicating the edge pixels (clamp to edge): within
/// h = ceil(3 sigma) px of a border the responses are those of the image continued by its last
/// row or column, which bends a tilted ridge there.
///
/// Returns ok (out[0 .. lines-1] written, source none where no line point was found);
/// invalid_argument when out_count is smaller than the number of lines (img.height_px() for
/// rows, img.width_px() for cols) or out is null (nothing written); too_large when a line is
/// longer than MaxWidth (the width for rows, the height for cols; nothing written).
template <typename Pixel, std::size_t MaxWidth>
inline status steger_frame(image_view<Pixel> img, stripe_axis axis, const steger_config& cfg,
                           steger_scratch<MaxWidth>& scratch, stripe_point* out,
                           std::size_t out_count) noexcept {
  return detail::steger_frame_ref(img, axis, cfg, scratch.ref(), out, out_count);
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_STEGER_HPP
