// ridgeline: triangulation of the sweep's laser centres (seed section 3.1's camera and laser
// plane model): a stripe centre (u, v) in pixels -> the undistorted camera ray
// (calib/camera_model.hpp, pixel_to_ray) -> its intersection with the laser plane of the frame
// (sweep::frame_plane) -> a camera-frame point in mm, with a status per point.
//
// Per laser point in double (the plane comes from calibration; a ray-plane intersection at
// 400 mm must stay well below 1 um of rounding); fixed-size Eigen inside, no heap.
#ifndef RIDGELINE_SWEEP_TRIANGULATE_HPP
#define RIDGELINE_SWEEP_TRIANGULATE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/stripe_point.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline {
namespace sweep {

/// What became of one centre.
enum class triangulation_status : std::uint8_t {
  ok = 0,            ///< the point is valid
  no_point,          ///< the line had no stripe centre (stripe_point::valid() false)
  undistort_failed,  ///< the pixel lies beyond the distortion's fold or Newton did not converge
  parallel,          ///< the ray lies in (or parallel to) the laser plane: |n . ray| < 1e-9 |ray|
  behind_camera,     ///< the plane meets the ray's line behind the camera (or at it): z <= 0
  bad_plane,         ///< the plane's normal is not finite or not of unit length (+-1e-6)
};

constexpr const char* to_string(triangulation_status s) noexcept {
  switch (s) {
    case triangulation_status::ok: return "ok";
    case triangulation_status::no_point: return "no stripe centre";
    case triangulation_status::undistort_failed: return "undistortion failed";
    case triangulation_status::parallel: return "ray parallel to the laser plane";
    case triangulation_status::behind_camera: return "intersection behind the camera";
    case triangulation_status::bad_plane: return "laser plane normal not unit";
  }
  return "unknown";
}

/// One triangulated point: X = (x, y, z) in the camera frame (X right, Y down, Z forward), mm.
/// The coordinates are 0 unless status is ok.
struct triangulated_point {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double z_mm = 0.0;
  triangulation_status status = triangulation_status::no_point;
  constexpr bool ok() const noexcept { return status == triangulation_status::ok; }
};

/// The camera-frame point where the ray of pixel (u_px, v_px) meets the plane n . X = d_mm.
/// The ray is undistorted with the camera's model (pixel_to_ray, default undistort_limits).
inline triangulated_point triangulate_px(const calib::camera_intrinsics& cam, const frame_plane& plane,
                                         double u_px, double v_px) noexcept {
  triangulated_point out;
  const double nn = plane.n[0] * plane.n[0] + plane.n[1] * plane.n[1] + plane.n[2] * plane.n[2];
  if (!(std::fabs(nn - 1.0) <= 2e-6) || !std::isfinite(plane.d_mm)) {
    out.status = triangulation_status::bad_plane;
    return out;
  }
  const result<Eigen::Vector3d> ray = calib::pixel_to_ray(cam, u_px, v_px);
  if (!ray) {
    out.status = triangulation_status::undistort_failed;
    return out;
  }
  const Eigen::Vector3d& r = *ray;  // (x, y, 1): z = 1, so the parameter s is the point's depth
  const double denom = plane.n[0] * r.x() + plane.n[1] * r.y() + plane.n[2] * r.z();
  if (!(std::fabs(denom) > 1e-9 * r.norm())) {
    out.status = triangulation_status::parallel;
    return out;
  }
  const double s = plane.d_mm / denom;
  if (!(s > 0.0)) {
    out.status = triangulation_status::behind_camera;
    return out;
  }
  out.x_mm = s * r.x();
  out.y_mm = s * r.y();
  out.z_mm = s;
  out.status = triangulation_status::ok;
  return out;
}

/// The pixel of a stripe centre: with axis rows, line `line` is image row v and the centre is
/// the column u = p.x; with axis cols, line is the column u and the centre is the row v = p.x.
inline void stripe_pixel(stripe_axis axis, std::int32_t line, const stripe_point& p, double& u_px,
                         double& v_px) noexcept {
  if (axis == stripe_axis::rows) {
    u_px = p.x.px();
    v_px = static_cast<double>(line);
  } else {
    u_px = static_cast<double>(line);
    v_px = p.x.px();
  }
}

/// triangulate_px of the centre `p` of line `line` (stripe_pixel); no_point when !p.valid().
/// Interpolated centres (gap repair) are triangulated like measured ones.
inline triangulated_point triangulate(const calib::camera_intrinsics& cam, const frame_plane& plane,
                                      stripe_axis axis, std::int32_t line, const stripe_point& p) noexcept {
  if (!p.valid()) return triangulated_point{};
  double u = 0.0, v = 0.0;
  stripe_pixel(axis, line, p, u, v);
  return triangulate_px(cam, plane, u, v);
}

/// A whole profile: points[i] is the centre of line first_line + i (as the extractor writes
/// them, frame_extractor::extract), out[i] its triangulation; count entries each (caller
/// storage). Returns the number of points with status ok; nothing is written for count 0 or
/// null arrays (returns 0).
inline std::size_t triangulate_profile(const calib::camera_intrinsics& cam, const frame_plane& plane,
                                       stripe_axis axis, const stripe_point* points, std::size_t count,
                                       triangulated_point* out, std::int32_t first_line = 0) noexcept {
  if (points == nullptr || out == nullptr) return 0;
  std::size_t ok = 0;
  for (std::size_t i = 0; i < count; ++i) {
    out[i] = triangulate(cam, plane, axis, first_line + static_cast<std::int32_t>(i), points[i]);
    if (out[i].ok()) ++ok;
  }
  return ok;
}

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_TRIANGULATE_HPP
