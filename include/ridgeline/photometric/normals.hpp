// ridgeline: per-pixel surface normals from one RGB image lit by three coloured lights
// (multispectral photometric stereo, the third seed underwater-laser-triangulation-photometric-
// stereo.txt, seed section 3.2). The model is photometric/lights.hpp's:
//   I_c = B_c + sum_k C[c][k] * E_k * a_k(r) * rho * max(0, l_k . n).
// Where all three lights reach the surface (l_k . n > 0 for every k) it is linear in m = rho n:
//   I - B = C diag(E a) L m,   L's rows the light directions l_k,
// so, per pixel,
//   x = C^-1 (I - B)          the signal of each light ("unmixing" the crosstalk),
//   x_k <- x_k / a_k(r)        Beer-Lambert correction (photometric/attenuation.hpp; 1 in air),
//   m = L^-1 diag(1/E) x,      rho = |m|, n = m / rho.
//
// Departures from the seed (its equations are lost): this is the standard calibrated
// multispectral model with a grey albedo. One image gives three equations for three unknowns
// (two for n, one for rho), so the surface's chromaticity must be uniform (grey, or known and
// folded into E): a coloured patch biases the normal towards the lights its colour reflects
// more. The lights are distant (one direction per light for the whole image) and the surface is
// Lambertian.
//
// Split, as everywhere in ridgeline: normal_setup::create runs once per lights file and bit depth
// (double maths, conditioning checks); solve_pixel / solve_normals run per pixel in integer and
// fixed point only (32-bit multiplies with 64-bit accumulators, one 32-bit division per
// component, an integer square root: a Cortex-M without FPU runs it). solve_pixel_reference is
// the same computation in double, for the host tests to check the fixed-point path against.
// solve_normals with a normal_smoothing solves each pixel from the mean light signals of its
// valid 3 x 3 neighbours (a ridgeline addition: single frames are too noisy for the issue's
// Normals goal pixel by pixel; docs/sweep.md, "Photometric stereo").
#ifndef RIDGELINE_PHOTOMETRIC_NORMALS_HPP
#define RIDGELINE_PHOTOMETRIC_NORMALS_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/photometric/lights.hpp"

namespace ridgeline {
namespace photometric {

/// Per-pixel mask bits (0: a valid normal). Several bits may be set; the per-light shadow bits
/// say which light does not reach the pixel.
enum normal_mask_bit : std::uint8_t {
  mask_saturated = 1u << 0,   ///< a channel is at the image's maximum value: no normal (and no
                              ///< shadow bits: a clipped channel falsifies the unmixing)
  mask_shadowed = 1u << 1,    ///< a light's signal is at or below the shadow margin: no normal
  mask_dark = 1u << 2,        ///< the albedo is below normal_config::min_albedo: no normal
  mask_facing_away = 1u << 3, ///< the solved normal has n_z >= 0 (points away from the camera)
  mask_shadow_r = 1u << 4,    ///< with mask_shadowed: the red channel's light does not reach
  mask_shadow_g = 1u << 5,    ///< ... the green channel's light
  mask_shadow_b = 1u << 6,    ///< ... the blue channel's light
};

/// A unit normal in Q14 (16384 = 1.0), camera frame (X right, Y down, Z forward), pointing
/// towards the camera (z < 0 on every surface the camera sees). {0, 0, 0} where masked.
struct normal_q14 {
  std::int16_t x = 0;
  std::int16_t y = 0;
  std::int16_t z = 0;
};

inline constexpr std::int32_t normal_one_q14 = 1 << 14;
inline constexpr std::int32_t albedo_one_q12 = 1 << 12;

/// The decisions the per-pixel path takes, fixed per set-up.
struct normal_config {
  /// A light whose unmixed signal x_k is at or below this many DN above the backscatter is taken
  /// not to reach the pixel (mask_shadowed). Negative: 2 DN at 8 bits, scaled with the bit depth
  /// (2 * 2^(bit_depth - 8)), twice the quantisation step.
  float shadow_margin_dn = -1.0f;
  /// Albedo (rho, 1 = white) below which a pixel is mask_dark.
  float min_albedo = 0.02f;
  /// Largest Frobenius condition number ||M|| ||M^-1|| accepted for the light directions L and
  /// the crosstalk C; beyond it create() answers numeric_failure.
  float max_condition = 100.0f;
};

/// The inverse of the model for one lights file at one bit depth.
struct normal_setup {
  int bit_depth = 8;
  std::int32_t max_value = 255;            ///< saturation level, (1 << bit_depth) - 1
  std::int32_t backscatter_q8[3] = {};     ///< B_c in 1/256 DN
  bool unmix_identity = true;              ///< C is the identity: skip the unmixing
  std::int32_t unmix_q22[3][3] = {};       ///< C^-1 in Q22
  std::int32_t solve_q[3][3] = {};         ///< L^-1 diag(1/E) scaled by 2^solve_shift
  int solve_shift = 0;
  int out_shift = 0;                       ///< (x in Q8) * solve_q >> out_shift is m in Q24
  std::int32_t shadow_margin_q8 = 512;     ///< shadow margin in 1/256 DN
  std::int64_t min_albedo_q24 = 0;         ///< min_albedo in Q24
  // The same numbers in double, for solve_pixel_reference.
  double backscatter_dn[3] = {};
  double unmix[3][3] = {};
  double solve[3][3] = {};
  double shadow_margin_dn = 2.0;
  double min_albedo = 0.02;
  double condition_lights = 0.0;           ///< Frobenius condition of L (for reports)
  double condition_crosstalk = 0.0;        ///< Frobenius condition of C

