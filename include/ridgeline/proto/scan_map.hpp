// ridgeline: the depth map of a scan on both ends of the wire. The sensor writes the rules of
// the map it built (geometry, position scale, gap limits, height window, direction mode, trigger)
// into the scan-end message; a host rebuilds the same map from the scan's profiles with the
// same depth_map_builder (depth/depth_map.hpp), cell for cell when the profiles travelled
// exactly (1 um counts: proto/profile_encoder.hpp).
#ifndef RIDGELINE_PROTO_SCAN_MAP_HPP
#define RIDGELINE_PROTO_SCAN_MAP_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/scan_end.hpp"

namespace ridgeline {
namespace proto {

/// Writes the rules of `map` built with `cfg` under trigger `t` into m (map_*, position_um_q16,
/// max_gap_*, z_*_um, direction, trigger); the other fields are left as they are.
inline void set_scan_map_rules(scan_end_message& m, const depth_map& map, const depth_builder_config& cfg,
                               trigger_mode t) noexcept {
  m.trigger = t;
  m.direction = static_cast<std::uint8_t>(cfg.direction);
  m.position_um_q16 = t == trigger_mode::encoder ? cfg.encoder_um_per_count_q16 : cfg.trigger_pitch_um_q16;
  m.map_x0_um = map.x0_um();
  m.map_y0_um = map.y0_um();
  m.map_cell_x_um = static_cast<std::uint32_t>(map.dx_um());
  m.map_cell_y_um = static_cast<std::uint32_t>(map.dy_um());
  m.map_width_cells = static_cast<std::uint32_t>(map.width_cells());
  m.map_height_cells = static_cast<std::uint32_t>(map.height_cells());
  m.max_gap_um = cfg.max_gap_um;
  m.max_gap_rows = cfg.max_gap_rows;
  m.z_min_um = cfg.z_min_um;
  m.z_max_um = cfg.z_max_um;
}

/// The builder configuration the sensor used (the position scale in the field its trigger
/// mode reads; the other keeps its default).
inline depth_builder_config scan_map_builder_config(const scan_end_message& m) noexcept {
  depth_builder_config c;
  c.direction = static_cast<scan_direction_mode>(m.direction);
  c.max_gap_um = m.max_gap_um;
  c.max_gap_rows = m.max_gap_rows;
  c.z_min_um = m.z_min_um;
  c.z_max_um = m.z_max_um;
  if (m.encoder_positions()) c.encoder_um_per_count_q16 = m.position_um_q16;
  else c.trigger_pitch_um_q16 = m.position_um_q16;
  return c;
}

/// Cells the scan's map needs (width x height).
constexpr std::size_t scan_map_cells(const scan_end_message& m) noexcept {
  return static_cast<std::size_t>(m.map_width_cells) * static_cast<std::size_t>(m.map_height_cells);
}

/// The sensor's map geometry over cells[0, capacity) (stride = width; the cells are not
/// touched). buffer_full when capacity < scan_map_cells(m); invalid_argument when a size does
/// not fit an int32 or the geometry is one depth_map refuses.
inline result<depth_map> scan_map_create(const scan_end_message& m, std::int32_t* cells,
                                         std::size_t capacity) noexcept {
  if (m.map_width_cells > 0x7FFFFFFFu || m.map_height_cells > 0x7FFFFFFFu || m.map_cell_x_um > 0x7FFFFFFFu ||
      m.map_cell_y_um > 0x7FFFFFFFu)
    return status::invalid_argument;
  if (capacity < scan_map_cells(m)) return status::buffer_full;
  const std::int32_t w = static_cast<std::int32_t>(m.map_width_cells);
  return depth_map::create(cells, w, static_cast<std::int32_t>(m.map_height_cells), w,
                           static_cast<std::int32_t>(m.map_cell_x_um), static_cast<std::int32_t>(m.map_cell_y_um),
                           m.map_x0_um, m.map_y0_um);
}

/// A decoded profile's points in micrometres into out[0, point_count) (an invalid point:
/// z_um = depth_invalid_um); X and Z rounded to the nearest um (exact for whole-um scales and
/// offsets). too_large when capacity < h.point_count.
inline status profile_points_um(const profile_header& h, const profile_point* points, profile_point_um* out,
                                std::size_t capacity) noexcept {
  if (h.point_count > capacity) return status::too_large;
  if (h.point_count > 0 && (points == nullptr || out == nullptr)) return status::invalid_argument;
  for (std::size_t i = 0; i < h.point_count; ++i) {
    const std::int64_t x = ridgeline::detail::div_round(x_nm(h, points[i], i), 1000);
    out[i].x_um = static_cast<std::int32_t>(x < INT32_MIN ? INT32_MIN : (x > INT32_MAX ? INT32_MAX : x));
    if (!points[i].valid()) {
      out[i].z_um = depth_invalid_um;
    } else {
      const std::int64_t z = ridgeline::detail::div_round(z_nm(h, points[i]), 1000);
      out[i].z_um = static_cast<std::int32_t>(z <= INT32_MIN ? INT32_MIN + 1 : (z > INT32_MAX ? INT32_MAX : z));
    }
  }
  return status::ok;
}

/// Pushes one profile of the scan `m` (in um) into the builder by the scan's placement rule:
/// its encoder count with the encoder trigger, else its index in the scan (sequence -
/// first_sequence, wrapping). The builder's outcome.
template <std::size_t MaxWidthCells>
result<profile_fate> push_scan_profile(depth_map_builder<MaxWidthCells>& b, const scan_end_message& m,
                                       const profile_header& h, const profile_point_um* points,
                                       std::size_t count) noexcept {
  if (m.encoder_positions()) return b.push_profile_encoder(h.encoder_count, points, count);
  return b.push_profile_trigger(static_cast<std::int64_t>(static_cast<std::uint32_t>(h.sequence - m.first_sequence)),
                                points, count);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_SCAN_MAP_HPP
