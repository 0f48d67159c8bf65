// ridgeline: Z-only profiles (docs/protocol.md 9a). A profile resampled onto a uniform X grid
// of its own pitch (by default the sensor's own lateral sampling, not the depth map's cell)
// travels as a profile message without per-point X (x_present clear: point k at x_offset_nm +
// k * x_scale_nm): Z per sample from the first to the last one holding a height, samples
// without one marked invalid. 2 bytes per sample against 4 per point with X: about half when
// the pitch is the points' own. The resampling is the depth map builder's (binning, then
// interpolation only across gaps up to max_gap_um), so no gap the builder leaves is bridged; a
// map is then built from the samples as sent (z_map_config: interpolating between neighbouring
// samples only), by the sensor and by every receiver alike. What is lost is the points' own X
// between samples. With the pitch and origin of the map's cells (row_grid_of) the samples are
// the row the builder would add and the map is the map from the points, cell for cell.
#ifndef RIDGELINE_PROTO_PROFILE_ROW_HPP
#define RIDGELINE_PROTO_PROFILE_ROW_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/profile_encoder.hpp"

namespace ridgeline {
namespace proto {

/// The X grid of a row: the centre of cell i at x0_um + i * cell_x_um.
struct row_grid {
  std::int32_t x0_um = 0;
  std::int32_t cell_x_um = 1;    ///< >= 1
  std::int32_t width_cells = 0;  ///< >= 0
};

/// The grid of `map`'s rows.
constexpr row_grid row_grid_of(const depth_map& map) noexcept {
  return row_grid{map.x0_um(), map.dx_um(), map.width_cells()};
}

/// A grid of `pitch_um` samples (>= 1) from the first cell centre of `map` to at least its last
/// one: x0_um = map.x0_um(), width = ceil((width - 1) * dx / pitch) + 1 (0 for an empty map).
constexpr row_grid z_grid_over(const depth_map& map, std::int32_t pitch_um) noexcept {
  const std::int64_t p = pitch_um < 1 ? 1 : pitch_um;
  const std::int64_t span = map.width_cells() > 0 ? static_cast<std::int64_t>(map.width_cells() - 1) * map.dx_um() : -1;
  return row_grid{map.x0_um(), static_cast<std::int32_t>(p),
                  span < 0 ? 0 : static_cast<std::int32_t>((span + p - 1) / p + 1)};
}

/// The builder's rules for a map built from Z-only samples on `g`: `cfg` with max_gap_um the
/// grid's pitch. The samples are already interpolated across X by cfg.max_gap_um
/// (resample_profile_row); the map's builder then interpolates between neighbouring samples
/// only, never across an empty one, so it closes no gap the samples leave. On the map's own
/// grid (row_grid_of) no cell centre lies strictly between two neighbouring samples: the map is
/// the rows themselves.
constexpr depth_builder_config z_map_config(depth_builder_config cfg, const row_grid& g) noexcept {
  cfg.max_gap_um = g.cell_x_um < 0 ? 0 : g.cell_x_um;
  return cfg;
}

/// One profile's points (in increasing X; a point below the previous kept one is dropped)
/// resampled onto `g` as depth_map_builder resamples a profile into its row: a point with Z
/// outside [cfg.z_min_um, cfg.z_max_um] or invalid is not used; each cell gets the mean of the
/// points nearest to it (rounded), and a cell no point fell into whose centre lies strictly
/// between two consecutive kept points at most cfg.max_gap_um apart gets their linear
/// interpolation; every other cell depth_invalid_um. row[0, g.width_cells) is written.
/// invalid_argument for a null pointer with a non-empty size, a cell size < 1 or a negative
/// width; too_large when capacity < g.width_cells (nothing is written).
inline status resample_profile_row(const profile_point_um* pts, std::size_t n, const row_grid& g,
                                   const depth_builder_config& cfg, std::int32_t* row, std::size_t capacity) noexcept {
  if (g.cell_x_um < 1 || g.width_cells < 0 || (pts == nullptr && n > 0) || (row == nullptr && g.width_cells > 0))
    return status::invalid_argument;
  if (static_cast<std::size_t>(g.width_cells) > capacity) return status::too_large;
  const std::int64_t w = g.width_cells, dx = g.cell_x_um, x0 = g.x0_um;
  for (std::int64_t i = 0; i < w; ++i) row[i] = depth_invalid_um;
  auto usable = [&](const profile_point_um& p) {
    return p.z_um != depth_invalid_um && p.z_um >= cfg.z_min_um && p.z_um <= cfg.z_max_um;
  };
  // Pass 1: the kept points are in non-decreasing X, so the points of one cell come one after
  // another: their sum is flushed when the cell changes.
  bool have_prev = false;
  std::int64_t prev_x = 0, cell = -1, sum = 0, count = 0;
  auto flush = [&]() {
    if (count > 0 && cell >= 0 && cell < w) row[cell] = static_cast<std::int32_t>(ridgeline::detail::div_round(sum, count));
    sum = 0;
    count = 0;
  };
  for (std::size_t k = 0; k < n; ++k) {
    if (!usable(pts[k]) || (have_prev && pts[k].x_um < prev_x)) continue;
    have_prev = true;
    prev_x = pts[k].x_um;
    const std::int64_t c = ridgeline::detail::div_round(pts[k].x_um - x0, dx);
    if (c != cell) {
      flush();
      cell = c;
    }
    sum += pts[k].z_um;
    ++count;
  }
  flush();
  // Pass 2: between consecutive kept points (the same filter), the empty cells whose centres lie
  // strictly between them. The intervals of successive pairs do not overlap, so a cell written
  // here is never written again.
  have_prev = false;
  profile_point_um a{};
  for (std::size_t k = 0; k < n; ++k) {
    if (!usable(pts[k]) || (have_prev && pts[k].x_um < a.x_um)) continue;
    const profile_point_um b = pts[k];
    if (have_prev && b.x_um > a.x_um && static_cast<std::int64_t>(b.x_um) - a.x_um <= cfg.max_gap_um) {
      std::int64_t i_first = ridgeline::detail::floor_div(a.x_um - x0, dx) + 1;
      std::int64_t i_last = -ridgeline::detail::floor_div(-(b.x_um - x0), dx) - 1;
      if (i_first < 0) i_first = 0;
      if (i_last > w - 1) i_last = w - 1;
      const std::int64_t span = static_cast<std::int64_t>(b.x_um) - a.x_um;
      const std::int64_t dz = static_cast<std::int64_t>(b.z_um) - a.z_um;
      for (std::int64_t i = i_first; i <= i_last; ++i) {
        if (row[i] != depth_invalid_um) continue;
        row[i] = static_cast<std::int32_t>(a.z_um + ridgeline::detail::div_round(dz * (x0 + i * dx - a.x_um), span));
      }
    }
    a = b;
    have_prev = true;
  }
  return status::ok;
}

/// Encodes row[0, g.width_cells) (heights in um, depth_invalid_um: empty) as a Z-only profile
/// frame into out[0, capacity): the cells from the first to the last one holding a height (none
/// when the row is empty), x_offset_nm at the first one's centre, x_scale_nm = the cell size,
/// Z as i16 counts with the smallest whole-um scale that holds the row's span (choose_count_scale:
/// 1 um up to 65530 um, exact), -32768 for an empty cell. From `h` the sequence, timestamp,
/// encoder count, exposure, dropped-frames count and flags are taken (x_present is cleared).
/// `sent`, when not null, receives the profile as a receiver reads it (profile_points_um):
/// sent[0, *sent_count) with X at the cells' centres; it needs g.width_cells entries.
/// Returns the bytes written; invalid_argument for a null pointer with a non-empty row, a cell
/// size < 1, a negative width, or when `h` is inconsistent (encode_profile); too_large when the
/// row is wider than scratch_capacity or the profile's point limit, or the X offset or scale, or
/// the Z offset (the middle of the row's heights) or scale, does not fit the header
/// (+-2147483647 nm, 4294967295 nm); buffer_full as encode_profile.
[[nodiscard]] inline result<std::size_t> encode_profile_row(profile_header h, const std::int32_t* row, const row_grid& g,
                                                            profile_point* scratch, std::size_t scratch_capacity,
                                                            std::uint8_t* out, std::size_t capacity,
                                                            profile_point_um* sent = nullptr,
                                                            std::size_t* sent_count = nullptr) noexcept {
  if (g.cell_x_um < 1 || g.width_cells < 0 || ((row == nullptr || scratch == nullptr) && g.width_cells > 0))
    return status::invalid_argument;
  const std::size_t w = static_cast<std::size_t>(g.width_cells);
  if (w > scratch_capacity || w > max_profile_points(false)) return status::too_large;
  std::size_t first = w, last = 0;
  std::int64_t zlo = INT64_MAX, zhi = INT64_MIN;
  for (std::size_t i = 0; i < w; ++i) {
    if (row[i] == depth_invalid_um) continue;
    if (first == w) first = i;
    last = i;
    zlo = row[i] < zlo ? row[i] : zlo;
    zhi = row[i] > zhi ? row[i] : zhi;
  }
  const std::size_t count = first == w ? 0 : last - first + 1;
  if (first == w) first = 0;
  const std::int64_t x_first_nm = (static_cast<std::int64_t>(g.x0_um) + static_cast<std::int64_t>(first) * g.cell_x_um) * 1000;
  const std::int64_t x_scale_nm = static_cast<std::int64_t>(g.cell_x_um) * 1000;
  if (x_first_nm < INT32_MIN || x_first_nm > INT32_MAX || x_scale_nm > UINT32_MAX) return status::too_large;
  const count_scale zs = choose_count_scale(zlo, zhi);
  // A height further than +-2147 mm from 0 (the offset's i32 nm) cannot be carried.
  if (count > 0 && !detail::fits_header(zs)) return status::too_large;
  for (std::size_t k = 0; k < count; ++k) {
    const std::int32_t z = row[first + k];
    scratch[k] = profile_point{z == depth_invalid_um ? invalid_point_counts : to_counts(z, zs), 0};
  }
  h.flags = static_cast<std::uint16_t>(h.flags & ~profile_flags::x_present);
  h.z_scale_nm = static_cast<std::uint32_t>(zs.scale_um * 1000);
  h.z_offset_nm = static_cast<std::int32_t>(zs.offset_um * 1000);
  h.x_scale_nm = static_cast<std::uint32_t>(x_scale_nm);
  h.x_offset_nm = static_cast<std::int32_t>(x_first_nm);
  h.point_count = static_cast<std::uint16_t>(count);
  if (!detail::profile_header_consistent(h)) return status::invalid_argument;
  if (sent != nullptr) {
    for (std::size_t k = 0; k < count; ++k) {
      sent[k].x_um = static_cast<std::int32_t>(x_first_nm / 1000 + static_cast<std::int64_t>(k) * g.cell_x_um);
      sent[k].z_um = scratch[k].valid()
                         ? static_cast<std::int32_t>(zs.offset_um + static_cast<std::int64_t>(scratch[k].z_counts) * zs.scale_um)
                         : depth_invalid_um;
    }
  }
  if (sent_count != nullptr) *sent_count = sent != nullptr ? count : 0;
  return encode_profile(h, scratch, count, out, capacity);
}

/// A decoded Z-only profile (decode_profile) laid onto the grid `g`, the inverse of
/// encode_profile_row: row[0, g.width_cells) gets each point's Z rounded to the nearest um (an
/// invalid point, and every cell outside the profile: depth_invalid_um). bad_format when the
/// profile carries X, its spacing is not the cell size, its first point is not on a cell centre
/// or its points run outside the grid; invalid_argument for a null pointer with a non-empty
/// size, a cell size < 1 or a negative width; too_large when capacity < g.width_cells. On any
/// failure nothing is written.
inline status decode_profile_row(const profile_header& h, const profile_point* points, const row_grid& g,
                                 std::int32_t* row, std::size_t capacity) noexcept {
  if (g.cell_x_um < 1 || g.width_cells < 0 || (points == nullptr && h.point_count > 0) ||
      (row == nullptr && g.width_cells > 0))
    return status::invalid_argument;
  if (static_cast<std::size_t>(g.width_cells) > capacity) return status::too_large;
  const std::int64_t dx_nm = static_cast<std::int64_t>(g.cell_x_um) * 1000;
  if (h.has_x() || static_cast<std::int64_t>(h.x_scale_nm) != dx_nm) return status::bad_format;
  const std::int64_t d = static_cast<std::int64_t>(h.x_offset_nm) - static_cast<std::int64_t>(g.x0_um) * 1000;
  if (d % dx_nm != 0) return status::bad_format;
  const std::int64_t first = d / dx_nm;
  if (h.point_count > 0 && (first < 0 || first + h.point_count > g.width_cells)) return status::bad_format;
  for (std::int64_t i = 0; i < g.width_cells; ++i) row[i] = depth_invalid_um;
  for (std::size_t k = 0; k < h.point_count; ++k) {
    if (!points[k].valid()) continue;
    const std::int64_t z = ridgeline::detail::div_round(z_nm(h, points[k]), 1000);
    row[first + static_cast<std::int64_t>(k)] =
        static_cast<std::int32_t>(z <= INT32_MIN ? INT32_MIN + 1 : (z > INT32_MAX ? INT32_MAX : z));
  }
  return status::ok;
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_PROFILE_ROW_HPP