  /// Builds the inverse. Outcomes: ok; invalid_argument for a bit depth outside 1..16, a
  /// non-finite number, a direction whose length is not 1 within 1 %, an intensity <= 0, a
  /// backscatter < 0 or at or above the maximum value, a negative shadow margin or albedo limit,
  /// an inverse too large for the fixed-point format (intensities of a few thousandths of a DN);
  /// numeric_failure for an ill-conditioned set-up: coplanar (or nearly) light directions or a
  /// singular crosstalk matrix (condition above config.max_condition).
  static result<normal_setup> create(const light_set& lights, int bit_depth,
                                     const normal_config& config = normal_config{}) noexcept;
};

/// One pixel's answer of the fixed-point path.
struct pixel_normal {
  normal_q14 n;                 ///< unit normal in Q14, zero where mask != 0
  std::uint16_t albedo_q12 = 0; ///< rho in Q12 (saturates at 65535), 0 where no solve ran
  std::uint8_t mask = 0;        ///< normal_mask_bit flags
};

/// One pixel's answer of the double reference path.
struct pixel_normal_reference {
  double n[3] = {0.0, 0.0, 0.0};
  double albedo = 0.0;
  std::uint8_t mask = 0;
};

namespace detail {

constexpr int bit_width_u64(std::uint64_t v) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  return v == 0u ? 0 : 64 - __builtin_clzll(v);
#else
  int w = 0;
  while (v != 0u) {
    v >>= 1;
    ++w;
  }
  return w;
#endif
}

/// floor(sqrt(v)) for a 32-bit value, bit by bit: 16 fixed iterations, no multiply, and no
/// data-dependent branch (the selects become conditional moves), so its time is constant.
constexpr std::uint32_t isqrt_u32(std::uint32_t v) noexcept {
  std::uint32_t root = 0;
  for (std::uint32_t bit = 1u << 30; bit != 0u; bit >>= 2) {
    const std::uint32_t t = root + bit;
    const bool take = v >= t;
    v -= take ? t : 0u;
    root = (root >> 1) + (take ? bit : 0u);
  }
  return root;
}

/// Arithmetic right shift with rounding to nearest (s >= 1).
constexpr std::int64_t shift_round(std::int64_t v, int s) noexcept {
  return (v + (std::int64_t{1} << (s - 1))) >> s;
}

inline bool invert3(const double a[3][3], double inv[3][3]) noexcept {
  const double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
  const double c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
  const double c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
  const double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
  if (!(std::fabs(det) > 0.0) || !std::isfinite(det)) return false;
  const double r = 1.0 / det;
  inv[0][0] = c00 * r;
  inv[1][0] = c01 * r;
  inv[2][0] = c02 * r;
  inv[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) * r;
  inv[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) * r;
  inv[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) * r;
  inv[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) * r;
  inv[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) * r;
  inv[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) * r;
  return true;
}

inline double frobenius3(const double a[3][3]) noexcept {
  double s = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s += a[i][j] * a[i][j];
  return std::sqrt(s);
}

/// The condition number ||a|| ||a^-1|| (Frobenius), or infinity for a singular matrix.
inline double condition3(const double a[3][3], double inv[3][3]) noexcept {
  if (!invert3(a, inv)) return HUGE_VAL;
  const double c = frobenius3(a) * frobenius3(inv);
  return std::isfinite(c) ? c : HUGE_VAL;
}

}  // namespace detail

inline result<normal_setup> normal_setup::create(const light_set& lights, int bit_depth,
                                                 const normal_config& config) noexcept {
  if (bit_depth < 1 || bit_depth > 16) return status::invalid_argument;
  if (!std::isfinite(config.shadow_margin_dn) || !std::isfinite(config.min_albedo) ||
      !(config.min_albedo >= 0.0f) || !(config.max_condition > 1.0f))
    return status::invalid_argument;
  normal_setup s;
  s.bit_depth = bit_depth;
  s.max_value = (std::int32_t{1} << bit_depth) - 1;
  double L[3][3];
  double E[3];
  for (int k = 0; k < 3; ++k) {
    const channel_light& l = lights.lights[k];
    double len2 = 0.0;
    for (int j = 0; j < 3; ++j) {
      if (!std::isfinite(l.direction[j])) return status::invalid_argument;
      len2 += static_cast<double>(l.direction[j]) * l.direction[j];
    }
    const double len = std::sqrt(len2);
    if (!(std::fabs(len - 1.0) <= 0.01)) return status::invalid_argument;
    for (int j = 0; j < 3; ++j) L[k][j] = l.direction[j] / len;
    if (!std::isfinite(l.intensity_dn) || !(l.intensity_dn > 0.0f)) return status::invalid_argument;
    if (!std::isfinite(l.backscatter_dn) || !(l.backscatter_dn >= 0.0f) ||
        !(l.backscatter_dn < static_cast<float>(s.max_value)))
      return status::invalid_argument;
    E[k] = l.intensity_dn;
    s.backscatter_dn[k] = l.backscatter_dn;
    s.backscatter_q8[k] = static_cast<std::int32_t>(std::lround(s.backscatter_dn[k] * 256.0));
  }
  double C[3][3];
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(lights.crosstalk[c][k])) return status::invalid_argument;
      C[c][k] = lights.crosstalk[c][k];
    }
  double Linv[3][3];
  s.condition_lights = detail::condition3(L, Linv);
  s.condition_crosstalk = detail::condition3(C, s.unmix);
  if (!(s.condition_lights <= config.max_condition) ||
      !(s.condition_crosstalk <= config.max_condition))
    return status::numeric_failure;

  // Unmixing in Q22 (entries below 512): a coarser C^-1 would err by a visible fraction of a
  // weak light's signal next to two strong ones.
  s.unmix_identity = true;
  for (int k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c) {
      s.unmix_q22[k][c] = static_cast<std::int32_t>(std::lround(std::ldexp(s.unmix[k][c], 22)));
      if (C[k][c] != (k == c ? 1.0 : 0.0)) s.unmix_identity = false;
    }
  if (!s.unmix_identity) {
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c)
        if (!(std::fabs(s.unmix[k][c]) < 511.0)) return status::numeric_failure;
  }

  // m = G x with G = L^-1 diag(1/E). G is scaled by the largest power of two that keeps every
  // entry below 2^30, so the fixed-point matrix keeps 30 significant bits whatever E is.
  double gmax = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) {
      s.solve[i][k] = Linv[i][k] / E[k];
      gmax = std::fmax(gmax, std::fabs(s.solve[i][k]));
    }
  if (!(gmax > 0.0) || !std::isfinite(gmax)) return status::numeric_failure;
  int shift = 0;
  while (shift < 62 && gmax * std::ldexp(1.0, shift + 1) < 1073741824.0) ++shift;
  // x is in Q8 DN and m wanted in Q24: out_shift = shift + 8 - 24, at least 1 for rounding.
  if (shift + 8 - 24 < 1 || gmax * std::ldexp(1.0, shift) >= 1073741824.0)
    return status::invalid_argument;
  s.solve_shift = shift;
  s.out_shift = shift + 8 - 24;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      s.solve_q[i][k] = static_cast<std::int32_t>(std::llround(std::ldexp(s.solve[i][k], shift)));

  const double margin = config.shadow_margin_dn < 0.0f ? 2.0 * std::ldexp(1.0, bit_depth - 8)
                                                       : static_cast<double>(config.shadow_margin_dn);
  s.shadow_margin_dn = margin;
  s.shadow_margin_q8 = static_cast<std::int32_t>(std::lround(margin * 256.0));
  s.min_albedo = config.min_albedo;
  s.min_albedo_q24 = static_cast<std::int64_t>(std::llround(s.min_albedo * 16777216.0));
  return s;
}

