// ridgeline command-line tool: a picture of a float depth map (fuse's depth.png): viridis from
// the nearest to the farthest depth, unknown pixels black, and a colour bar on the right with
// its two ends labelled in mm (a 3 x 5 pixel digit font drawn at scale 2).
#ifndef RIDGELINE_TOOLS_DEPTH_PICTURE_HPP
#define RIDGELINE_TOOLS_DEPTH_PICTURE_HPP

#include <cstdint>
#include <vector>

namespace ridgeline::cli {

struct depth_picture {
  std::int32_t width_px = 0, height_px = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3, row by row
  double z_min_mm = 0.0, z_max_mm = 0.0;  ///< the colour bar's ends (the map's finite range)
};

/// The picture of `depth_mm` (width x height, NaN unknown): the map, a 10 px gap, a 16 px wide
/// bar (the farthest depth at the top), and the labels of the bar's ends beside it.
depth_picture render_depth_picture(std::int32_t width_px, std::int32_t height_px, const float* depth_mm);

}  // namespace ridgeline::cli

#endif  // RIDGELINE_TOOLS_DEPTH_PICTURE_HPP
