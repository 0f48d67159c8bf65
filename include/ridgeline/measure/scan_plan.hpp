// ridgeline: setting a scan up, the one way every driver does it (the head, `ridgeline scan`,
// the benchmarks and tests): the depth map's geometry from the calibration (plan_scan_map) and
// the chain's configuration from a driver's settings (make_scan_volume_config). Then
//
//   scan_volume::begin(cal, map over plan's cells, cfg)  ->  push_frame_trigger / _encoder per
//   frame  ->  finish(regions, capacity, mask, mask bytes)
//
// (measure/scan_volume.hpp). The defaults are measure/scan_defaults.hpp's.
#ifndef RIDGELINE_MEASURE_SCAN_PLAN_HPP
#define RIDGELINE_MEASURE_SCAN_PLAN_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/reflection.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/measure/scan_volume.hpp"

namespace ridgeline {

/// The geometry of a scan's depth map: X across the platform the camera sees (cells of dx_um,
/// aligned to whole cells from X = 0), Y one row per trigger (or per row_um of encoder travel).
struct scan_map_plan {
  std::int32_t width_cells = 0;
  std::int32_t height_cells = 0;
  std::int32_t dx_um = 0;
  std::int32_t dy_um = 0;
  std::int32_t x0_um = 0;  ///< X of column 0's centre
  std::int32_t y0_um = 0;  ///< Y of row 0 (the first trigger, or encoder count 0)
  double platform_x_lo_mm = 0.0;  ///< what the camera sees of world Z = 0 (calib::platform_x_range_mm)
  double platform_x_hi_mm = 0.0;