/// The signal of each light, x = C^-1 (I - B), in 1/256 DN, and the shadow bits (mask_shadowed
/// with mask_shadow_r/g/b) of the lights at or below the margin. Integer only.
constexpr std::uint8_t unmix_pixel(const normal_setup& s, const std::int32_t sample_dn[3],
                                   std::int32_t x_q8[3]) noexcept {
  // 16-bit samples in Q8 stay below 2^24.
  std::int32_t d[3] = {sample_dn[0] * 256 - s.backscatter_q8[0],
                       sample_dn[1] * 256 - s.backscatter_q8[1],
                       sample_dn[2] * 256 - s.backscatter_q8[2]};
  std::uint8_t mask = 0;
  for (int k = 0; k < 3; ++k) {
    if (s.unmix_identity) {
      x_q8[k] = d[k];
    } else {
      const std::int64_t acc = std::int64_t{s.unmix_q22[k][0]} * d[0] +
                               std::int64_t{s.unmix_q22[k][1]} * d[1] +
                               std::int64_t{s.unmix_q22[k][2]} * d[2];
      x_q8[k] = static_cast<std::int32_t>(detail::shift_round(acc, 22));
    }
    if (x_q8[k] <= s.shadow_margin_q8)
      mask = static_cast<std::uint8_t>(mask | mask_shadowed | (mask_shadow_r << k));
  }
  return mask;
}

