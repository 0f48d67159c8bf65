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

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CRAMER_RAO_HPP
