// ridgeline io library: the volume analysis of a depth map, as one call, and its report as
// JSON (format "ridgeline-volume-report", version 1). The analysis is the chain's own
// (measure/scan_analysis.hpp: datum plane -> rectification -> segmentation -> region measures
// with the rim-inclusive volume over a local datum); this adds the plane modes and the Otsu
// thresholds of `ridgeline volume`, host storage and messages for a person. Used by
// `ridgeline volume`; `ridgeline scan` runs the same analysis inside scan_volume::finish.
//
// Host code: the segmentation tables (about 12 MB) and a copy of the map are allocated here;
// the caller's map is never changed.
#ifndef RIDGELINE_IO_VOLUME_REPORT_HPP
#define RIDGELINE_IO_VOLUME_REPORT_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/measure/regions.hpp"
#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/measure/segment.hpp"

namespace ridgeline::io {

inline constexpr const char* volume_report_format_name = "ridgeline-volume-report";
inline constexpr int volume_report_format_version = 1;

/// Capacities of the segmentation tables: more foreground runs or provisional labels than this
/// is an error (never a silent truncation).
inline constexpr std::size_t volume_max_runs = std::size_t{1} << 19;    // 524288
inline constexpr std::size_t volume_max_labels = std::size_t{1} << 16;  // 65536

/// Where the datum plane comes from.
enum class volume_plane_mode : std::uint8_t {
  automatic,  ///< robust fit over every valid cell of the map (the default)
  roi,        ///< robust fit over the valid cells of volume_options::plane_roi
  none,       ///< no plane: the heights are used as they are (already relative to a datum)
};

/// How foreground cells are told from the background on the rectified map.
enum class volume_threshold_mode : std::uint8_t {
  fixed,    ///< height > volume_options::threshold_um (the default)
  otsu_1d,  ///< height > Otsu's threshold of the height histogram
  otsu_3d,  ///< the paper's 3D Otsu (height, 3x3 mean, 3x3 median; 32 levels per component)
};

const char* to_string(volume_plane_mode m) noexcept;      ///< "auto", "roi", "none"
const char* to_string(volume_threshold_mode m) noexcept;  ///< "fixed", "otsu-1d", "otsu-3d"

struct volume_options {
  volume_plane_mode plane = volume_plane_mode::automatic;
  cell_rect plane_roi{};  ///< cells, used with volume_plane_mode::roi; must lie inside the map
  plane_fit_config plane_fit{};  ///< robust = mad, k = 3 by default
  /// vertical_offset: eq. 16 volumes carry no tilt error (Cavalieri); see plane_fit.hpp.
  rectify_height rectify = rectify_height::vertical_offset;
  /// The defaults are the scan's (measure/scan_defaults.hpp), so that a map gives the volumes
  /// `ridgeline scan` gives.
  volume_threshold_mode threshold = volume_threshold_mode::fixed;
  std::int32_t threshold_um = scan_defaults::threshold_um;  ///< with volume_threshold_mode::fixed
  std::int32_t min_height_um = 0;  ///< drop regions whose highest cell is below this
  double min_area_mm2 = scan_defaults::min_area_mm2;  ///< drop regions with a smaller footprint
  bool drop_border_regions = false;
  /// The volume is taken over the region dilated by this many cells (0: the region alone).
  std::int32_t rim_margin_cells = scan_defaults::rim_margin_cells;
  /// Width of the ground ring outside the rim that is each region's local datum (0: the plane).
  std::int32_t datum_ring_cells = scan_defaults::datum_ring_cells;
};

/// Everything analyse_depth_map found. Regions are in order of first appearance (top row
/// first) and numbered from 1.
struct volume_report {
  // The map.
  std::int32_t width_cells = 0, height_cells = 0;
  std::int32_t dx_um = 0, dy_um = 0, x0_um = 0, y0_um = 0;
  std::int64_t valid_cells = 0;
  // The datum plane (identity plane Z = 0 with volume_plane_mode::none).
  volume_plane_mode plane_mode = volume_plane_mode::automatic;
  cell_rect plane_roi{};        ///< the cells fitted (the whole map for automatic)
  plane_robustness plane_robust = plane_robustness::mad;
  plane_fit_result plane{};     ///< plane, RMS residual, used / rejected cells, iterations
  double plane_tilt_deg = 0.0;
  rectify_height rectify = rectify_height::vertical_offset;
  rectify_stats rectified{};    ///< cells rewritten / clamped, largest height
  // The threshold.
  volume_threshold_mode threshold_mode = volume_threshold_mode::fixed;
  std::int32_t threshold_um = 0;  ///< foreground: rectified height > this (3D: the height component)
  /// 3D Otsu only (else equal to threshold_um): the 3x3 mean and the 3x3 median of a
  /// foreground cell are above these too.
  std::int32_t threshold_mean_um = 0;
  std::int32_t threshold_median_um = 0;
  // The segmentation.
  std::int32_t min_height_um = 0;
  double min_area_mm2 = 0.0;
  segment_stats segmentation{};  ///< runs, blobs, kept, dropped_low / small / border
  std::size_t max_runs = volume_max_runs;
  std::size_t max_labels = volume_max_labels;
  std::int32_t rim_margin_cells = 0;
  std::int32_t datum_ring_cells = 0;
  // The result: per region the measures and the rim-inclusive volume (measure_scan_regions).
  std::vector<scan_region> regions;
  double total_volume_mm3 = 0.0;                  ///< rim-inclusive (scan_region::volume_with_rim_mm3)
  double total_volume_above_threshold_mm3 = 0.0;  ///< over the regions alone (region_measure::volume_mm3)
  double total_area_mm2 = 0.0;
};

/// Copies `map`, fits the datum plane (opt.plane), rectifies the copy (opt.rectify), finds
/// the threshold (opt.threshold), segments (depth_segmenter, 8-connected) and measures every
/// kept region (measure_scan_regions: rim margin, local datum ring) into `out` (overwritten);
/// level_to_datum and measure_scan_regions of measure/scan_analysis.hpp, as scan_volume::finish. Fails, with a message for a person,
/// when the map is empty or has no valid cell; the plane ROI is not inside the map; the plane
/// fit fails (too few cells, collinear, vertical); rectification fails; Otsu finds no split
/// (all heights in one bin); or the segmentation tables overflow (more than volume_max_runs
/// runs or volume_max_labels labels: the counts are in the message). On failure `out` holds
/// what was found before the failing step (map, plane, threshold) and no regions.
/// With `maps`, also the levelled copy of the map (heights above the datum plane) and the
/// region label of every cell (0 none, k + 1 region k; io::region_labels_of), for the preview
/// picture (height_preview.hpp); both are set once the segmentation succeeded, else left as given.
struct volume_maps {
  depth_map_data levelled;
  std::vector<std::int32_t> labels;
};
outcome analyse_depth_map(const depth_map& map, const volume_options& opt, volume_report& out,
                          volume_maps* maps = nullptr);

/// The report as JSON text (ends with a newline): format, version, map, plane, rectify,
/// threshold, segmentation counters, total_volume_mm3 (rim-inclusive),
/// total_volume_above_threshold_mm3, total_area_mm2, and a `regions` array whose entries hold
/// id, cell_count, volume_mm3 (rim-inclusive), local_datum_um, datum_ring_cells,
/// volume_above_threshold_mm3, area_mm2, max_height_mm, mean_height_mm, centroid_mm
/// [x, y], bbox_mm [x_min, y_min, x_max, y_max], bbox_cells [i0, j0, i1, j1] (inclusive),
/// length_mm, width_mm, width_moment_mm, axis_angle_deg and touches_border. tools/README.md
/// lists every field.
std::string volume_report_json(const volume_report& r);

/// One region's fields as both reports write them (inside an object the caller opened): id,
/// cell_count, volume_mm3 (rim-inclusive), local_datum_um, datum_ring_cells,
/// volume_above_threshold_mm3, area_mm2, max_height_mm, mean_height_mm, centroid_mm, bbox_mm,
/// bbox_cells, length_mm, width_mm, width_moment_mm, axis_angle_deg, touches_border.
void region_json_fields(json_writer& w, std::size_t id, const scan_region& r);

/// The regions as a table for a person (a header line, then one line per region, then the
/// total), as `ridgeline volume` prints it.
std::string volume_report_table(const volume_report& r);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_VOLUME_REPORT_HPP