/// The per-pixel tests before the solve: mask_saturated alone when a channel is at the maximum
/// (a clipped channel also falsifies the unmixing, so no shadow bits then), else the shadow
/// bits of unmix_pixel; x_q8 holds the light signals when the answer is 0.
constexpr std::uint8_t classify_pixel(const normal_setup& s, const std::int32_t sample_dn[3],
                                      std::int32_t x_q8[3]) noexcept {
  for (int c = 0; c < 3; ++c)
    if (sample_dn[c] >= s.max_value) return mask_saturated;
  return unmix_pixel(s, sample_dn, x_q8);
}

/// The solve from the light signals x (1/256 DN) of a pixel that classify_pixel passed: the
/// optional gains, m = L^-1 diag(1/E) x, the normalisation, the dark and facing-away tests.
constexpr pixel_normal solve_signal(const normal_setup& s, const std::int32_t x[3],
                                    const std::int32_t* gain_q14 = nullptr) noexcept {
  pixel_normal out;
  std::int64_t xs[3] = {x[0], x[1], x[2]};
  if (gain_q14 != nullptr)
    for (int k = 0; k < 3; ++k) xs[k] = detail::shift_round(xs[k] * gain_q14[k], 14);
  std::int64_t m[3] = {0, 0, 0};
  std::uint64_t mmax = 0;
  for (int i = 0; i < 3; ++i) {
    // |solve_q| < 2^30 and |x| < 2^25 * gain (gain <= 16): the sum stays inside 64 bits.
    const std::int64_t acc = s.solve_q[i][0] * xs[0] + s.solve_q[i][1] * xs[1] +
                             s.solve_q[i][2] * xs[2];
    m[i] = detail::shift_round(acc, s.out_shift);  // rho n in Q24
    const std::uint64_t a = static_cast<std::uint64_t>(m[i] < 0 ? -m[i] : m[i]);
    if (a > mmax) mmax = a;
  }
  if (mmax == 0u) {
    out.mask = mask_dark;
    return out;
  }
  // Bring the largest component to 15 bits: the squares then sum below 2^32 and one 32-bit
  // division per component gives the unit vector to 1/16384.
  const int sh = detail::bit_width_u64(mmax) - 15;
  std::int32_t q[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i)
    q[i] = static_cast<std::int32_t>(sh > 0 ? detail::shift_round(m[i], sh) : m[i] * (std::int64_t{1} << -sh));
  const std::uint32_t sum = static_cast<std::uint32_t>(q[0] * q[0]) +
                            static_cast<std::uint32_t>(q[1] * q[1]) +
                            static_cast<std::uint32_t>(q[2] * q[2]);
  std::uint32_t r = detail::isqrt_u32(sum);
  // Round the root to nearest: floor(sqrt) + 1 when sum > r^2 + r.
  if (sum - r * r > r) ++r;
  const std::int32_t ri = static_cast<std::int32_t>(r);
  std::int32_t n[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    const std::int32_t num = q[i] * normal_one_q14;
    n[i] = (num >= 0 ? num + ri / 2 : num - ri / 2) / ri;
    if (n[i] > normal_one_q14) n[i] = normal_one_q14;
    if (n[i] < -normal_one_q14) n[i] = -normal_one_q14;
  }
  const std::uint64_t rho_q24 = sh > 0 ? (std::uint64_t{r} << sh) : (std::uint64_t{r} >> -sh);
  const std::uint64_t albedo = (rho_q24 + (1u << 11)) >> 12;
  out.albedo_q12 = static_cast<std::uint16_t>(albedo > 65535u ? 65535u : albedo);
  if (static_cast<std::int64_t>(rho_q24) < s.min_albedo_q24) out.mask |= mask_dark;
  if (n[2] >= 0) out.mask |= mask_facing_away;
  if (out.mask == 0) {
    out.n.x = static_cast<std::int16_t>(n[0]);
    out.n.y = static_cast<std::int16_t>(n[1]);
    out.n.z = static_cast<std::int16_t>(n[2]);
  }
  return out;
}

