// ridgeline: which way the stripe runs through the image, and the ends of a line.
#ifndef RIDGELINE_EXTRACT_AXIS_HPP
#define RIDGELINE_EXTRACT_AXIS_HPP

#include <cstdint>

namespace ridgeline {

/// rows: the stripe crosses every image row once (a roughly vertical stripe); one point per row,
/// x is the column position. cols: the stripe crosses every column (a roughly horizontal stripe);
/// one point per column, x is the row position.
enum class stripe_axis : std::uint8_t { rows = 0, cols = 1 };

/// An end of an image line (spot_policy::leading_edge, calib::rising_end).
enum class line_end : std::uint8_t {
  low_x = 0,  ///< towards pixel 0
  high_x,     ///< towards the last pixel
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_AXIS_HPP
