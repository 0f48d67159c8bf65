// ridgeline: the measuring rules of a scan that every driver shares (the library's scan runner,
// measure/scan_plan.hpp; the head; `ridgeline scan`; the benchmarks and tests), defined once:
// each default and each limit a driver offers its user is one of these constants.
#ifndef RIDGELINE_MEASURE_SCAN_DEFAULTS_HPP
#define RIDGELINE_MEASURE_SCAN_DEFAULTS_HPP

#include <cstdint>

namespace ridgeline {

/// The defaults of a scan.
namespace scan_defaults {
/// Depth-map cell across the scan (X), um.
inline constexpr std::int32_t cell_um = 100;
/// Segmentation: rectified heights above this are "part", um.
inline constexpr std::int32_t threshold_um = 50;
/// Regions with a smaller footprint are dropped (noise specks), mm^2.
inline constexpr double min_area_mm2 = 0.5;
/// The volume is taken over the region dilated by this many cells, so that flanks below the
/// threshold are not lost.
inline constexpr std::int32_t rim_margin_cells = 6;
/// Width of the ground ring outside the rim that is each region's local datum, cells.
inline constexpr std::int32_t datum_ring_cells = 4;
/// Occluded flanks: the depth map interpolates across gaps up to this wide (profilers do), um.
inline constexpr std::int32_t max_gap_um = 1500;
}  // namespace scan_defaults

/// The ranges a driver accepts for them (validate(scan_settings), measure/scan_plan.hpp).
namespace scan_limits {
inline constexpr std::int32_t max_cell_um = 100000;
inline constexpr std::int32_t max_threshold_um = 1000000;
inline constexpr double max_min_area_mm2 = 1e12;
inline constexpr std::int32_t max_rim_margin_cells = 1000;
inline constexpr std::int32_t max_datum_ring_cells = 1000;
inline constexpr std::int32_t max_gap_um = 1000000;
}  // namespace scan_limits

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_SCAN_DEFAULTS_HPP
