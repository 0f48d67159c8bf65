// ridgeline: measurements of a segmented region of a rectified depth map.
//
// Paper section 4.3, Figure 14: each cell of the region is a rectangular prism of base
// dx x dy and height z, and the volume is their sum, V = (dx dy) sum z (equation 16). Beside it:
// area, maximum and mean height, footprint centroid, bounding box, and for beads the length
// along the principal axis of the footprint and the mean width (area / length).
//
// Sums of heights are exact (int64 of integer um); moments and the outputs are double (runs
// once per region). No heap.
#ifndef RIDGELINE_MEASURE_REGIONS_HPP
#define RIDGELINE_MEASURE_REGIONS_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/run_length_labels.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/measure/segment.hpp"

namespace ridgeline {

/// Measurements of one region. Positions are in the map's coordinates (cell centres at
/// x0 + i dx, y0 + j dy), converted to mm.
struct region_measure {
  std::int64_t cell_count = 0;
  double area_mm2 = 0.0;         ///< cell_count * dx * dy
  double volume_mm3 = 0.0;       ///< eq. 16: dx * dy * sum of heights
  std::int64_t height_sum_um = 0;  ///< the exact sum of the heights, um
  double max_height_mm = 0.0;
  double min_height_mm = 0.0;    ///< the lowest cell of the region
  double mean_height_mm = 0.0;   ///< sum of heights / cell count
  /// Height of the centroid of the volume under the region's cells: sum(h^2) / (2 sum(h))
  /// (each cell a column from 0 to h); 0 when the heights do not sum above 0.
  double centroid_z_mm = 0.0;
  double centroid_x_mm = 0.0;    ///< centroid of the footprint (each cell weighs its area)
  double centroid_y_mm = 0.0;
  /// Bounding box of the cells, inclusive indices, and its outer edges in mm.
  std::int32_t x_first_cell = 0, x_last_cell = 0, y_first_cell = 0, y_last_cell = 0;
  double x_min_mm = 0.0, x_max_mm = 0.0, y_min_mm = 0.0, y_max_mm = 0.0;
  /// Direction of the footprint's principal (major) axis from +X towards +Y, radians in
  /// (-pi/2, pi/2]; from the second moments of the cells (each cell's own dx^2/12, dy^2/12
  /// included, so a single row of cells has a defined axis).
  double axis_angle_rad = 0.0;
  /// Length of the footprint along the principal axis: the extent of its cells' projections
  /// onto the axis (each cell's projected size included). For a straight bead it is the bead
  /// length to within a cell; a curved bead is measured by its chord, not its centre line.
  double length_mm = 0.0;
  /// Mean width: area / length (exact for a rectangle; for a straight bead the width averaged
  /// along it, rounded ends included).
  double width_mm = 0.0;
  /// sqrt(12 lambda_minor): the width of a rectangle with the same second moment across the
  /// axis, a second width estimate insensitive to the ends.
  double width_moment_mm = 0.0;
  bool touches_border = false;  ///< a cell lies in the map's first or last row or column
};

/// Measures the cells of `runs` whose blob field equals `blob` on `map` (the map the runs were
/// labelled on; each cell must be valid). Returns not_found when no run has that blob,
/// invalid_argument for null runs with run_count > 0 or a run outside the map.
inline result<region_measure> measure_region(const depth_map& map, const pixel_run* runs, std::size_t run_count,
                                             std::int32_t blob) noexcept {
  if (runs == nullptr && run_count > 0) return status::invalid_argument;
  region_measure m{};
  std::int64_t n = 0, sum_z = 0, si = 0, sj = 0;
  std::int32_t zmax = depth_invalid_um, zmin = 0x7fffffff;
  double sum_zz = 0.0;  // double: the squares of a million cells of a metre overflow an int64
  std::int32_t i_lo = 0x7fffffff, i_hi = -1, j_lo = 0x7fffffff, j_hi = -1;
  // Pass 1: counts, heights, first moments, box.
  for (std::size_t k = 0; k < run_count; ++k) {
    const pixel_run& r = runs[k];
    if (r.blob != blob) continue;
    if (r.row < 0 || r.row >= map.height_cells() || r.x_first < 0 || r.x_last >= map.width_cells() ||
        r.x_last < r.x_first)
      return status::invalid_argument;
    const std::int32_t* row = map.row_ptr(r.row);
    for (std::int32_t x = r.x_first; x <= r.x_last; ++x) {
      sum_z += row[x];
      zmax = row[x] > zmax ? row[x] : zmax;
      zmin = row[x] < zmin ? row[x] : zmin;
      sum_zz += static_cast<double>(row[x]) * row[x];
    }
    const std::int64_t len = r.x_last - r.x_first + 1;
    n += len;
    si += len * (r.x_first + r.x_last) / 2;
    sj += len * r.row;
    i_lo = r.x_first < i_lo ? r.x_first : i_lo;
    i_hi = r.x_last > i_hi ? r.x_last : i_hi;
    j_lo = r.row < j_lo ? r.row : j_lo;
    j_hi = r.row > j_hi ? r.row : j_hi;
  }
  if (n == 0) return status::not_found;
  const double dx = map.dx_um();
  const double dy = map.dy_um();
  const double nd = static_cast<double>(n);
  const double mi = static_cast<double>(si) / nd;  // centroid in cell indices
  const double mj = static_cast<double>(sj) / nd;
  // Pass 2: centred second moments in cells^2 (centred, so no cancellation).
  double cii = 0.0, cjj = 0.0, cij = 0.0;
  for (std::size_t k = 0; k < run_count; ++k) {
    const pixel_run& r = runs[k];
    if (r.blob != blob) continue;
    const double a = r.x_first - mi;
    const double b = r.x_last - mi;
    const double len = r.x_last - r.x_first + 1;
    const double v = r.row - mj;
    // Sum over x = a, a+1, ..., b of x and x^2 (closed forms).
    const double s1 = len * (a + b) / 2.0;
    const double s2 = (b * (b + 1.0) * (2.0 * b + 1.0) - (a - 1.0) * a * (2.0 * a - 1.0)) / 6.0;
    cii += s2;
    cjj += len * v * v;
    cij += s1 * v;
  }
  // Covariance in um^2, each cell's own extent included (a uniform cell has variance p^2/12).
  const double cxx = dx * dx * (cii / nd + 1.0 / 12.0);
  const double cyy = dy * dy * (cjj / nd + 1.0 / 12.0);
  const double cxy = dx * dy * (cij / nd);
  const double angle = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
  const double ca = std::cos(angle);
  const double sa = std::sin(angle);
  const double half_tr = 0.5 * (cxx + cyy);
  const double disc = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  const double lambda_minor = half_tr - disc > 0.0 ? half_tr - disc : 0.0;
  // Pass 3: extent of the cell centres' projections onto the axis (linear along a run, so the
  // run's end cells bound it).
  double u_lo = 0.0, u_hi = 0.0;
  bool first = true;
  for (std::size_t k = 0; k < run_count; ++k) {
    const pixel_run& r = runs[k];
    if (r.blob != blob) continue;
    const double y = (r.row - mj) * dy;
    const double u0 = (r.x_first - mi) * dx * ca + y * sa;
    const double u1 = (r.x_last - mi) * dx * ca + y * sa;
    const double lo = u0 < u1 ? u0 : u1;
    const double hi = u0 < u1 ? u1 : u0;
    if (first || lo < u_lo) u_lo = lo;
    if (first || hi > u_hi) u_hi = hi;
    first = false;
  }
  const double length_um = (u_hi - u_lo) + std::fabs(dx * ca) + std::fabs(dy * sa);

  const double cell_area_um2 = dx * dy;
  m.cell_count = n;
  m.area_mm2 = nd * cell_area_um2 * 1e-6;
  m.height_sum_um = sum_z;
  m.volume_mm3 = static_cast<double>(sum_z) * cell_area_um2 * 1e-9;  // eq. 16
  m.max_height_mm = zmax * 1e-3;
  m.min_height_mm = zmin * 1e-3;
  m.centroid_z_mm = sum_z > 0 ? sum_zz / (2.0 * static_cast<double>(sum_z)) * 1e-3 : 0.0;
  m.mean_height_mm = static_cast<double>(sum_z) / nd * 1e-3;
  m.centroid_x_mm = (map.x0_um() + mi * dx) * 1e-3;
  m.centroid_y_mm = (map.y0_um() + mj * dy) * 1e-3;
  m.x_first_cell = i_lo;
  m.x_last_cell = i_hi;
  m.y_first_cell = j_lo;
  m.y_last_cell = j_hi;
  m.x_min_mm = (static_cast<double>(map.cell_x_um(i_lo)) - 0.5 * dx) * 1e-3;
  m.x_max_mm = (static_cast<double>(map.cell_x_um(i_hi)) + 0.5 * dx) * 1e-3;
  m.y_min_mm = (static_cast<double>(map.cell_y_um(j_lo)) - 0.5 * dy) * 1e-3;
  m.y_max_mm = (static_cast<double>(map.cell_y_um(j_hi)) + 0.5 * dy) * 1e-3;
  m.axis_angle_rad = angle;
  m.length_mm = length_um * 1e-3;
  m.width_mm = length_um > 0.0 ? nd * cell_area_um2 / length_um * 1e-3 : 0.0;
  m.width_moment_mm = std::sqrt(12.0 * lambda_minor) * 1e-3;
  m.touches_border = i_lo == 0 || j_lo == 0 || i_hi == map.width_cells() - 1 || j_hi == map.height_cells() - 1;
  return m;
}

/// A contiguous stretch of a run table: runs[first .. first + count).
struct run_span {
  std::size_t first = 0;
  std::size_t count = 0;
};

/// The runs of rows y_lo .. y_hi of `runs`, which must be in row order (as a labeller or
/// segmenter leaves them): two binary searches. Every run of a region lies within its rows, so
/// measuring over the span gives the same result as over the whole table, in the same order.
inline run_span runs_of_rows(const pixel_run* runs, std::size_t run_count, std::int32_t y_lo, std::int32_t y_hi) noexcept {
  auto lower = [&](std::int32_t y) noexcept {  // first run with row >= y
    std::size_t lo = 0, hi = run_count;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (runs[mid].row < y) lo = mid + 1; else hi = mid;
    }
    return lo;
  };
  if (runs == nullptr || run_count == 0 || y_hi < y_lo) return run_span{};
  const std::size_t a = lower(y_lo);
  const std::size_t b = lower(y_hi + 1);
  return run_span{a, b - a};
}

