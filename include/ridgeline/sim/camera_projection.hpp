// ridgeline: the simulator's own camera model: Brown-Conrady projection, its inverse and
// ray-plane geometry, written from the formulas of calib/types.hpp.
//
// The calibration solvers have their camera model in calib/; this one is deliberately separate
// so that simulated images and the solvers that are tested on them do not share code: a
// mistake in one is then caught by the other instead of cancelling out.
#ifndef RIDGELINE_SIM_CAMERA_PROJECTION_HPP
#define RIDGELINE_SIM_CAMERA_PROJECTION_HPP

#include <cmath>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"

namespace ridgeline::sim {

/// Applies the Brown-Conrady distortion of calib/types.hpp to normalised coordinates (x, y)
/// (unitless, x = X / Z, y = Y / Z), giving (xd, yd).
inline void distort_normalised(const calib::camera_intrinsics& c, double x, double y, double& xd,
                               double& yd) noexcept {
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  xd = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  yd = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
}

/// Inverts distort_normalised by Newton's method started at the (x, y) given (for example a
/// neighbouring pixel's solution). Returns true once a step is below tolerance (|dx| + |dy|,
/// unitless); false (x, y then hold the last iterate) when it does not converge within 20 steps
/// or meets a singular Jacobian, which happens only far outside any real lens's field of view.
inline bool undistort_normalised_from(const calib::camera_intrinsics& c, double xd, double yd, double& x,
                                      double& y, double tolerance) noexcept {
  for (int it = 0; it < 20; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    const double dradial = c.k1 + r2 * (2.0 * c.k2 + 3.0 * c.k3 * r2);  // d radial / d r^2
    const double fx = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x) - xd;
    const double fy = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y - yd;
    const double a = radial + 2.0 * x * x * dradial + 2.0 * c.p1 * y + 6.0 * c.p2 * x;
    const double b = 2.0 * x * y * dradial + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
    const double d = radial + 2.0 * y * y * dradial + 6.0 * c.p1 * y + 2.0 * c.p2 * x;
    const double det = a * d - b * b;
    if (!(std::fabs(det) > 1e-12)) return false;
    const double dx = (d * fx - b * fy) / det;
    const double dy = (a * fy - b * fx) / det;
    x -= dx;
    y -= dy;
    if (std::fabs(dx) + std::fabs(dy) < tolerance) return true;
  }
  return false;
}

/// Inverts distort_normalised by Newton's method started at (xd, yd). Returns false (x, y then
/// hold the last iterate) when it does not converge to 1e-13 within 20 steps or meets a
/// singular Jacobian, which happens only far outside any real lens's field of view.
inline bool undistort_normalised(const calib::camera_intrinsics& c, double xd, double yd, double& x,
                                 double& y) noexcept {
  x = xd;
  y = yd;
  return undistort_normalised_from(c, xd, yd, x, y, 1e-13);
}

/// Projects a camera-frame point (mm) to pixels. Returns false, leaving u and v unchanged,
/// when the point is not in front of the camera (z <= 1e-9 mm).
inline bool project_camera_point(const calib::camera_intrinsics& c, const Eigen::Vector3d& xc,
                                 double& u_px, double& v_px) noexcept {
  if (!(xc.z() > 1e-9)) return false;
  double xd = 0.0;
  double yd = 0.0;
  distort_normalised(c, xc.x() / xc.z(), xc.y() / xc.z(), xd, yd);
  u_px = c.fx_px * xd + c.cx_px;
  v_px = c.fy_px * yd + c.cy_px;
  return true;
}

/// The viewing ray of pixel (u, v) in the camera frame, as (x, y, 1) with (x, y) undistorted
/// normalised coordinates. false when the distortion cannot be inverted there.
inline bool pixel_ray(const calib::camera_intrinsics& c, double u_px, double v_px,
                      Eigen::Vector3d& ray) noexcept {
  double x = 0.0;
  double y = 0.0;
  if (!undistort_normalised(c, (u_px - c.cx_px) / c.fx_px, (v_px - c.cy_px) / c.fy_px, x, y))
    return false;
  ray = Eigen::Vector3d(x, y, 1.0);
  return true;
}

/// Where `ray` (from the camera centre) meets plane `pl` (camera frame). false when the ray
/// is parallel to the plane or meets it behind the camera.
inline bool intersect_ray_plane(const Eigen::Vector3d& ray, const calib::plane& pl,
                                Eigen::Vector3d& xc) noexcept {
  const double den = pl.n.dot(ray);
  if (!(std::fabs(den) > 1e-12)) return false;
  const double lambda = pl.d_mm / den;
  if (!(lambda > 0.0)) return false;
  xc = lambda * ray;
  return true;
}

/// A point of frame A mapped by pose a_to_camera: R X + t.
inline Eigen::Vector3d apply(const calib::pose& p, const Eigen::Vector3d& x) noexcept {
  return p.R * x + p.t_mm;
}

/// A camera-frame point mapped back into frame A: R^T (X - t).
inline Eigen::Vector3d apply_inverse(const calib::pose& p, const Eigen::Vector3d& xc) noexcept {
  return p.R.transpose() * (xc - p.t_mm);
}

/// A plane given in frame A, expressed in the camera frame of pose a_to_camera.
inline calib::plane transform_plane(const calib::pose& a_to_camera, const calib::plane& pl) noexcept {
  calib::plane out;
  out.n = a_to_camera.R * pl.n;
  out.d_mm = pl.d_mm + out.n.dot(a_to_camera.t_mm);
  return out;
}

/// The plane Z = 0 of frame A (a board's face) in the camera frame of pose a_to_camera.
inline calib::plane board_plane_in_camera(const calib::pose& a_to_camera) noexcept {
  calib::plane out;
  out.n = a_to_camera.R.col(2);
  out.d_mm = out.n.dot(a_to_camera.t_mm);
  return out;
}

/// Composition: first a_to_b, then b_to_c (X_c = R_bc (R_ab X + t_ab) + t_bc).
inline calib::pose compose(const calib::pose& a_to_b, const calib::pose& b_to_c) noexcept {
  calib::pose out;
  out.R = b_to_c.R * a_to_b.R;
  out.t_mm = b_to_c.R * a_to_b.t_mm + b_to_c.t_mm;
  return out;
}

/// A rotation by `angle_rad` about the unit axis `axis` (Rodrigues).
inline Eigen::Matrix3d axis_angle(const Eigen::Vector3d& axis, double angle_rad) noexcept {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  Eigen::Matrix3d k;
  k << 0.0, -axis.z(), axis.y(), axis.z(), 0.0, -axis.x(), -axis.y(), axis.x(), 0.0;
  return Eigen::Matrix3d::Identity() + s * k + (1.0 - c) * (k * k);
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CAMERA_PROJECTION_HPP
