// ridgeline: the vocabulary of calibration, shared by the simulator, board detection, the
// solvers and the runtime mapping.
//
// Frames and units:
//  - Image: pixels, (u, v) = (column, row), pixel centres at integer coordinates.
//  - World (platform) frame: millimetres, Z up; Z = 0 is the board plane at the first step of
//    the lifting-platform sequence; X and Y follow the board's columns and rows (the board
//    frame; calib/output_frame.hpp re-expresses a calibration in the profiler frame, X along
//    the laser line).
//  - Camera frame: millimetres, x right, y down, z along the optical axis.
//  - A pose maps world to camera: X_cam = R * X_world + t.
// Distortion is Brown-Conrady as most tools use it: with (x, y) normalised undistorted
// coordinates and r^2 = x^2 + y^2,
//   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy.
#ifndef RIDGELINE_CALIB_TYPES_HPP
#define RIDGELINE_CALIB_TYPES_HPP

#include <cstdint>

#include <Eigen/Core>

namespace ridgeline {
namespace calib {

/// A calibration board with a rectangular grid of circular dots: dot (row, col) has its centre
/// at X = col * pitch_mm, Y = row * pitch_mm on the board plane.
struct dot_grid_board {
  std::int32_t rows = 7;
  std::int32_t cols = 9;
  double pitch_mm = 5.0;
  double dot_diameter_mm = 2.5;
};

/// One detected dot: its grid index and its sub-pixel image centre.
struct board_dot {
  std::int16_t row = 0;
  std::int16_t col = 0;
  double u_px = 0.0;
  double v_px = 0.0;
};

/// Pinhole intrinsics with Brown-Conrady distortion (see the header comment).
struct camera_intrinsics {
  double fx_px = 1000.0;
  double fy_px = 1000.0;
  double cx_px = 320.0;
  double cy_px = 240.0;
  double k1 = 0.0, k2 = 0.0, k3 = 0.0;
  double p1 = 0.0, p2 = 0.0;
};

/// A rigid transform from world (or board) to camera: X_cam = R X + t, t in mm.
struct pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
};

/// A plane n . X = d_mm with |n| = 1, in whichever frame the owner states.
struct plane {
  Eigen::Vector3d n = Eigen::Vector3d(0.0, 0.0, 1.0);
  double d_mm = 0.0;
};

/// What the sensor head needs to turn a stripe centre (u, v) into a world point: the camera,
/// its pose in the world (platform) frame, and the laser plane in the camera frame.
struct sensor_calibration {
  camera_intrinsics camera{};
  pose world_to_camera{};
  plane laser_in_camera{};
  std::int32_t image_width_px = 640;
  std::int32_t image_height_px = 480;
};

/// Why a calibration was rejected or failed (the report's `issue`).
enum class calib_issue : std::uint8_t {
  none,
  bad_board,            ///< rows or cols < 2 or pitch <= 0 (invalid_argument)
  bad_image_size,       ///< width or height <= 0 (invalid_argument)
  too_few_steps,        ///< fewer steps (or poses) than the method needs (invalid_argument)
  too_many_steps,       ///< more than the fixed capacity (too_large)
  equal_z,              ///< two steps at the same Z (within 1e-6 mm) (invalid_argument)
  too_few_dots,         ///< a step or pose with fewer dots than min_dots (invalid_argument)
  dot_out_of_board,     ///< a dot index outside the board (invalid_argument)
  collinear_dots,       ///< a step's dots do not span the board plane (invalid_argument)
  workspace_too_small,  ///< more stripe points than the workspace holds (too_large)
  too_few_stripe_points,///< fewer than 3 stripe points survived interpolation (invalid_argument)
  stripe_collinear,     ///< the stripe points do not span a plane (invalid_argument)
  parallel_poses,       ///< two-step: the board poses are (near) parallel (invalid_argument)
  bad_world_pose,       ///< two-step: the world pose index is out of range (invalid_argument)
  init_failed,          ///< the linear initialisation failed (numeric_failure)
  refinement_failed,    ///< LM did not converge or met a singular system (numeric_failure)
};

constexpr const char* to_string(calib_issue i) noexcept {
  switch (i) {
    case calib_issue::none: return "ok";
    case calib_issue::bad_board: return "board needs >= 2 rows and columns and a positive pitch";
    case calib_issue::bad_image_size: return "image size must be positive";
    case calib_issue::too_few_steps: return "too few steps or poses";
    case calib_issue::too_many_steps: return "more steps or poses than the capacity";
    case calib_issue::equal_z: return "two steps at the same Z";
    case calib_issue::too_few_dots: return "too few dots at a step or pose";
    case calib_issue::dot_out_of_board: return "a dot index lies outside the board";
    case calib_issue::collinear_dots: return "the dots of a step or pose are collinear";
    case calib_issue::workspace_too_small: return "more stripe points than the workspace holds";
    case calib_issue::too_few_stripe_points: return "too few stripe points could be interpolated";
    case calib_issue::stripe_collinear: return "the stripe points do not span a plane";
    case calib_issue::parallel_poses: return "the board poses are parallel";
    case calib_issue::bad_world_pose: return "world pose index out of range";
    case calib_issue::init_failed: return "linear initialisation failed";
    case calib_issue::refinement_failed: return "refinement did not converge";
  }
  return "unknown";
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_TYPES_HPP
