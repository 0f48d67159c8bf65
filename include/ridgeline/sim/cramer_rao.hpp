// ridgeline: the Cramer-Rao lower bound on the stripe centre of one row of a simulated frame.
//
// Model of one row (stripe_frame.hpp): mu_x = background + A * G_x(x0), where G_x is the
// unit-height Gaussian of std sigma integrated over pixel x. The noise of pixel x is taken as
// Gaussian with variance
//
//   var_x = noise_sigma_dn^2 + 1/12 (quantisation to integer DN) + (speckle_contrast * A G_x)^2
//
// and the centre x0 as the only unknown, so the Fisher information is
//
//   I(x0) = sum_x (d mu_x / d x0)^2 / var_x,   d mu_x / d x0 = A (exp(-l^2/2) - exp(-u^2/2)),
//
// with l, u = (x -+ 0.5 - x0) / sigma, and the bound on the standard deviation of any unbiased
// centre estimate is 1 / sqrt(I), in px. Knowing A, sigma and the background makes the bound
// slightly optimistic; for a symmetric profile the centre nearly decouples from them, so the
// difference is small. The information carried by the x0-dependence of the speckle variance is
// left out (using it would need the exact speckle statistics); the bound then applies to
// estimators that use the mean profile, as centroids and profile fits do.
#ifndef RIDGELINE_SIM_CRAMER_RAO_HPP
#define RIDGELINE_SIM_CRAMER_RAO_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/stripe_frame.hpp"

namespace ridgeline::sim {

/// Whether the bound describes the scenario: true when its only disturbances are noise
/// (additive noise, quantisation, speckle; dropout rows are simply skipped). False for an
/// invalid scenario, and when there is a reflection, a halo, glints, or saturation (noiseless
/// background plus the highest peak(y) reaching full scale): those bias the centre, and a
/// variance bound says nothing about bias. Occasional clipping of noise peaks is ignored.
inline bool crb_defined(const stripe_scenario& s) noexcept {
  if (validate(s) != status::ok) return false;
  if (s.reflection_ratio > 0.0 || s.halo_ratio > 0.0 || s.glint_count > 0) return false;
  const double half_width_px = 0.5 * (s.width_px - 1);
  const double max_background_dn = s.background_dn + std::fabs(s.background_gradient_dn_per_px) * half_width_px;
  const double max_peak_dn = s.peak_dn * (1.0 + s.intensity_modulation);
  return max_background_dn + max_peak_dn < static_cast<double>(full_scale_dn(s.bit_depth));
}

/// The Cramer-Rao bound on the standard deviation of the centre estimate of one row, px, for a
/// stripe of height peak_dn (DN) centred at x0_px in a row of s.width_px pixels, with the noise
/// of scenario s (its centre curve and dropouts are not used).
///
/// Returns the bound, or: status::invalid_argument when validate(s) fails, x0_px is not finite
/// or peak_dn is not > 0 and finite; status::unsupported when !crb_defined(s);
/// status::not_found when the stripe lies wholly outside the row (no information).
inline result<double> crb_row_std_px(const stripe_scenario& s, double x0_px,
                                     double peak_dn) noexcept {
  if (validate(s) != status::ok) return status::invalid_argument;
  if (!std::isfinite(x0_px) || !std::isfinite(peak_dn) || !(peak_dn > 0.0))
    return status::invalid_argument;
  if (!crb_defined(s)) return status::unsupported;
  const double sigma = s.sigma_px;
  const double base_var = s.noise_sigma_dn * s.noise_sigma_dn + 1.0 / 12.0;
  const double r = 10.0 * sigma + 3.0;  // beyond 10 sigma the derivative is below 1e-21 A
  const double first = std::ceil(x0_px - r) < 0.0 ? 0.0 : std::ceil(x0_px - r);
  const double last_px = static_cast<double>(s.width_px - 1);
  const double last = std::floor(x0_px + r) > last_px ? last_px : std::floor(x0_px + r);
  double info = 0.0;
  for (double x = first; x <= last; x += 1.0) {
    const double l = (x - 0.5 - x0_px) / sigma;
    const double u = (x + 0.5 - x0_px) / sigma;
    const double d_mu = peak_dn * (std::exp(-0.5 * l * l) - std::exp(-0.5 * u * u));
    double var = base_var;
    if (s.speckle_contrast > 0.0) {
      const double signal = s.speckle_contrast * peak_dn * pixel_gaussian(x, x0_px, sigma);
      var += signal * signal;
    }
    info += d_mu * d_mu / var;
  }
  if (!(info > 0.0)) return status::not_found;
  return 1.0 / std::sqrt(info);
}

/// crb_row_std_px() for one truth row (its x_px and peak_dn; s.sigma_px is the stripe width).
/// Returns status::not_found for a row whose truth is not present, otherwise as crb_row_std_px.
inline result<double> crb_row_std_px(const stripe_scenario& s, const truth_row& row) noexcept {
  if (!row.present) return status::not_found;
  return crb_row_std_px(s, row.x_px, row.peak_dn);
}

/// The root mean square of the per-row bound over the present rows of a frame, px:
/// sqrt(mean over present rows of crb_row_std_px^2). This is what the RMS centre error over
/// the frame of an efficient unbiased estimator would be.
///
/// Returns the bound, or: status::invalid_argument when truth is null with count > 0, or as
/// crb_row_std_px for a present row; status::unsupported when !crb_defined(s);
/// status::not_found when no row is present, or when a present row's stripe is outside the row.
inline result<double> crb_rms_px(const stripe_scenario& s, const truth_row* truth,
                                 std::size_t count) noexcept {
  if (truth == nullptr && count > 0) return status::invalid_argument;
  if (validate(s) != status::ok) return status::invalid_argument;
  if (!crb_defined(s)) return status::unsupported;
  double sum_sq = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (!truth[i].present) continue;
    const result<double> b = crb_row_std_px(s, truth[i].x_px, truth[i].peak_dn);
    if (!b) return b.error();
    sum_sq += b.value() * b.value();
    ++n;
  }
  if (n == 0) return status::not_found;
  return std::sqrt(sum_sq / static_cast<double>(n));
}