/// The fixed-point per-pixel path (seed section 3.2): the three samples in DN (channel order
/// r, g, b), optional Beer-Lambert gains per light in Q14 (attenuation_lut; nullptr: none), the
/// normal, albedo and mask. Integer only: no float, no heap.
constexpr pixel_normal solve_pixel(const normal_setup& s, const std::int32_t sample_dn[3],
                                   const std::int32_t* gain_q14 = nullptr) noexcept {
  std::int32_t x[3] = {0, 0, 0};
  const std::uint8_t mask = classify_pixel(s, sample_dn, x);
  if (mask != 0) {
    pixel_normal out;
    out.mask = mask;
    return out;
  }
  return solve_signal(s, x, gain_q14);
}

/// The same decisions in double (host tests): samples in DN, gains as factors (nullptr: none).
inline pixel_normal_reference solve_pixel_reference(const normal_setup& s, const double sample_dn[3],
                                                    const double* gain = nullptr) noexcept {
  pixel_normal_reference out;
  double d[3];
  for (int c = 0; c < 3; ++c) {
    if (sample_dn[c] >= s.max_value) out.mask |= mask_saturated;
    d[c] = sample_dn[c] - s.backscatter_dn[c];
  }
  if (out.mask != 0) return out;
  double x[3];
  for (int k = 0; k < 3; ++k) {
    x[k] = s.unmix[k][0] * d[0] + s.unmix[k][1] * d[1] + s.unmix[k][2] * d[2];
    if (x[k] <= s.shadow_margin_dn)
      out.mask = static_cast<std::uint8_t>(out.mask | mask_shadowed | (mask_shadow_r << k));
  }
  if (out.mask != 0) return out;
  if (gain != nullptr)
    for (int k = 0; k < 3; ++k) x[k] *= gain[k];
  double m[3];
  for (int i = 0; i < 3; ++i) m[i] = s.solve[i][0] * x[0] + s.solve[i][1] * x[1] + s.solve[i][2] * x[2];
  const double rho = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
  if (!(rho > 0.0)) {
    out.mask = mask_dark;
    return out;
  }
  out.albedo = rho;
  if (rho < s.min_albedo) out.mask |= mask_dark;
  if (m[2] >= 0.0) out.mask |= mask_facing_away;
  if (out.mask == 0)
    for (int i = 0; i < 3; ++i) out.n[i] = m[i] / rho;
  return out;
}

/// Where solve_normals writes: caller-owned arrays of width_px x height_px pixels, row y at
/// y * stride_px. `albedo_q12` may be null.
struct normal_map {
  normal_q14* normals = nullptr;
  std::uint16_t* albedo_q12 = nullptr;
  std::uint8_t* mask = nullptr;
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t stride_px = 0;
};