/// Measures kept region k of a segmenter that last segmented `map`. Returns invalid_argument
/// for k >= region_count().
template <std::size_t MaxRuns, std::size_t MaxLabels>
result<region_measure> measure_region(const depth_map& map, const depth_segmenter<MaxRuns, MaxLabels>& seg,
                                      std::size_t k) noexcept {
  if (k >= seg.region_count()) return status::invalid_argument;
  const run_span band = runs_of_rows(seg.runs(), seg.run_count(), seg.region_moments(k).y_min, seg.region_moments(k).y_max);
  return measure_region(map, seg.runs() + band.first, band.count, seg.region_blob(k));
}

/// Measures every kept region into out[0 .. min(region_count, capacity)). Returns the number
/// written, or buffer_full when out has fewer than region_count() entries (the first `capacity`
/// are still written), invalid_argument for null out with capacity > 0.
template <std::size_t MaxRuns, std::size_t MaxLabels>
result<std::size_t> measure_regions(const depth_map& map, const depth_segmenter<MaxRuns, MaxLabels>& seg,
                                    region_measure* out, std::size_t capacity) noexcept {
  if (out == nullptr && capacity > 0) return status::invalid_argument;
  const std::size_t n = seg.region_count() < capacity ? seg.region_count() : capacity;
  for (std::size_t k = 0; k < n; ++k) {
    const result<region_measure> r = measure_region(map, seg, k);
    if (!r) return r.error();
    out[k] = *r;
  }
  if (n < seg.region_count()) return status::buffer_full;
  return n;
}

