// ridgeline: 3-D points from matched crossings of both cameras, with covariance and
// reprojection error (issue 14, item 4; the seed's "stereoscopic vision parallax method",
// seed section 2.3.4).
//
// Departure from the seed: instead of a disparity formula for a rectified pair, the optimal
// two-view triangulation of Hartley and Sturm (1997) in normalised coordinates, computed with
// Lindstrom's two-iteration solution ("Triangulation made easy", CVPR 2010, niter2), which
// reaches Hartley-Sturm's optimum to machine precision for image noise far below the baseline
// angle, without the degree-6 polynomial: the two normalised points are moved by the smallest
// total (x, y) displacement that satisfies the epipolar constraint x_r^T E x_l = 0,
// E = [t]x R (right_from_left), and the corrected rays are intersected. The rig needs no
// rectification and may have any toe-in or roll.
//  - Optimal here means in normalised coordinates with an isotropic error, not in pixels
//    weighted by each crossing's covariance; with equal focal lengths both sides and isotropic
//    crossing covariances the two coincide.
//  - Covariance: Sigma_X = J_l Sigma_l J_l^T + J_r Sigma_r J_r^T, the Jacobians of the whole
//    estimator (correction + intersection) with respect to each normalised point, by central
//    differences (step 1e-7; the estimator is smooth there), Sigma_l and Sigma_r from
//    stereo/undistort.hpp. First order: valid while the noise is small against the point's
//    distance times the baseline angle.
//  - Reprojection error: the distance, in pixels, between each camera's projection of X (with
//    distortion) and the measured crossing.
// Fixed-size Eigen only (no heap).
#ifndef RIDGELINE_STEREO_TRIANGULATE_HPP
#define RIDGELINE_STEREO_TRIANGULATE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"
#include "ridgeline/stereo/undistort.hpp"

