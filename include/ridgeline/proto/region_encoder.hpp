// ridgeline: one region measured by measure/regions.hpp as the measurement message's region
// (proto/measurement.hpp): micrometre integers, every value the measurement holds marked
// present. What region_measure does not hold is not sent as a value.
#ifndef RIDGELINE_PROTO_REGION_ENCODER_HPP
#define RIDGELINE_PROTO_REGION_ENCODER_HPP

#include <cmath>
#include <cstdint>

#include "ridgeline/measure/regions.hpp"
#include "ridgeline/proto/measurement.hpp"

namespace ridgeline {
namespace proto {

namespace detail {
inline std::int32_t mm_to_um_i32(double mm) noexcept {
  const double um = std::round(mm * 1000.0);
  return static_cast<std::int32_t>(um < -2147483648.0 ? -2147483648.0 : (um > 2147483647.0 ? 2147483647.0 : um));
}
inline std::int64_t to_i64_rounded(double v) noexcept {
  const double r = std::round(v);
  return r < -9.2e18 ? static_cast<std::int64_t>(-9.2e18) : (r > 9.2e18 ? static_cast<std::int64_t>(9.2e18) : static_cast<std::int64_t>(r));
}
}  // namespace detail

/// Region `id` with measure `m` and the volume to report, volume_mm3 (the caller's choice: the
/// region's eq.-16 volume or one over a local datum). Valid, with every field present: volume,
/// footprint area, lowest, highest and mean height, centroid X, Y and Z.
inline region_measurement to_region_measurement(std::uint16_t id, const region_measure& m,
                                                 double volume_mm3) noexcept {
  region_measurement w;
  w.region_id = id;
  w.flags = static_cast<std::uint16_t>(
      region_flags::valid | region_flags::volume_present | region_flags::area_present |
      region_flags::min_height_present | region_flags::max_height_present | region_flags::mean_height_present |
      region_flags::centroid_x_present | region_flags::centroid_y_present | region_flags::centroid_z_present);
  w.point_count = static_cast<std::uint32_t>(m.cell_count < 0 ? 0 : (m.cell_count > 0xFFFFFFFFll ? 0xFFFFFFFFll : m.cell_count));
  w.volume_um3 = detail::to_i64_rounded(volume_mm3 * 1e9);
  w.area_um2 = detail::to_i64_rounded(m.area_mm2 * 1e6);
  w.min_height_um = detail::mm_to_um_i32(m.min_height_mm);
  w.max_height_um = detail::mm_to_um_i32(m.max_height_mm);
  w.mean_height_um = detail::mm_to_um_i32(m.mean_height_mm);
  w.centroid_x_um = detail::mm_to_um_i32(m.centroid_x_mm);
  w.centroid_y_um = detail::mm_to_um_i32(m.centroid_y_mm);
  w.centroid_z_um = detail::mm_to_um_i32(m.centroid_z_mm);
  return w;
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_REGION_ENCODER_HPP
