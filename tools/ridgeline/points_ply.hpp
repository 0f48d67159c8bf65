// ridgeline command-line tool: the ASCII PLY point files of `grid` and `fuse` (points.ply): a
// header with a comment line and "element vertex N", float x y z, then "x y z" per point in mm
// with 4 decimals.
#ifndef RIDGELINE_TOOLS_POINTS_PLY_HPP
#define RIDGELINE_TOOLS_POINTS_PLY_HPP

#include <cstddef>
#include <string>

#include "ridgeline/io/csv.hpp"

namespace ridgeline::cli {

/// The PLY text of `count` points; point(k, x, y, z) fills the k-th point's coordinates (mm).
template <class PointAt>
std::string format_points_ply(const std::string& comment, std::size_t count, PointAt point) {
  std::string s = "ply\nformat ascii 1.0\ncomment " + comment + "\nelement vertex " + std::to_string(count) +
                  "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (std::size_t k = 0; k < count; ++k) {
    double x = 0.0, y = 0.0, z = 0.0;
    point(k, x, y, z);
    s += io::format_fixed(x, 4) + " " + io::format_fixed(y, 4) + " " + io::format_fixed(z, 4) + "\n";
  }
  return s;
}

}  // namespace ridgeline::cli

#endif  // RIDGELINE_TOOLS_POINTS_PLY_HPP