/// Caller storage for the 3 x 3 smoothing of solve_normals: three rows of light signals and of
/// masks for images up to max_width_px wide (9 int32 and 3 bytes per pixel of width).
struct normal_smoothing {
  std::int32_t* signal_q8 = nullptr;  ///< 3 rows x max_width_px x 3 signals
  std::uint8_t* mask = nullptr;       ///< 3 rows x max_width_px
  std::int32_t max_width_px = 0;
};

/// normal_smoothing's storage for images up to MaxWidth px wide (36 KiB at 1024 px: static or
/// caller memory rather than a small stack).
template <std::int32_t MaxWidth>
struct normal_smoothing_storage {
  static_assert(MaxWidth > 0, "normal_smoothing_storage needs a positive width.");
  std::int32_t signal_q8[3 * 3 * MaxWidth] = {};
  std::uint8_t mask[3 * MaxWidth] = {};
  normal_smoothing view() noexcept { return normal_smoothing{signal_q8, mask, MaxWidth}; }
};

namespace detail {

/// Row access for both colour views: the three samples of pixel x of the current row.
template <typename Pixel>
struct rgb_row_reader {
  const Pixel* p[3] = {nullptr, nullptr, nullptr};
  int step = 1;
  void read(std::int32_t x, std::int32_t out[3]) const noexcept {
    out[0] = p[0][x * step];
    out[1] = p[1][x * step];
    out[2] = p[2][x * step];
  }
};

template <typename Pixel>
rgb_row_reader<Pixel> row_reader(const rgb_view<Pixel>& v, std::int32_t y) noexcept {
  rgb_row_reader<Pixel> r;
  const Pixel* row = v.row_ptr(y);
  for (int c = 0; c < 3; ++c) r.p[c] = row + v.sample_offset(static_cast<rgb_channel>(c));
  r.step = 3;
  return r;
}

template <typename Pixel>
rgb_row_reader<Pixel> row_reader(const planar_rgb_view<Pixel>& v, std::int32_t y) noexcept {
  rgb_row_reader<Pixel> r;
  for (int c = 0; c < 3; ++c) r.p[c] = v.plane(static_cast<rgb_channel>(c)).row_ptr(y);
  r.step = 1;
  return r;
}

template <typename View>
status check_normal_map(const normal_setup& s, const View& image, const normal_map& out) noexcept {
  if (image.bit_depth() != s.bit_depth) return status::invalid_argument;
  if (out.width_px != image.width_px() || out.height_px != image.height_px() ||
      out.stride_px < out.width_px)
    return status::invalid_argument;
  if (!image.empty() && (out.normals == nullptr || out.mask == nullptr))
    return status::invalid_argument;
  return status::ok;
}

/// The image loop; gains(x, y, g) fills the pixel's three Q14 gains and returns true, or
/// returns false for none.
template <typename View, typename GainFn>
status solve_image(const normal_setup& s, const View& image, const normal_map& out,
                   GainFn&& gains) noexcept {
  const status st = check_normal_map(s, image, out);
  if (st != status::ok) return st;
  for (std::int32_t y = 0; y < image.height_px(); ++y) {
    const auto row = row_reader(image, y);
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * out.stride_px;
    for (std::int32_t x = 0; x < image.width_px(); ++x) {
      std::int32_t sample[3];
      row.read(x, sample);
      std::int32_t g[3];
      const pixel_normal p = solve_pixel(s, sample, gains(x, y, g) ? g : nullptr);
      out.normals[o + x] = p.n;
      out.mask[o + x] = p.mask;
      if (out.albedo_q12 != nullptr) out.albedo_q12[o + x] = p.albedo_q12;
    }
  }
  return status::ok;
}

/// Reciprocals 65536 / n (rounded) for the neighbourhood means; the same factor on the three
/// signals of a pixel leaves the normal's direction exact.
inline constexpr std::int32_t mean_reciprocal_q16[10] = {0, 65536, 32768, 21845, 16384, 13107, 10923, 9362, 8192, 7282};

/// The image loop with the 3 x 3 mean of the light signals: every neighbour that passes
/// classify_pixel itself joins the mean; a pixel that fails keeps its own mask.
template <typename View, typename GainFn>
status solve_image_smoothed(const normal_setup& s, const View& image, const normal_map& out,
                            const normal_smoothing& sm, GainFn&& gains) noexcept {
  const status st = check_normal_map(s, image, out);
  if (st != status::ok) return st;
  const std::int32_t W = image.width_px(), H = image.height_px();
  if (image.empty()) return status::ok;
  if (sm.signal_q8 == nullptr || sm.mask == nullptr || sm.max_width_px < W) return status::invalid_argument;
  auto fill_row = [&](std::int32_t y) {
    const auto row = row_reader(image, y);
    const std::ptrdiff_t base = static_cast<std::ptrdiff_t>(y % 3) * W;
    for (std::int32_t x = 0; x < W; ++x) {
      std::int32_t sample[3];
      row.read(x, sample);
      sm.mask[base + x] = classify_pixel(s, sample, &sm.signal_q8[(base + x) * 3]);
    }
  };
  fill_row(0);
  if (H > 1) fill_row(1);
  for (std::int32_t y = 0; y < H; ++y) {
    if (y >= 1 && y + 1 < H) fill_row(y + 1);
    const std::int32_t y0 = y > 0 ? y - 1 : 0, y1 = y + 1 < H ? y + 1 : H - 1;
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * out.stride_px;
    for (std::int32_t x = 0; x < W; ++x) {
      const std::uint8_t own = sm.mask[static_cast<std::ptrdiff_t>(y % 3) * W + x];
      pixel_normal p;
      if (own != 0) {
        p.mask = own;
      } else {
        std::int64_t acc[3] = {0, 0, 0};
        int n = 0;
        const std::int32_t x0 = x > 0 ? x - 1 : 0, x1 = x + 1 < W ? x + 1 : W - 1;
        for (std::int32_t yy = y0; yy <= y1; ++yy) {
          const std::ptrdiff_t base = static_cast<std::ptrdiff_t>(yy % 3) * W;
          for (std::int32_t xx = x0; xx <= x1; ++xx) {
            if (sm.mask[base + xx] != 0) continue;
            const std::int32_t* v = &sm.signal_q8[(base + xx) * 3];
            acc[0] += v[0];
            acc[1] += v[1];
            acc[2] += v[2];
            ++n;
          }
        }
        const std::int32_t mean[3] = {
            static_cast<std::int32_t>(shift_round(acc[0] * mean_reciprocal_q16[n], 16)),
            static_cast<std::int32_t>(shift_round(acc[1] * mean_reciprocal_q16[n], 16)),
            static_cast<std::int32_t>(shift_round(acc[2] * mean_reciprocal_q16[n], 16))};
        std::int32_t g[3];
        p = solve_signal(s, mean, gains(x, y, g) ? g : nullptr);
      }
      out.normals[o + x] = p.n;
      out.mask[o + x] = p.mask;
      if (out.albedo_q12 != nullptr) out.albedo_q12[o + x] = p.albedo_q12;
    }
  }
  return status::ok;
}

}  // namespace detail

