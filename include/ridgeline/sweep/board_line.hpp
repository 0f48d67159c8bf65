// ridgeline: the laser line on a flat calibration board (seed section 3.1). Where the laser
// plane meets a plane board, the 3-D line projects to a straight image line once the lens
// distortion is removed; the seed fits that line to the extracted centres so that the centres
// used for the laser-plane calibration lie exactly on it. Here:
//   1. every centre is undistorted to ideal pinhole pixels (fx x + cx, fy y + cy);
//   2. a robust start: least median of squares over up to 64 deterministic pairs of centres
//      (the line through each pair, scored by the median absolute perpendicular residual);
//   3. weighted total least squares (the smallest eigenvector of the weighted 2 x 2 scatter)
//      over the inliers, the inlier set re-decided from the fit's robust sigma until it stops
//      changing (at most max_rounds);
//   4. optionally the centres replaced by their perpendicular projections onto the line,
//      distorted back to image pixels.
// Departure from the seed: its text lost the fitting equations; a plain least-squares fit has
// no breakdown point, and a board frame holds glints and the dots' edges, so the fit is robust
// (LMedS start, 3 sigma rejection). Capacity MaxPoints centres (at most 65535; 28 bytes each
// on the stack: 56 KB at the default 2048); no heap.
#ifndef RIDGELINE_SWEEP_BOARD_LINE_HPP
#define RIDGELINE_SWEEP_BOARD_LINE_HPP

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace sweep {

struct board_line_options {
  /// A centre is an outlier when its undistorted residual exceeds
  /// max(min_outlier_px, k_sigma * sigma), sigma the robust scale of the residuals (LMedS start:
  /// 1.4826 (1 + 5 / (n - 2)) median |r|; later rounds: the inliers' RMS).
  double k_sigma = 3.0;
  double min_outlier_px = 0.3;
  /// If > 0, a fixed outlier threshold in px instead of the rule above.
  double fixed_outlier_px = 0.0;
  std::int32_t max_rounds = 8;
  std::size_t min_points = 5;   ///< fewer usable centres (or inliers) is invalid_argument
  bool project = false;         ///< replace the centres by their projections onto the line
};

/// The fitted line a u + b v = c in ideal (undistorted) pinhole pixels, a^2 + b^2 = 1.
struct board_line_fit {
  ridgeline::status status = ridgeline::status::invalid_argument;
  double a = 0.0, b = 1.0, c = 0.0;
  double rms_px = 0.0;             ///< RMS perpendicular residual of the inliers, ideal px
  double threshold_px = 0.0;       ///< the outlier threshold of the last round
  std::size_t inliers = 0;
  std::size_t outliers = 0;        ///< usable centres beyond the threshold
  std::size_t undistort_failed = 0;///< centres that could not be undistorted (not fitted)
  std::int32_t rounds = 0;
  constexpr bool ok() const noexcept { return status == ridgeline::status::ok; }
};

namespace detail {

inline bool tls_line(const double (*p)[2], const double* w, const std::uint8_t* use, std::size_t n, double& a,
                     double& b, double& c) noexcept {
  double sw = 0.0, mu = 0.0, mv = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    if (use[i]) { const double wi = w ? w[i] : 1.0; sw += wi; mu += wi * p[i][0]; mv += wi * p[i][1]; }
  if (!(sw > 0.0)) return false;
  mu /= sw;
  mv /= sw;
  double suu = 0.0, suv = 0.0, svv = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    if (use[i]) {
      const double wi = w ? w[i] : 1.0, du = p[i][0] - mu, dv = p[i][1] - mv;
      suu += wi * du * du; suv += wi * du * dv; svv += wi * dv * dv;
    }
  // The line direction is the eigenvector of the larger eigenvalue; the normal the smaller.
  const double tr = suu + svv, det = suu * svv - suv * suv;
  const double disc = std::sqrt(std::fmax(0.0, 0.25 * tr * tr - det));
  const double lmin = 0.5 * tr - disc, lmax = 0.5 * tr + disc;
  if (!(lmax > 0.0) || !(lmax - lmin > 1e-12 * lmax)) return false;  // a point, or no direction
  // The normal n solves (S - lmin I) n = 0: it is perpendicular to both rows of S - lmin I;
  // take the perpendicular of the row of larger norm.
  double x = -suv, y = suu - lmin;
  const double x1 = svv - lmin, y1 = -suv;
  if (x * x + y * y < x1 * x1 + y1 * y1) { x = x1; y = y1; }
  const double len = std::hypot(x, y);
  if (!(len > 0.0)) return false;
  a = x / len;
  b = y / len;
  c = a * mu + b * mv;
  return true;
}

}  // namespace detail

/// Fits the board line to `n` extracted centres (distorted image pixels; `weights` per centre,
/// may be null for equal weights, e.g. the stripe amplitudes). `residual_px` (may be null)
/// receives each centre's signed residual a u + b v - c in ideal pixels (NaN where the centre
/// could not be undistorted); `outlier` (may be null) 1 for an outlier or unusable centre.
/// With opt.project the centres are replaced in place by their projections onto the line,
/// distorted back (outliers included: they are moved onto the line; unusable ones are left).
/// Returns in fit.status: ok; invalid_argument (null centres, n > MaxPoints, fewer than
/// min_points usable centres or inliers); numeric_failure (all centres at one point).
template <std::size_t MaxPoints = 2048>
inline board_line_fit fit_board_line(const calib::camera_intrinsics& cam, calib::image_point* centres, std::size_t n,
                                     const double* weights = nullptr, double* residual_px = nullptr,
                                     std::uint8_t* outlier = nullptr,
                                     const board_line_options& opt = board_line_options{}) noexcept {
  static_assert(MaxPoints >= 2 && MaxPoints <= 65535, "fit_board_line holds 2 to 65535 centres.");
  board_line_fit fit;
  if (centres == nullptr || n > MaxPoints || opt.min_points < 2) return fit;
  double p[MaxPoints][2];
  std::uint8_t usable[MaxPoints];
  std::uint8_t in[MaxPoints];
  std::size_t nu = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const result<Eigen::Vector2d> x = calib::undistort_px(cam, centres[i].u_px, centres[i].v_px);
    const bool w_ok = weights == nullptr || (weights[i] > 0.0 && std::isfinite(weights[i]));
    usable[i] = x.has_value() && w_ok ? 1 : 0;
    if (!x.has_value()) ++fit.undistort_failed;
    if (usable[i]) {
      p[i][0] = cam.fx_px * x->x() + cam.cx_px;
      p[i][1] = cam.fy_px * x->y() + cam.cy_px;
      ++nu;
    } else {
      p[i][0] = p[i][1] = 0.0;
    }
  }
  if (nu < opt.min_points) return fit;

  // Index of the k-th usable centre.
  std::uint16_t idx[MaxPoints];
  {
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (usable[i]) idx[k++] = static_cast<std::uint16_t>(i);
  }
  // LMedS start over pairs (k, k + nu / 2 + j) spread along the line.
  double r[MaxPoints];
  double best_med = HUGE_VAL, ba = 0.0, bb = 1.0, bc = 0.0;
  const std::size_t pairs = nu < 64 ? nu : 64;
  for (std::size_t t = 0; t < pairs; ++t) {
    const std::size_t i = idx[(t * nu) / pairs / 2];
    const std::size_t j = idx[nu / 2 + (t * (nu - nu / 2)) / pairs];
    const double du = p[j][0] - p[i][0], dv = p[j][1] - p[i][1];
    const double len = std::hypot(du, dv);
    if (!(len > 1e-9)) continue;
    const double a = -dv / len, b = du / len, c = a * p[i][0] + b * p[i][1];
    for (std::size_t k = 0; k < nu; ++k) r[k] = std::fabs(a * p[idx[k]][0] + b * p[idx[k]][1] - c);
    std::nth_element(r, r + nu / 2, r + nu);
    if (r[nu / 2] < best_med) { best_med = r[nu / 2]; ba = a; bb = b; bc = c; }
  }
  if (!(best_med < HUGE_VAL)) { fit.status = status::numeric_failure; return fit; }
  double sigma = 1.4826 * (1.0 + 5.0 / static_cast<double>(nu > 2 ? nu - 2 : 1)) * best_med;
  double a = ba, b = bb, c = bc;
  for (std::size_t i = 0; i < n; ++i) in[i] = 0;
  bool changed = true;
  std::size_t ninl = 0;
  double thr = 0.0;
  while (changed && fit.rounds < opt.max_rounds) {
    ++fit.rounds;
    thr = opt.fixed_outlier_px > 0.0 ? opt.fixed_outlier_px : std::fmax(opt.min_outlier_px, opt.k_sigma * sigma);
    changed = false;
    ninl = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t v = usable[i] && std::fabs(a * p[i][0] + b * p[i][1] - c) <= thr ? 1 : 0;
      if (v != in[i]) changed = true;
      in[i] = v;
      ninl += v;
    }
    if (ninl < opt.min_points || ninl < 2) return fit;
    if (!detail::tls_line(p, weights, in, n, a, b, c)) { fit.status = status::numeric_failure; return fit; }
    double ss = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      if (in[i]) { const double e = a * p[i][0] + b * p[i][1] - c; ss += e * e; }
    sigma = std::sqrt(ss / static_cast<double>(ninl));
  }
  fit.status = status::ok;
  fit.a = a; fit.b = b; fit.c = c;
  fit.rms_px = sigma;
  fit.threshold_px = thr;
  fit.inliers = ninl;
  fit.outliers = nu - ninl;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = usable[i] ? a * p[i][0] + b * p[i][1] - c : HUGE_VAL;
    if (residual_px) residual_px[i] = usable[i] ? e : std::nan("");
    if (outlier) outlier[i] = in[i] ? 0 : 1;
    if (opt.project && usable[i]) {
      const double pu = p[i][0] - e * a, pv = p[i][1] - e * b;
      const Eigen::Vector2d q = calib::normalized_to_pixel(
          cam, Eigen::Vector2d((pu - cam.cx_px) / cam.fx_px, (pv - cam.cy_px) / cam.fy_px));
      centres[i].u_px = q.x();
      centres[i].v_px = q.y();
    }
  }
  return fit;
}

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_BOARD_LINE_HPP
