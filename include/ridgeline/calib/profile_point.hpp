// ridgeline: the world point that calibration makes of a stripe point (profile_mapping.hpp),
// and that the depth map takes (depth/depth_map.hpp). It lives here, in the
// stage that produces it, so that the depth map depends on calibration's output and never the
// reverse. No Eigen: the depth map builds on a microcontroller.
#ifndef RIDGELINE_CALIB_PROFILE_POINT_HPP
#define RIDGELINE_CALIB_PROFILE_POINT_HPP

#include <cstdint>
#include <limits>

namespace ridgeline {

/// The height that marks no measurement: in a profile point's z_um and in a depth map cell.
constexpr std::int32_t depth_invalid_um = std::numeric_limits<std::int32_t>::min();

/// One calibrated point of a profile: X across the line and Z (height), micrometres. A point
/// whose z_um is depth_invalid_um is a missing measurement (skipped and counted).
struct profile_point_um {
  std::int32_t x_um = 0;
  std::int32_t z_um = depth_invalid_um;
};

}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_PROFILE_POINT_HPP