/// The volume of a region over a local datum: region_volume_local_datum_mm3's result.
struct local_datum_volume {
  double volume_mm3 = 0.0;        ///< eq. 16 over the dilated region, heights less datum_um
  double datum_um = 0.0;          ///< mean height of the datum ring's ground cells (0: no ring)
  std::size_t ring_cells = 0;     ///< ground cells that made datum_um (0: no ring, or none valid)
  std::size_t volume_cells = 0;   ///< valid cells summed into volume_mm3
};

namespace detail {

// region_volume_local_datum_mm3 over the box of the region grown by the margin and ring: only
// that box of `mask` is cleared (the whole mask with clear_whole_mask), marked and summed.
// Every cell outside the box would hold 0 and be skipped, so the sums are the same.
inline result<local_datum_volume> local_datum_volume_in_box(const depth_map& map, const pixel_run* runs,
                                                            std::size_t run_count, std::int32_t blob,
                                                            std::int32_t margin_cells, std::int32_t ring_cells,
                                                            std::int32_t ring_limit_um, std::uint8_t* mask,
                                                            std::size_t mask_bytes, bool clear_whole_mask) noexcept {
  const std::int32_t w = map.width_cells(), h = map.height_cells();
  if (mask == nullptr || margin_cells < 0 || ring_cells < 0 || ring_limit_um < 0 ||
      (runs == nullptr && run_count > 0) || mask_bytes < static_cast<std::size_t>(w) * static_cast<std::size_t>(h))
    return status::invalid_argument;
  const std::size_t stride = static_cast<std::size_t>(w);
  std::int32_t i_lo = 0x7fffffff, i_hi = -1, j_lo = 0x7fffffff, j_hi = -1;
  for (std::size_t k = 0; k < run_count; ++k) {
    const pixel_run& r = runs[k];
    if (r.blob != blob) continue;
    if (r.row < 0 || r.row >= h || r.x_first < 0 || r.x_last >= w || r.x_first > r.x_last) return status::invalid_argument;
    i_lo = r.x_first < i_lo ? r.x_first : i_lo;
    i_hi = r.x_last > i_hi ? r.x_last : i_hi;
    j_lo = r.row < j_lo ? r.row : j_lo;
    j_hi = r.row > j_hi ? r.row : j_hi;
  }
  if (i_hi < 0) {
    if (clear_whole_mask)
      for (std::size_t i = 0; i < stride * static_cast<std::size_t>(h); ++i) mask[i] = 0;
    return status::not_found;
  }
  // The box every mark falls in (64-bit: margins up to INT32_MAX do not overflow).
  const std::int64_t grow = static_cast<std::int64_t>(margin_cells) + (ring_cells > 0 ? ring_cells : 0);
  const std::int32_t bx0 = static_cast<std::int32_t>(i_lo - grow < 0 ? 0 : i_lo - grow);
  const std::int32_t bx1 = static_cast<std::int32_t>(i_hi + grow >= w ? w - 1 : i_hi + grow);
  const std::int32_t by0 = static_cast<std::int32_t>(j_lo - grow < 0 ? 0 : j_lo - grow);
  const std::int32_t by1 = static_cast<std::int32_t>(j_hi + grow >= h ? h - 1 : j_hi + grow);
  if (clear_whole_mask) {
    for (std::size_t i = 0; i < stride * static_cast<std::size_t>(h); ++i) mask[i] = 0;
  } else {
    for (std::int32_t y = by0; y <= by1; ++y) {
      std::uint8_t* row = mask + static_cast<std::size_t>(y) * stride;
      for (std::int32_t x = bx0; x <= bx1; ++x) row[x] = 0;
    }
  }
  // Marks the box of run r grown by g cells with `code`, a higher code winning over a lower.
  auto mark = [&](const pixel_run& r, std::int64_t g, std::uint8_t code) noexcept {
    const std::int32_t y0 = static_cast<std::int32_t>(r.row - g < 0 ? 0 : r.row - g);
    const std::int32_t y1 = static_cast<std::int32_t>(r.row + g >= h ? h - 1 : r.row + g);
    const std::int32_t x0 = static_cast<std::int32_t>(r.x_first - g < 0 ? 0 : r.x_first - g);
    const std::int32_t x1 = static_cast<std::int32_t>(r.x_last + g >= w ? w - 1 : r.x_last + g);
    for (std::int32_t y = y0; y <= y1; ++y) {
      std::uint8_t* row = mask + static_cast<std::size_t>(y) * stride;
      for (std::int32_t x = x0; x <= x1; ++x) row[x] = row[x] < code ? code : row[x];  // vectorises
    }
  };
  for (std::size_t k = 0; k < run_count; ++k) {
    const pixel_run& r = runs[k];
    if (r.blob != blob) continue;
    if (ring_cells > 0) mark(r, grow, 1);
    mark(r, margin_cells, 2);
  }
  local_datum_volume out;
  std::int64_t ring_sum_um = 0, sum_um = 0;
  for (std::int32_t y = by0; y <= by1; ++y) {
    const std::uint8_t* mrow = mask + static_cast<std::size_t>(y) * stride;
    const std::int32_t* zrow = map.row_ptr(y);
    for (std::int32_t x = bx0; x <= bx1; ++x) {
      const std::uint8_t m = mrow[x];
      const std::int32_t z = zrow[x];
      if (m == 0 || z == depth_invalid_um) continue;
      if (m == 2) {
        sum_um += z;
        ++out.volume_cells;
      } else if (z <= ring_limit_um && z >= -ring_limit_um) {
        ring_sum_um += z;
        ++out.ring_cells;
      }
    }
  }
  out.datum_um = out.ring_cells > 0 ? static_cast<double>(ring_sum_um) / static_cast<double>(out.ring_cells) : 0.0;
  // um * um * um -> mm3: 1e-9.
  const double net_um = static_cast<double>(sum_um) - out.datum_um * static_cast<double>(out.volume_cells);
  out.volume_mm3 = net_um * static_cast<double>(map.dx_um()) * static_cast<double>(map.dy_um()) * 1e-9;
  return out;
}

}  // namespace detail

