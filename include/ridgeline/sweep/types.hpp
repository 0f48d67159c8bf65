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

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_TYPES_HPP
