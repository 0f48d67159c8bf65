// ridgeline: the camera model of calib/types.hpp in use: projection with Brown-Conrady
// distortion, undistortion with a stated convergence bound, pixel -> ray, ray-plane intersection.
#ifndef RIDGELINE_CALIB_CAMERA_MODEL_HPP
#define RIDGELINE_CALIB_CAMERA_MODEL_HPP

#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// A sub-pixel image position (column u, row v), pixel centres at integers.
struct image_point {
  double u_px = 0.0;
  double v_px = 0.0;
};

/// Applies the distortion of types.hpp to normalised undistorted coordinates (x, y).
inline Eigen::Vector2d distort_normalized(const camera_intrinsics& c, const Eigen::Vector2d& p) noexcept {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  return Eigen::Vector2d(x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x),
                         y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y);
}

/// d(x_d, y_d) / d(x, y) of distort_normalized.
inline Eigen::Matrix2d distortion_jacobian(const camera_intrinsics& c, const Eigen::Vector2d& p) noexcept {
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double dradial = c.k1 + r2 * (2.0 * c.k2 + 3.0 * r2 * c.k3);  // d radial / d r^2
  Eigen::Matrix2d j;
  j(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * c.p1 * y + 6.0 * c.p2 * x;
  j(0, 1) = 2.0 * x * y * dradial + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
  j(1, 0) = 2.0 * x * y * dradial + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
  j(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * c.p1 * y + 2.0 * c.p2 * x;
  return j;
}

/// Pixel of normalised undistorted coordinates: distortion, then u = fx x_d + cx, v = fy y_d + cy.
inline Eigen::Vector2d normalized_to_pixel(const camera_intrinsics& c, const Eigen::Vector2d& p) noexcept {
  const Eigen::Vector2d d = distort_normalized(c, p);
  return Eigen::Vector2d(c.fx_px * d.x() + c.cx_px, c.fy_px * d.y() + c.cy_px);
}

/// Projects a camera-frame point (mm) to pixels. invalid_argument when it is not in front of
/// the camera (z <= 0).
inline result<Eigen::Vector2d> project_px(const camera_intrinsics& c, const Eigen::Vector3d& x_cam_mm) noexcept {
  if (!(x_cam_mm.z() > 0.0)) return status::invalid_argument;
  return normalized_to_pixel(c, Eigen::Vector2d(x_cam_mm.x() / x_cam_mm.z(), x_cam_mm.y() / x_cam_mm.z()));
}

/// World (or board) point -> camera frame: X_cam = R X + t.
inline Eigen::Vector3d to_camera(const pose& world_to_camera, const Eigen::Vector3d& x_mm) noexcept {
  return world_to_camera.R * x_mm + world_to_camera.t_mm;
}
/// Camera point -> world (or board) frame: X = R^T (X_cam - t).
inline Eigen::Vector3d to_world(const pose& world_to_camera, const Eigen::Vector3d& x_cam_mm) noexcept {
  return world_to_camera.R.transpose() * (x_cam_mm - world_to_camera.t_mm);
}

/// Where the centroid of a circular dot appears (normalised coordinates, before distortion):
/// the image of a circle is an ellipse, and the ellipse's centre is NOT the image of the
/// circle's centre under perspective (the dots of a tilted board are off by up to 0.07 px at the
/// default test geometry, larger than the detection noise). The circle has centre
/// (x0_mm, y0_mm) and radius radius_mm in the plane z = 0 of a frame that R, t_mm map to the
/// camera. With that plane's homography H = [r1 r2 t] and the circle's dual conic
///   C* = [[x0^2 - r^2, x0 y0, x0], [x0 y0, y0^2 - r^2, y0], [x0, y0, 1]],
/// the ellipse centre is the pole of the line at infinity: c ~ H C* H^T (0, 0, 1)^T.
/// radius 0 gives the projected centre. The lens distortion then moves the centre as a point:
/// its effect on the centroid of a dot a few pixels wide is second order (checked against the
/// area centroid of the simulator's distorted outline). False when the circle is not wholly in
/// front of the camera.
inline bool circle_centre_normalized(const Eigen::Matrix3d& R, const Eigen::Vector3d& t_mm, double x0_mm,
                                     double y0_mm, double radius_mm, Eigen::Vector2d& out) noexcept {
  Eigen::Matrix3d H;
  H.col(0) = R.col(0);
  H.col(1) = R.col(1);
  H.col(2) = t_mm;
  const Eigen::Vector3d w = H.row(2).transpose();
  const double r2 = radius_mm * radius_mm;
  Eigen::Matrix3d dual;
  dual << x0_mm * x0_mm - r2, x0_mm * y0_mm, x0_mm, x0_mm * y0_mm, y0_mm * y0_mm - r2, y0_mm, x0_mm, y0_mm, 1.0;
  const Eigen::Vector3d c = H * (dual * w);
  if (!(c.z() > 1e-12) || !(w.dot(Eigen::Vector3d(x0_mm, y0_mm, 1.0)) > radius_mm * w.head<2>().norm())) return false;
  out = Eigen::Vector2d(c.x() / c.z(), c.y() / c.z());
  return true;
}

/// The convergence bound of undistortion. Newton's method on distort(x) = x_d from x = x_d stops
/// when a step is below `step_tolerance` (normalised units; 1e-12 is 1e-9 px at f = 1000 px);
/// it then also requires |distort(x) - x_d| < `residual_tolerance` and det(d distort / dx) > 0,
/// i.e. the point lies inside the region where the distortion is invertible (inside the "fold"
/// of a strong barrel distortion). More than `max_iterations` steps is a failure.
struct undistort_limits {
  double step_tolerance = 1e-12;
  double residual_tolerance = 1e-10;
  int max_iterations = 20;
};

/// Inverts the distortion: normalised distorted (x_d, y_d) -> undistorted (x, y).
/// Returns ok, or numeric_failure when the bound above is not met (no inverse: the point lies
/// beyond the fold, or Newton does not converge in max_iterations). `iterations`, when given,
/// receives the number of Newton steps taken.
inline status undistort_normalized(const camera_intrinsics& c, const Eigen::Vector2d& xd,
                                   Eigen::Vector2d& x_out, int* iterations = nullptr,
                                   const undistort_limits& lim = undistort_limits{}) noexcept {
  Eigen::Vector2d x = xd;
  for (int it = 1; it <= lim.max_iterations; ++it) {
    const Eigen::Matrix2d j = distortion_jacobian(c, x);
    const double det = j.determinant();
    if (!(det > 1e-12)) break;
    const Eigen::Vector2d step = j.inverse() * (distort_normalized(c, x) - xd);
    x -= step;
    if (!std::isfinite(x.x()) || !std::isfinite(x.y())) break;
    if (step.norm() < lim.step_tolerance) {
      if (iterations) *iterations = it;
      const bool inside = distortion_jacobian(c, x).determinant() > 0.0;
      const bool exact = (distort_normalized(c, x) - xd).norm() < lim.residual_tolerance;
      if (!inside || !exact) return status::numeric_failure;
      x_out = x;
      return status::ok;
    }
  }
  if (iterations) *iterations = lim.max_iterations;
  return status::numeric_failure;
}

/// Pixel -> normalised undistorted coordinates. numeric_failure as undistort_normalized.
inline result<Eigen::Vector2d> undistort_px(const camera_intrinsics& c, double u_px, double v_px,
                                            const undistort_limits& lim = undistort_limits{}) noexcept {
  if (!(c.fx_px != 0.0 && c.fy_px != 0.0)) return status::invalid_argument;
  const Eigen::Vector2d xd((u_px - c.cx_px) / c.fx_px, (v_px - c.cy_px) / c.fy_px);
  Eigen::Vector2d x;
  const status s = undistort_normalized(c, xd, x, nullptr, lim);
  if (s != status::ok) return s;
  return x;
}

/// The camera-frame ray direction (x, y, 1) of a pixel (not unit length; from the origin).
inline result<Eigen::Vector3d> pixel_to_ray(const camera_intrinsics& c, double u_px, double v_px,
                                            const undistort_limits& lim = undistort_limits{}) noexcept {
  const result<Eigen::Vector2d> x = undistort_px(c, u_px, v_px, lim);
  if (!x) return x.error();
  return Eigen::Vector3d(x->x(), x->y(), 1.0);
}

/// The point origin + s dir, s > 0, on the plane n . X = d (both in the same frame).
/// numeric_failure when the ray is parallel to the plane (|n . dir| < 1e-12 |dir|);
/// not_found when the plane lies behind the origin (s <= 0).
inline result<Eigen::Vector3d> intersect_ray_plane(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                                   const plane& pl) noexcept {
  const double denom = pl.n.dot(dir);
  if (!(std::fabs(denom) > 1e-12 * dir.norm())) return status::numeric_failure;
  const double s = (pl.d_mm - pl.n.dot(origin)) / denom;
  if (!(s > 0.0)) return status::not_found;
  return Eigen::Vector3d(origin + s * dir);
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_CAMERA_MODEL_HPP