namespace ridgeline {
namespace stereo {

/// The essential matrix E = [t]x R of the rig: x_r^T E x_l = 0 for the normalised homogeneous
/// coordinates of one point seen by both cameras.
inline Eigen::Matrix3d essential_matrix(const calib::pose& right_from_left) noexcept {
  const Eigen::Vector3d& t = right_from_left.t_mm;
  Eigen::Matrix3d tx;
  tx << 0.0, -t.z(), t.y(), t.z(), 0.0, -t.x(), -t.y(), t.x(), 0.0;
  return tx * right_from_left.R;
}

/// The depth (left camera Z, mm) at which the left ray through xl comes closest to the right
/// ray through xr, in the least-squares sense of x_r x (s R x_l + t) = 0; NaN when the rays are
/// parallel. Cheap; used by the matcher for its depth range.
inline double ray_depth_mm(const calib::pose& right_from_left, const Eigen::Vector3d& xl,
                           const Eigen::Vector3d& xr) noexcept {
  const Eigen::Vector3d z = xr.cross(right_from_left.R * xl);
  const double zz = z.squaredNorm();
  if (!(zz > 1e-24)) return std::nan("");
  return -z.dot(xr.cross(right_from_left.t_mm)) / zz * xl.z();
}

/// One triangulated crossing in the left camera frame (mm).
struct triangulated_point {
  Eigen::Vector3d X_mm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_mm2 = Eigen::Matrix3d::Zero();  ///< from both crossings' covariances
  double reprojection_left_px = 0.0;   ///< |project_left(X) - measured left crossing|
  double reprojection_right_px = 0.0;  ///< the same in the right image
};

namespace detail {

/// Lindstrom's niter2 on x_r^T E x_l = 0 (his x = x_r, x' = x_l), then the depth along the
/// corrected left ray. False for parallel rays.
inline bool optimal_point(const Eigen::Matrix3d& E, const calib::pose& rl, const Eigen::Vector2d& l,
                          const Eigen::Vector2d& r, Eigen::Vector3d& X) noexcept {
  const Eigen::Vector3d xl(l.x(), l.y(), 1.0), xr(r.x(), r.y(), 1.0);
  const Eigen::Matrix2d Et = E.topLeftCorner<2, 2>();
  Eigen::Vector2d n = (E * xl).head<2>();             // S E x'
  Eigen::Vector2d np = (E.transpose() * xr).head<2>();  // S E^T x
  const double a = n.dot(Et * np);
  const double b = 0.5 * (n.squaredNorm() + np.squaredNorm());
  const double c = xr.dot(E * xl);
  const double disc = b * b - a * c;
  if (!(disc >= 0.0) || !(b > 0.0)) return false;
  const double d = std::sqrt(disc);
  double lambda = c / (b + d);
  Eigen::Vector2d dx = lambda * n, dxp = lambda * np;
  n -= Et * dxp;
  np -= Et.transpose() * dx;
  const double nn = n.squaredNorm() + np.squaredNorm();
  if (!(nn > 0.0)) return false;
  lambda *= 2.0 * d / nn;
  dx = lambda * n;
  dxp = lambda * np;
  const Eigen::Vector3d cr(xr.x() - dx.x(), xr.y() - dx.y(), 1.0);
  const Eigen::Vector3d cl(xl.x() - dxp.x(), xl.y() - dxp.y(), 1.0);
  const double z = ray_depth_mm(rl, cl, cr);
  if (!std::isfinite(z)) return false;
  X = z * cl;
  return true;
}

}  // namespace detail

/// Triangulates one pair of normalised crossings (stereo/undistort.hpp) of `rig`.
/// Returns:
///  - ok: out holds X (left camera frame), its covariance and both reprojection errors;
///  - invalid_argument: a point is not valid (nothing written);
///  - numeric_failure: the rays are parallel, or the point lies behind either camera (no
///    physical intersection: a wrong match), nothing written.
[[nodiscard]] inline status triangulate(const stereo_rig& rig, const normalized_point& left,
                                        const normalized_point& right, triangulated_point& out) noexcept {
  if (!left.valid || !right.valid) return status::invalid_argument;
  const calib::pose& rl = rig.right_from_left;
  const Eigen::Matrix3d E = essential_matrix(rl);
  const Eigen::Vector2d l(left.x, left.y), r(right.x, right.y);
  Eigen::Vector3d X;
  if (!detail::optimal_point(E, rl, l, r, X)) return status::numeric_failure;
  const Eigen::Vector3d Xr = rl.R * X + rl.t_mm;
  if (!(X.z() > 0.0) || !(Xr.z() > 0.0)) return status::numeric_failure;

  // Jacobians by central differences, one normalised coordinate at a time.
  constexpr double h = 1e-7;
  Eigen::Matrix<double, 3, 4> J;
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector2d lp = l, lm = l, rp = r, rm = r;
    if (k < 2) {
      lp[k] += h;
      lm[k] -= h;
    } else {
      rp[k - 2] += h;
      rm[k - 2] -= h;
    }
    Eigen::Vector3d Xp, Xm;
    if (!detail::optimal_point(E, rl, lp, rp, Xp) || !detail::optimal_point(E, rl, lm, rm, Xm))
      return status::numeric_failure;
    J.col(k) = (Xp - Xm) / (2.0 * h);
  }
  Eigen::Matrix2d cl, cr;
  cl << left.cov_xx, left.cov_xy, left.cov_xy, left.cov_yy;
  cr << right.cov_xx, right.cov_xy, right.cov_xy, right.cov_yy;
  const Eigen::Matrix<double, 3, 2> Jl = J.leftCols<2>(), Jr = J.rightCols<2>();
  out.X_mm = X;
  out.cov_mm2 = Jl * cl * Jl.transpose() + Jr * cr * Jr.transpose();
  const Eigen::Vector2d pl = calib::normalized_to_pixel(rig.left.camera, Eigen::Vector2d(X.x() / X.z(), X.y() / X.z()));
  const Eigen::Vector2d ml = calib::normalized_to_pixel(rig.left.camera, l);
  const Eigen::Vector2d pr = calib::normalized_to_pixel(rig.right.camera, Eigen::Vector2d(Xr.x() / Xr.z(), Xr.y() / Xr.z()));
  const Eigen::Vector2d mr = calib::normalized_to_pixel(rig.right.camera, r);
  out.reprojection_left_px = (pl - ml).norm();
  out.reprojection_right_px = (pr - mr).norm();
  return status::ok;
}

}  // namespace stereo
}  // namespace ridgeline

#endif  // RIDGELINE_STEREO_TRIANGULATE_HPP