/// The Cramer-Rao bounds of the two-component model of one line (extract/two_component.hpp):
/// standard deviations of the centres (px) and heights (DN).
struct two_component_crb {
  double m1_px = 0.0;  ///< bound on the std of the first centre
  double m2_px = 0.0;  ///< bound on the std of the second centre
  double a1_dn = 0.0;  ///< bound on the std of the first height
  double a2_dn = 0.0;  ///< bound on the std of the second height
};

/// The Cramer-Rao bounds for mu_x = F + a1 G_x(m1) + a2 G_x(m2) over pixels first_px .. last_px,
/// G_x the unit-height Gaussian of std sigma_px integrated over pixel x (as rendered by
/// stripe_frame.hpp), with m1, m2, a1, a2 and the floor F unknown and sigma known, under
/// Gaussian noise of variance noise_sigma_dn^2 + 1/12 (quantisation) per pixel: the square
/// roots of the diagonal of the inverse of the 5 x 5 Fisher information
///   I_jk = sum_x (d mu_x / d theta_j)(d mu_x / d theta_k) / var,
///   d mu_x / d m = a (exp(-l^2/2) - exp(-u^2/2)), l, u = (x -+ 0.5 - m) / sigma,
///   d mu_x / d a = G_x(m), d mu_x / d F = 1.
/// Double precision, Gauss-Jordan with partial pivoting. Returns the bounds, or
/// status::invalid_argument (a value not finite, sigma_px or a height not > 0, noise < 0, fewer
/// than 5 pixels), status::not_found (the information is singular: the two centres coincide,
/// or a component lies outside the pixels, to double precision).
inline result<two_component_crb> crb_two_component(double m1_px, double a1_dn, double m2_px, double a2_dn,
                                                   double sigma_px, double noise_sigma_dn, std::int32_t first_px,
                                                   std::int32_t last_px) noexcept {
  const double v[] = {m1_px, a1_dn, m2_px, a2_dn, sigma_px, noise_sigma_dn};
  for (double x : v)
    if (!std::isfinite(x)) return status::invalid_argument;
  if (!(sigma_px > 0.0) || !(a1_dn > 0.0) || !(a2_dn > 0.0) || noise_sigma_dn < 0.0 || last_px - first_px + 1 < 5)
    return status::invalid_argument;
  const double var = noise_sigma_dn * noise_sigma_dn + 1.0 / 12.0;
  double f[5][10] = {};  // [information | identity]
  for (std::int32_t px = first_px; px <= last_px; ++px) {
    const double x = static_cast<double>(px);
    const double l1 = (x - 0.5 - m1_px) / sigma_px, u1 = (x + 0.5 - m1_px) / sigma_px;
    const double l2 = (x - 0.5 - m2_px) / sigma_px, u2 = (x + 0.5 - m2_px) / sigma_px;
    const double d[5] = {a1_dn * (std::exp(-0.5 * l1 * l1) - std::exp(-0.5 * u1 * u1)),
                         a2_dn * (std::exp(-0.5 * l2 * l2) - std::exp(-0.5 * u2 * u2)),
                         pixel_gaussian(x, m1_px, sigma_px), pixel_gaussian(x, m2_px, sigma_px), 1.0};
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 5; ++k) f[j][k] += d[j] * d[k] / var;
  }
  for (int j = 0; j < 5; ++j) f[j][5 + j] = 1.0;
  double scale = 0.0;
  for (int j = 0; j < 5; ++j) scale = f[j][j] > scale ? f[j][j] : scale;
  for (int c = 0; c < 5; ++c) {
    int piv = c;
    for (int r = c + 1; r < 5; ++r)
      if (std::fabs(f[r][c]) > std::fabs(f[piv][c])) piv = r;
    if (!(std::fabs(f[piv][c]) > 1e-13 * scale)) return status::not_found;
    if (piv != c)
      for (int k = 0; k < 10; ++k) {
        const double t = f[c][k];
        f[c][k] = f[piv][k];
        f[piv][k] = t;
      }
    const double inv = 1.0 / f[c][c];
    for (int k = 0; k < 10; ++k) f[c][k] *= inv;
    for (int r = 0; r < 5; ++r) {
      if (r == c) continue;
      const double m = f[r][c];
      for (int k = 0; k < 10; ++k) f[r][k] -= m * f[c][k];
    }
  }
  const double diag[4] = {f[0][5], f[1][6], f[2][7], f[3][8]};
  for (double x : diag)
    if (!(x > 0.0)) return status::not_found;
  two_component_crb out;
  out.m1_px = std::sqrt(diag[0]);
  out.m2_px = std::sqrt(diag[1]);
  out.a1_dn = std::sqrt(diag[2]);
  out.a2_dn = std::sqrt(diag[3]);
  return out;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CRAMER_RAO_HPP
