// Test helper: the Brown-Conrady camera written out again (not sim/camera_projection.hpp or
// calib/camera_model.hpp), so the simulators' tests check them against an independent copy.
// Shared by sim/grid_scene_test.cpp and sim/sweep_scene_test.cpp.
#ifndef RIDGELINE_TESTS_SIM_INDEPENDENT_CAMERA_HPP
#define RIDGELINE_TESTS_SIM_INDEPENDENT_CAMERA_HPP

#include <cmath>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"

namespace ridgeline_test {

/// The pixel of a camera-frame point.
inline Eigen::Vector2d independent_project(const ridgeline::calib::camera_intrinsics& c, const Eigen::Vector3d& p) {
  const double x = p.x() / p.z();
  const double y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double rad = 1.0 + c.k1 * r2 + c.k2 * r4 + c.k3 * r4 * r2;
  const double xd = x * rad + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  const double yd = y * rad + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
  return Eigen::Vector2d(c.fx_px * xd + c.cx_px, c.fy_px * yd + c.cy_px);
}

/// Its inverse by fixed-point iteration (a different method from the simulators' Newton): the
/// camera-frame ray (x, y, 1) of pixel (u, v).
inline Eigen::Vector3d independent_ray(const ridgeline::calib::camera_intrinsics& c, double u, double v) {
  const double xd = (u - c.cx_px) / c.fx_px;
  const double yd = (v - c.cy_px) / c.fy_px;
  double x = xd;
  double y = yd;
  for (int it = 0; it < 500; ++it) {
    const double r2 = x * x + y * y;
    const double rad = 1.0 + c.k1 * r2 + c.k2 * r2 * r2 + c.k3 * r2 * r2 * r2;
    const double tx = 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
    const double ty = c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
    const double xn = (xd - tx) / rad;
    const double yn = (yd - ty) / rad;
    const bool done = std::fabs(xn - x) + std::fabs(yn - y) < 1e-15;
    x = xn;
    y = yn;
    if (done) break;
  }
  return Eigen::Vector3d(x, y, 1.0);
}

}  // namespace ridgeline_test

#endif  // RIDGELINE_TESTS_SIM_INDEPENDENT_CAMERA_HPP