/// Normals of a whole image without attenuation correction (in air, or where the Beer-Lambert
/// term is folded into E). `image` is an rgb_view or planar_rgb_view of 8 or 16 bits whose bit
/// depth is the set-up's. Outcomes: ok; invalid_argument for a bit depth other than the
/// set-up's, an output of another size, a stride below the width or a null normals/mask array.
template <typename View>
status solve_normals(const normal_setup& s, const View& image, const normal_map& out) noexcept {
  return detail::solve_image(s, image, out, [](std::int32_t, std::int32_t, std::int32_t*) { return false; });
}

/// The same with the 3 x 3 mean of the light signals before the solve (a noise reduction by up
/// to 3 at the cost of a 3 px footprint): each pixel that passes the saturation and shadow tests
/// is solved from the mean signal of the neighbours (itself included) that pass them too; the
/// masks are exactly the unsmoothed ones for saturation and shadow. The mean of m = rho n over
/// neighbours of different albedo but the same normal is that normal, so albedo texture does
/// not bias it; across a crease it averages the faces. Outcomes: those of solve_normals, and
/// invalid_argument for a smoothing storage narrower than the image or null.
template <typename View>
status solve_normals(const normal_setup& s, const View& image, const normal_map& out,
                     const normal_smoothing& smoothing) noexcept {
  return detail::solve_image_smoothed(s, image, out, smoothing,
                                      [](std::int32_t, std::int32_t, std::int32_t*) { return false; });
}

}  // namespace photometric
}  // namespace ridgeline

#endif  // RIDGELINE_PHOTOMETRIC_NORMALS_HPP
