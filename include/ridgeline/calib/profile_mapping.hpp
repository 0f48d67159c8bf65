// ridgeline: one frame's stripe centres to a world profile for the depth map: every measured
// point mapped through the calibration (mapping.hpp: undistortion, ray, laser plane, world
// frame) and written as integer micrometres (X across the scan, Z up), in line order.
//
// The depth map takes one scan position per profile; the world Y of the points (the laser
// plane's trace on the part) is not used: for the usual vertical laser plane across the scan
// direction it is constant, and a tilted one adds its slope times the height to the position
// along the scan (reported as y_spread_um so that a caller can see it).
//
// Floating point (double) per point, with a Newton undistortion: the exact path. The per-point
// integer alternatives: ray_table.hpp's map_profile_ray_um (the same micrometres to within 1 um,
// 8 bytes per pixel) and the coarse grid of fixed_lut.hpp (microcontrollers).
#ifndef RIDGELINE_CALIB_PROFILE_MAPPING_HPP
#define RIDGELINE_CALIB_PROFILE_MAPPING_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/profile_point.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {
namespace calib {

/// What happened to the points of one profile: lines == mapped + no_point + gap_filled +
/// map_failed + out_of_range.
struct profile_mapping_stats {
  std::uint32_t lines = 0;
  std::uint32_t mapped = 0;        ///< written to the profile
  std::uint32_t no_point = 0;      ///< the line has no stripe point
  std::uint32_t gap_filled = 0;    ///< the extractor's interpolated points, left out (measured only)
  std::uint32_t map_failed = 0;    ///< undistortion or ray-plane intersection failed
  std::uint32_t out_of_range = 0;  ///< |X| or |Z| beyond +-2^31 um (a broken calibration)
  double y_min_mm = 0.0, y_max_mm = 0.0;  ///< world Y range of the mapped points
  double y_spread_um() const noexcept { return mapped ? (y_max_mm - y_min_mm) * 1000.0 : 0.0; }
};

/// Maps points[0 .. line_count) (one per image line of `axis`: for axis rows line = v and
/// x = u, for axis cols line = u and x = v) into out[0 .. count) with count <= out_capacity.
/// Only measured points are used: the extractor's gap-filled points are guesses that the depth
/// map's own gap rule replaces. Returns invalid_argument (nothing written) for null pointers
/// or out_capacity < line_count; ok otherwise, with `count` and `stats` filled.
inline status map_profile_um(const sensor_calibration& cal, const stripe_point* points, std::size_t line_count,
                             stripe_axis axis, profile_point_um* out, std::size_t out_capacity, std::size_t& count,
                             profile_mapping_stats& stats) noexcept {
  count = 0;
  stats = profile_mapping_stats{};
  if ((line_count > 0 && (points == nullptr || out == nullptr)) || out_capacity < line_count) return status::invalid_argument;
  for (std::size_t line = 0; line < line_count; ++line) {
    ++stats.lines;
    const stripe_point& p = points[line];
    if (p.source == point_source::none) { ++stats.no_point; continue; }
    if (p.source != point_source::measured) { ++stats.gap_filled; continue; }
    const double x = p.x.px();
    const double u = axis == stripe_axis::rows ? x : static_cast<double>(line);
    const double v = axis == stripe_axis::rows ? static_cast<double>(line) : x;
    const result<Eigen::Vector3d> w = map_to_world(cal, u, v);
    if (!w) { ++stats.map_failed; continue; }
    const double x_um = std::round(w->x() * 1000.0), z_um = std::round(w->z() * 1000.0);
    if (!(std::fabs(x_um) < 2147483647.0) || !(std::fabs(z_um) < 2147483647.0)) { ++stats.out_of_range; continue; }
    if (stats.mapped == 0) stats.y_min_mm = stats.y_max_mm = w->y();
    stats.y_min_mm = std::fmin(stats.y_min_mm, w->y());
    stats.y_max_mm = std::fmax(stats.y_max_mm, w->y());
    out[count++] = profile_point_um{static_cast<std::int32_t>(x_um), static_cast<std::int32_t>(z_um)};
    ++stats.mapped;
  }
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_PROFILE_MAPPING_HPP
