// ridgeline: crossings from pixels to normalised undistorted coordinates, with covariance
// (issue 14, item 4: "undistortion with both cameras' models").
//
// x = D^-1((u - cx) / fx, (v - cy) / fy) by calib/camera_model.hpp's Newton inversion (and its
// convergence bound); the covariance is carried by the Jacobian of that map,
//   d x / d (u, v) = J_D(x)^-1 diag(1 / fx, 1 / fy),   Sigma_x = A Sigma_px A^T,
// J_D the distortion's Jacobian at the undistorted point (calib::distortion_jacobian).
// The seed (section 2.3.4) matches and reconstructs without stating the lens model; this is the
// Brown-Conrady model of calib/types.hpp.
#ifndef RIDGELINE_STEREO_UNDISTORT_HPP
#define RIDGELINE_STEREO_UNDISTORT_HPP

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/types.hpp"

namespace ridgeline {
namespace stereo {

/// One crossing in normalised undistorted coordinates (x = X / Z, y = Y / Z of its ray in the
/// camera frame) with its covariance (normalised units squared). valid is false where the
/// distortion has no inverse (beyond the fold of a strong barrel lens) or the crossing's
/// refine_outcome is not ok; x, y and the covariance are then zero.
struct normalized_point {
  double x = 0.0;
  double y = 0.0;
  double cov_xx = 0.0;
  double cov_xy = 0.0;
  double cov_yy = 0.0;
  bool valid = false;
};

/// Undistorts one pixel position with covariance (px^2). Returns ok, invalid_argument (zero
/// focal length) or numeric_failure (no inverse there: calib::undistort_normalized); out is
/// written only on ok (valid = true).
[[nodiscard]] inline status undistort_point(const calib::camera_intrinsics& c, double u_px, double v_px,
                                            double cov_uu_px2, double cov_uv_px2, double cov_vv_px2,
                                            normalized_point& out) noexcept {
  if (!(c.fx_px != 0.0 && c.fy_px != 0.0)) return status::invalid_argument;
  const Eigen::Vector2d xd((u_px - c.cx_px) / c.fx_px, (v_px - c.cy_px) / c.fy_px);
  Eigen::Vector2d x;
  const status s = calib::undistort_normalized(c, xd, x);
  if (s != status::ok) return s;
  Eigen::Matrix2d a = calib::distortion_jacobian(c, x).inverse();
  a.col(0) /= c.fx_px;
  a.col(1) /= c.fy_px;
  Eigen::Matrix2d cov_px;
  cov_px << cov_uu_px2, cov_uv_px2, cov_uv_px2, cov_vv_px2;
  const Eigen::Matrix2d cov = a * cov_px * a.transpose();
  out.x = x.x();
  out.y = x.y();
  out.cov_xx = cov(0, 0);
  out.cov_xy = 0.5 * (cov(0, 1) + cov(1, 0));
  out.cov_yy = cov(1, 1);
  out.valid = true;
  return status::ok;
}

/// Undistorts n crossings into out[0..n). Crossings that cannot be undistorted (or whose
/// outcome is not ok) get valid = false and are counted in *failed when failed is not null.
/// Returns ok, or invalid_argument (null pointers with n > 0, or a zero focal length; nothing
/// written).
[[nodiscard]] inline status undistort_crossings(const calib::camera_intrinsics& c, const grid::crossing_point* points,
                                                std::size_t n, normalized_point* out,
                                                std::size_t* failed = nullptr) noexcept {
  if (n > 0 && (points == nullptr || out == nullptr)) return status::invalid_argument;
  if (!(c.fx_px != 0.0 && c.fy_px != 0.0)) return status::invalid_argument;
  std::size_t bad = 0;
  for (std::size_t k = 0; k < n; ++k) {
    out[k] = normalized_point{};
    const grid::crossing_point& p = points[k];
    if (p.outcome != grid::refine_outcome::ok ||
        undistort_point(c, p.u_px, p.v_px, p.cov_uu_px2, p.cov_uv_px2, p.cov_vv_px2, out[k]) != status::ok) {
      out[k] = normalized_point{};
      ++bad;
    }
  }
  if (failed) *failed = bad;
  return status::ok;
}

}  // namespace stereo
}  // namespace ridgeline

#endif  // RIDGELINE_STEREO_UNDISTORT_HPP
