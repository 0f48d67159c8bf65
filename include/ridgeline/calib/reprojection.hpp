// ridgeline: the image of a board dot (or of a point) and its analytic derivatives with respect
// to the camera's intrinsics and the pose, for the calibration solvers' normal equations.
//
// Central differences need two model evaluations per parameter and observation (30 for the 15
// intrinsic and pose parameters, each with a Rodrigues rotation); the chain rule below costs
// about one evaluation and is exact. The model is camera_model.hpp's: the centroid of a circular
// dot appears at the ellipse centre c ~ H C* H^T (0, 0, 1)^T with H = [r1 r2 R e3 z + t] the
// homography of the plane Z = z (circle_centre_normalized), then Brown-Conrady distortion and
// u = fx x_d + cx, v = fy y_d + cy. Radius 0 is the plain projection of (x0, y0, z).
#ifndef RIDGELINE_CALIB_REPROJECTION_HPP
#define RIDGELINE_CALIB_REPROJECTION_HPP

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/types.hpp"

namespace ridgeline {
namespace calib {

/// A pose given by a rotation vector and a translation, with the rotation's derivatives.
struct pose_with_derivatives {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d dR[3] = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();

  void set(const Eigen::Vector3d& r_rad, const Eigen::Vector3d& t) noexcept {
    rotation_with_derivatives(r_rad, R, dR);
    t_mm = t;
  }
};

/// Parameter columns of dot_image's Jacobian.
namespace reprojection_column {
enum : int { fx, fy, cx, cy, k1, k2, k3, p1, p2, rx, ry, rz, tx, ty, tz, count };
}

/// The pixel where a dot of radius `radius_mm` centred at (x0_mm, y0_mm) on the plane Z = z_mm
/// of the pose's frame appears, and d(u, v) / d(fx, fy, cx, cy, k1, k2, k3, p1, p2, r, t) in
/// `J` (2 x 15, columns as reprojection_column). False (nothing written) when the dot is not
/// wholly in front of the camera.
inline bool dot_image(const camera_intrinsics& cam, const pose_with_derivatives& p, double x0_mm, double y0_mm,
                      double z_mm, double radius_mm, Eigen::Vector2d& uv,
                      Eigen::Matrix<double, 2, reprojection_column::count>& J) noexcept {
  Eigen::Matrix3d H;
  H.col(0) = p.R.col(0);
  H.col(1) = p.R.col(1);
  H.col(2) = p.R.col(2) * z_mm + p.t_mm;
  const Eigen::Vector3d w = H.row(2).transpose();
  const double r2c = radius_mm * radius_mm;
  Eigen::Matrix3d M;
  M << x0_mm * x0_mm - r2c, x0_mm * y0_mm, x0_mm, x0_mm * y0_mm, y0_mm * y0_mm - r2c, y0_mm, x0_mm, y0_mm, 1.0;
  const Eigen::Vector3d Mw = M * w;
  const Eigen::Vector3d c = H * Mw;
  if (!(c.z() > 1e-12) || !(w.dot(Eigen::Vector3d(x0_mm, y0_mm, 1.0)) > radius_mm * w.head<2>().norm())) return false;
  const double iz = 1.0 / c.z();
  const Eigen::Vector2d xn(c.x() * iz, c.y() * iz);
  // dc for dH: dH (M w) + H M (row 2 of dH)^T; d xn = (dc.xy - xn dc.z) / c.z.
  Eigen::Matrix<double, 2, 6> dxn;
  const Eigen::Matrix3d HM = H * M;
  for (int k = 0; k < 3; ++k) {
    Eigen::Matrix3d dH;
    dH.col(0) = p.dR[k].col(0);
    dH.col(1) = p.dR[k].col(1);
    dH.col(2) = p.dR[k].col(2) * z_mm;
    const Eigen::Vector3d dc = dH * Mw + HM * dH.row(2).transpose();
    dxn.col(k) = (dc.head<2>() - xn * dc.z()) * iz;
  }
  for (int k = 0; k < 3; ++k) {
    // dH = e_k e_3^T: the translation moves H's third column.
    Eigen::Vector3d dc = Eigen::Vector3d::Unit(k) * Mw.z();
    if (k == 2) dc += HM.col(2);
    dxn.col(3 + k) = (dc.head<2>() - xn * dc.z()) * iz;
  }
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const Eigen::Vector2d xd = distort_normalized(cam, xn);
  uv = Eigen::Vector2d(cam.fx_px * xd.x() + cam.cx_px, cam.fy_px * xd.y() + cam.cy_px);
  J.setZero();
  J(0, reprojection_column::fx) = xd.x();
  J(1, reprojection_column::fy) = xd.y();
  J(0, reprojection_column::cx) = 1.0;
  J(1, reprojection_column::cy) = 1.0;
  J(0, reprojection_column::k1) = cam.fx_px * x * r2;
  J(1, reprojection_column::k1) = cam.fy_px * y * r2;
  J(0, reprojection_column::k2) = cam.fx_px * x * r4;
  J(1, reprojection_column::k2) = cam.fy_px * y * r4;
  J(0, reprojection_column::k3) = cam.fx_px * x * r6;
  J(1, reprojection_column::k3) = cam.fy_px * y * r6;
  J(0, reprojection_column::p1) = cam.fx_px * 2.0 * x * y;
  J(1, reprojection_column::p1) = cam.fy_px * (r2 + 2.0 * y * y);
  J(0, reprojection_column::p2) = cam.fx_px * (r2 + 2.0 * x * x);
  J(1, reprojection_column::p2) = cam.fy_px * 2.0 * x * y;
  Eigen::Matrix2d Jd = distortion_jacobian(cam, xn);
  Jd.row(0) *= cam.fx_px;
  Jd.row(1) *= cam.fy_px;
  J.block<2, 6>(0, reprojection_column::rx) = Jd * dxn;
  return true;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_REPROJECTION_HPP