/// The volume of a region with its rim, over a local datum: eq. 16 over the region's cells
/// dilated by `margin_cells` (a square neighbourhood, Chebyshev distance), every valid cell of
/// the dilated mask counted once with its signed height less the local datum. Segmentation
/// keeps only cells above a threshold, so the flanks of a bead or dot below it are lost (a
/// spherical cap loses about (2 pi / 3) T^3 / (3 h) of its volume at threshold T); a margin
/// wider than the flank widths takes them back, while the noise of the ground in the margin
/// averages to zero on a levelled map.
///
/// The local datum: with ring_cells > 0, the mean height of the valid cells in the ring
/// between the margin and margin + ring_cells (Chebyshev) whose |height| is at most
/// ring_limit_um (ground, not another part). It is subtracted from every summed cell, so a
/// ground that lies a little off the fitted plane near the region (substrate waviness, a
/// datum plane fitted over the whole map, the extractor's sub-pixel phase bias where the
/// stripe runs nearly along the pixel grid) does not add its offset times the region's
/// footprint to the volume. With ring_cells == 0, or no valid ground cell in the ring, the
/// datum is 0 (the levelled plane itself).
///
/// `mask` is caller storage of at least map.width_cells() * map.height_cells() bytes (it is
/// cleared and left holding 2 for the dilated region and 1 for the ring). Cells of other
/// regions inside the margin are counted too: keep margin_cells below half the gap between
/// regions. Returns invalid_argument (null or too small storage, margin or ring < 0, a run
/// outside the map), not_found (no run of `blob`).
inline result<local_datum_volume> region_volume_local_datum_mm3(const depth_map& map, const pixel_run* runs,
                                                                std::size_t run_count, std::int32_t blob,
                                                                std::int32_t margin_cells, std::int32_t ring_cells,
                                                                std::int32_t ring_limit_um, std::uint8_t* mask,
                                                                std::size_t mask_bytes) noexcept {
  return detail::local_datum_volume_in_box(map, runs, run_count, blob, margin_cells, ring_cells, ring_limit_um, mask,
                                           mask_bytes, true);
}

/// The volume of a region with its rim over the levelled plane (no local datum): see
/// region_volume_local_datum_mm3 with ring_cells = 0. `mask` is left holding 2 for the dilated
/// region. Returns the volume in mm3, or invalid_argument (null or too small storage,
/// margin < 0, a run outside the map), not_found (no run of `blob`).
inline result<double> region_volume_with_rim_mm3(const depth_map& map, const pixel_run* runs, std::size_t run_count,
                                                 std::int32_t blob, std::int32_t margin_cells, std::uint8_t* mask,
                                                 std::size_t mask_bytes) noexcept {
  const result<local_datum_volume> r =
      region_volume_local_datum_mm3(map, runs, run_count, blob, margin_cells, 0, 0, mask, mask_bytes);
  if (!r) return r.error();
  return r->volume_mm3;
}

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_REGIONS_HPP
