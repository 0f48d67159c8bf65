// ridgeline: a calibrated pair of cameras (the second seed's binocular head).
//
// Frames: the world frame is the left camera's (X right, Y down, Z forward, mm). A point X in
// the left camera frame is X_right = R X + t_mm in the right camera's (right_from_left).
// Each camera is the Brown-Conrady model of calib/types.hpp (OpenCV convention), with the image
// size it was calibrated at. This is what the stereo calibration file holds
// ({"format": "ridgeline-stereo-calibration", "version": 1, ...}, io/stereo_file.hpp).
#ifndef RIDGELINE_STEREO_STEREO_RIG_HPP
#define RIDGELINE_STEREO_STEREO_RIG_HPP

#include <cstdint>

#include "ridgeline/calib/types.hpp"

namespace ridgeline {
namespace stereo {

/// One camera of the pair: its intrinsics and the image size they belong to.
struct camera_view {
  calib::camera_intrinsics camera{};
  std::int32_t width_px = 2048;
  std::int32_t height_px = 2048;
};

/// Both cameras and the pose of the right one relative to the left: X_right = R X_left + t_mm.
struct stereo_rig {
  camera_view left{};
  camera_view right{};
  calib::pose right_from_left{};
};

}  // namespace stereo
}  // namespace ridgeline

#endif  // RIDGELINE_STEREO_STEREO_RIG_HPP
