// ridgeline: the world frame a calibration's points come out in, and re-expressing a
// calibration in the profiler frame.
//
// The solvers give the board frame (types.hpp): X along the board's columns, Y along its rows,
// Z up, Z = 0 on the board at the first step (or on the world board). How the board lay on the
// platform then decides where X points: on a rig whose laser line runs along the board's rows,
// X is across the line. The profiler frame depends on the sensor alone (seen from above, +Y
// away from the camera):
//
//              Y  (across the line, away from the camera)
//              ^
//              |
//   -----------O-----------> X   the laser line on Z = 0 (Y = 0 along it); Z up, out of
//              |                 the page; O: X = 0, level with the point where the optical
//            [cam]               axis meets the laser plane
//
//  - Z: as in the board frame (up, 0 on the first step's board); the change is a rotation about
//    Z and a shift in X and Y, so heights are the same in both frames;
//  - Y: the horizontal part of the laser plane's normal, oriented away from the camera (the
//    camera centre on the plane's negative side); Y = 0 where the laser plane meets Z = 0, so a
//    vertical laser plane is Y = 0 and one tilted by a from the vertical Y = Z tan(a);
//  - X = Y x Z, along the laser line (right-handed, Z up): to the right for someone behind the
//    camera looking across the line; X = 0 at the point where the optical axis (the ray
//    through the principal point cx, cy) meets the laser plane, the middle of the camera's
//    view of the line.
#ifndef RIDGELINE_CALIB_OUTPUT_FRAME_HPP
#define RIDGELINE_CALIB_OUTPUT_FRAME_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/enum_names.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// The world frame of a calibration (the header comment describes both).
enum class output_frame : std::uint8_t {
  board = 0,  ///< the solvers' frame: the board's columns, rows and normal
  profiler,   ///< X along the laser line, Y across it (away from the camera), Z up
};

constexpr const char* to_string(output_frame f) noexcept {
  switch (f) {
    case output_frame::board: return "board";
    case output_frame::profiler: return "profiler";
  }
  return "unknown";
}

/// The frame named `name` ("board", "profiler", as to_string writes them) into `out`; false (out
/// unchanged) for any other text or null.
constexpr bool output_frame_from_string(const char* name, output_frame& out) noexcept {
  return enum_from_string(name, output_frame::profiler, out);
}

/// Below this horizontal part of the laser plane's unit normal (the sine of the angle between
/// the plane and the platform: 0.06 degrees) the plane counts as parallel to the platform.
inline constexpr double profiler_min_plane_tilt = 1e-3;

/// The rigid change from the calibration's world frame (the board frame, or any frame with Z up
/// and Z = 0 on the platform) to the profiler frame: X_profiler = R X_world + t_mm, R a
/// rotation about Z, t_mm.z() = 0. Applied to a calibration already in the profiler frame it
/// gives the identity (to rounding). Errors, nothing computed:
///  - invalid_argument: the laser normal is not a finite unit vector (|n| off 1 by more than
///    1e-6), or the pose is not finite;
///  - numeric_failure: the laser plane is parallel to the platform (profiler_min_plane_tilt:
///    its line on the platform, and so X and Y, are undefined), or passes through the camera
///    centre (|d_mm| < 1e-9 mm: the camera sees it edge on, nothing can be triangulated);
///  - not_found: the optical axis does not meet the laser plane in front of the camera (it is
///    parallel to it, or the plane lies behind), so X = 0 is undefined.
inline result<pose> world_to_profiler(const sensor_calibration& cal) noexcept {
  const Eigen::Matrix3d& R = cal.world_to_camera.R;
  const Eigen::Vector3d& t = cal.world_to_camera.t_mm;
  Eigen::Vector3d n_cam = cal.laser_in_camera.n;
  double d_cam = cal.laser_in_camera.d_mm;
  if (!R.allFinite() || !t.allFinite() || !n_cam.allFinite() || !std::isfinite(d_cam) ||
      !(std::fabs(n_cam.norm() - 1.0) <= 1e-6))
    return status::invalid_argument;
  if (!(std::fabs(d_cam) >= 1e-9)) return status::numeric_failure;
  // The camera centre (the camera frame's origin) on the negative side: n . 0 - d < 0.
  if (d_cam < 0.0) {
    n_cam = -n_cam;
    d_cam = -d_cam;
  }
  // The plane in the world frame: (R^T n) . X = d - n . t.
  const Eigen::Vector3d n_w = R.transpose() * n_cam;
  const double d_w = d_cam - n_cam.dot(t);
  const double h = std::hypot(n_w.x(), n_w.y());
  if (!(h >= profiler_min_plane_tilt)) return status::numeric_failure;
  const Eigen::Vector3d y_axis(n_w.x() / h, n_w.y() / h, 0.0);
  const Eigen::Vector3d x_axis(y_axis.y(), -y_axis.x(), 0.0);  // Y x Z
  // X = 0: the optical axis (0, 0, s) meets n . X = d at s = d / n_z.
  if (!(n_cam.z() > 1e-9)) return status::not_found;
  const Eigen::Vector3d axis_point_cam(0.0, 0.0, d_cam / n_cam.z());
  const Eigen::Vector3d axis_point_w = R.transpose() * (axis_point_cam - t);
  // The origin: on the laser line at Z = 0 (h Y_axis . o = d_w), level with that point in X.
  const Eigen::Vector3d origin = (d_w / h) * y_axis + x_axis.dot(axis_point_w) * x_axis;
  pose p;
  p.R.row(0) = x_axis.transpose();
  p.R.row(1) = y_axis.transpose();
  p.R.row(2) = Eigen::Vector3d::UnitZ().transpose();
  p.t_mm = -(p.R * origin);
  return p;
}

/// `cal` (in its world frame, the board frame as the solvers give it) re-expressed in `frame`
/// into `out`: world_to_camera composed with the inverse of world_to_profiler; the camera, the
/// laser plane (camera frame) and the image size are unchanged, so a pixel maps to the same
/// physical point, with coordinates X_profiler = R X_world + t_mm. output_frame::board copies
/// `cal`. The errors of world_to_profiler (out unchanged), or invalid_argument for a value
/// that is not an output_frame. `out` may be `cal`.
inline status express_in_frame(const sensor_calibration& cal, output_frame frame, sensor_calibration& out) noexcept {
  if (frame == output_frame::board) {
    out = cal;
    return status::ok;
  }
  if (frame != output_frame::profiler) return status::invalid_argument;
  const result<pose> change = world_to_profiler(cal);
  if (!change) return change.error();
  // X_cam = R X_w + t and X_w = C^T (X_p - c): X_cam = (R C^T) X_p + (t - R C^T c).
  sensor_calibration r = cal;
  r.world_to_camera.R = cal.world_to_camera.R * change->R.transpose();
  r.world_to_camera.t_mm = cal.world_to_camera.t_mm - r.world_to_camera.R * change->t_mm;
  out = r;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_OUTPUT_FRAME_HPP
