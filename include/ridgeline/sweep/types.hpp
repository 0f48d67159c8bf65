// ridgeline: the vocabulary of the laser sweep (the third seed,
// underwater-laser-triangulation-photometric-stereo.txt): a static camera, a laser plane that
// moves (rotates) from frame to frame across a static scene, one RGB frame per laser position.
//
// Data flow (docs/sweep.md):
//   RGB frames -> sweep/separation.hpp (laser-only grey image per frame, the background)
//              -> extract/ (the existing extractor: one centre per image row, or column)
//              -> sweep/ triangulation with the frame's laser plane (frame_plane)
//              -> photometric/ normals from the background -> fusion (host) -> dense depth.
// No Eigen here: these types run on a device.
#ifndef RIDGELINE_SWEEP_TYPES_HPP
#define RIDGELINE_SWEEP_TYPES_HPP

#include <cmath>
#include <cstdint>

namespace ridgeline {
namespace sweep {

/// The laser plane of one frame of the sweep: n . X = d_mm in the camera frame (X right, Y down,
/// Z forward, mm), |n| = 1. One line of the laser planes file (CSV `frame,nx,ny,nz,d_mm`,
/// io/laser_planes_file.hpp). Double: the planes come from calibration, and a ray-plane
/// intersection at 400 mm must stay well below 1 um of rounding.
struct frame_plane {
  std::int32_t frame = 0;  ///< the frame number n of frame_<n>.ppm
  double n[3] = {0.0, 0.0, 1.0};
  double d_mm = 0.0;
};

/// A laser plane rotating about a fixed axis (a galvanometer or stepper-driven line laser): the
/// model a rotating-laser calibration estimates from board frames (calib/, seed section 3.1) and
/// the simulator sweeps. The plane of frame n contains the axis (point axis_point_mm, unit
/// direction axis_dir) and has the normal normal_at_zero rotated about axis_dir by
/// angle0_rad + n * step_rad (right-handed). normal_at_zero is perpendicular to axis_dir.
struct rotating_laser {
  double axis_point_mm[3] = {0.0, 0.0, 0.0};
  double axis_dir[3] = {0.0, 1.0, 0.0};
  double normal_at_zero[3] = {1.0, 0.0, 0.0};
  double angle0_rad = 0.0;
  double step_rad = 0.0;  ///< the angle between two consecutive frames
};

/// The plane of frame `frame` of a rotating laser (Rodrigues' rotation of normal_at_zero about
/// axis_dir; axis_dir and normal_at_zero are taken as given: unit and perpendicular).
inline frame_plane plane_of_frame(const rotating_laser& l, std::int32_t frame) noexcept {
  const double a = l.angle0_rad + static_cast<double>(frame) * l.step_rad;
  const double c = std::cos(a), s = std::sin(a);
  const double* k = l.axis_dir;
  const double* v = l.normal_at_zero;
  const double kxv[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]};
  const double kdv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
  frame_plane p;
  p.frame = frame;
  for (int i = 0; i < 3; ++i) p.n[i] = v[i] * c + kxv[i] * s + k[i] * kdv * (1.0 - c);
  p.d_mm = p.n[0] * l.axis_point_mm[0] + p.n[1] * l.axis_point_mm[1] + p.n[2] * l.axis_point_mm[2];
  return p;
}

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_TYPES_HPP