  /// Cells of the map (the caller's storage, and the dilation mask's bytes).
  constexpr std::size_t cell_count() const noexcept {
    return static_cast<std::size_t>(width_cells) * static_cast<std::size_t>(height_cells);
  }
  /// The map over `cells` (cell_count() of them, row stride width_cells).
  result<depth_map> map_over(std::int32_t* cells) const noexcept {
    return depth_map::create(cells, width_cells, height_cells, width_cells, dx_um, dy_um, x0_um, y0_um);
  }
};

/// The map of a scan of `rows` rows (frames per scan) of `row_um` um (the trigger pitch; for
/// an encoder scan the travel per row) with cells `cell_um` across, over the X range of world
/// Z = 0 the calibration sees: columns floor(x_lo / dx) .. ceil(x_hi / dx). Returns
/// - invalid_argument: cell_um, rows or row_um < 1, max_width_cells < 1;
/// - not_found: the calibration does not see the platform (no image border point maps to
///   world Z = 0);
/// - numeric_failure: the view lies beyond +-2000 m (a broken calibration);
/// - too_large: the platform is wider than max_width_cells cells (the chain's MaxWidthCells;
///   a larger cell_um helps).
inline result<scan_map_plan> plan_scan_map(const calib::sensor_calibration& cal, std::int32_t cell_um, std::int32_t rows,
                                           std::int32_t row_um, std::int32_t max_width_cells) noexcept {
  if (cell_um < 1 || rows < 1 || row_um < 1 || max_width_cells < 1) return status::invalid_argument;
  scan_map_plan p;
  if (!calib::platform_x_range_mm(cal, p.platform_x_lo_mm, p.platform_x_hi_mm)) return status::not_found;
  const double dx = cell_um;
  const double lo_cell = std::floor(p.platform_x_lo_mm * 1000.0 / dx);
  const double hi_cell = std::ceil(p.platform_x_hi_mm * 1000.0 / dx);
  if (!(std::fabs(lo_cell * dx) <= 2e9) || !(std::fabs(hi_cell * dx) <= 2e9)) return status::numeric_failure;
  const double width = hi_cell - lo_cell + 1.0;
  if (width > static_cast<double>(max_width_cells)) return status::too_large;
  p.width_cells = static_cast<std::int32_t>(width);
  p.height_cells = rows;
  p.dx_um = cell_um;
  p.dy_um = row_um;
  p.x0_um = static_cast<std::int32_t>(lo_cell * dx);
  p.y0_um = 0;
  return p;
}

/// What a driver lets its user choose for a scan; the defaults are the scan's
/// (scan_defaults). make_scan_volume_config turns it into the chain's configuration.
struct scan_settings {
  /// The extraction (axis, centre, weight, gradient threshold, bit-depth levels...). Its policy
  /// is used unless `transparent` replaces it (see policy_given).
  extractor_config extraction{};
  std::int32_t cell_um = scan_defaults::cell_um;        ///< map cell across the scan, um
  std::int32_t pitch_um = 100;                          ///< travel per trigger, um
  std::int64_t encoder_um_per_count_q16 = 65536;        ///< travel per encoder count, um x 65536
  std::int32_t max_gap_um = scan_defaults::max_gap_um;  ///< widest gap interpolated across, um
  std::int32_t threshold_um = scan_defaults::threshold_um;
  double min_area_mm2 = scan_defaults::min_area_mm2;
  std::int32_t rim_margin_cells = scan_defaults::rim_margin_cells;
  std::int32_t datum_ring_cells = scan_defaults::datum_ring_cells;
  /// Transparent parts (for_transparent_parts): leading edge, reflection side from the
  /// calibration, fit; `policy_given` / `reflection_given` keep the user's choice instead.
  bool transparent = false;
  bool policy_given = false;
  reflection_side reflection = reflection_side::none;  ///< the correction's side (none: off)
  bool reflection_given = false;
};

/// invalid_argument when a setting lies outside scan_limits (cell_um 1..max_cell_um, pitch_um
/// >= 1, threshold 0..max, min area 0..max, rim and ring 0..max, gap 0..max); else ok.
constexpr status validate(const scan_settings& s) noexcept {
  const bool ok = s.cell_um >= 1 && s.cell_um <= scan_limits::max_cell_um && s.pitch_um >= 1 &&
                  s.threshold_um >= 0 && s.threshold_um <= scan_limits::max_threshold_um && s.min_area_mm2 >= 0.0 &&
                  s.min_area_mm2 <= scan_limits::max_min_area_mm2 && s.rim_margin_cells >= 0 &&
                  s.rim_margin_cells <= scan_limits::max_rim_margin_cells && s.datum_ring_cells >= 0 &&
                  s.datum_ring_cells <= scan_limits::max_datum_ring_cells && s.max_gap_um >= 0 &&
                  s.max_gap_um <= scan_limits::max_gap_um;
  return ok ? status::ok : status::invalid_argument;
}

/// The chain's configuration for `s`: its extraction, the trigger pitch and encoder scale in
/// the builder's Q16, the gap rule, threshold, minimum area, rim and ring; then
/// for_transparent_parts when s.transparent, with the policy kept when s.policy_given and the
/// reflection side set to s.reflection unless transparent without reflection_given. Checks
/// nothing (validate(s), and scan_volume::begin checks the rest).
constexpr scan_volume_config make_scan_volume_config(const scan_settings& s) noexcept {
  scan_volume_config cfg;
  cfg.extraction = s.extraction;
  cfg.depth.trigger_pitch_um_q16 = static_cast<std::int64_t>(s.pitch_um) * 65536;
  cfg.depth.encoder_um_per_count_q16 = s.encoder_um_per_count_q16;
  cfg.depth.max_gap_um = s.max_gap_um;
  cfg.threshold_um = s.threshold_um;
  cfg.segment.min_area_mm2 = s.min_area_mm2;
  cfg.rim_margin_cells = s.rim_margin_cells;
  cfg.datum_ring_cells = s.datum_ring_cells;
  if (s.transparent) cfg = for_transparent_parts(cfg);
  if (!s.transparent || s.reflection_given) cfg.reflection.side = s.reflection;
  if (s.transparent && s.policy_given) cfg.extraction.policy = s.extraction.policy;
  return cfg;
}

/// Whether scan_volume::begin needs the calibration to say which end of a line the stripe
/// rises towards (calib::rising_end): with spot_policy::leading_edge or an automatic reflection
/// side. When begin() refuses such a configuration, that is the likely reason.
constexpr bool needs_rising_end(const scan_volume_config& cfg) noexcept {
  return cfg.extraction.policy == spot_policy::leading_edge || cfg.reflection.side == reflection_side::automatic;
}

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_SCAN_PLAN_HPP
