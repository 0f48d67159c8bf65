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

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_TYPES_HPP
