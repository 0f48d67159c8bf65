// ridgeline: the per-scan analysis of a depth map, the one every path runs (the chain's
// scan_volume::finish, the host's `ridgeline volume` through io::analyse_depth_map):
//
//   level_to_datum         datum-plane fit (robust: what stands on the plane is rejected) over
//                          the whole map or a rectangle of it, and rectification of the map to
//                          heights above that plane; or neither (heights already relative);
//   segment                run-length 8-connected labelling at a height threshold
//                          (depth_segmenter, measure/segment.hpp; the caller may choose the
//                          threshold, e.g. by Otsu, or classify cells itself);
//   measure_scan_regions   per region the measures of regions.hpp plus the volume (eq. 16) over
//                          the region dilated by a rim margin, above a local datum taken from a
//                          ground ring outside the rim;
//   analyse_scan_map       the three in order.
//
// No heap: the segmenter and the dilation mask are the caller's.
#ifndef RIDGELINE_MEASURE_SCAN_ANALYSIS_HPP
#define RIDGELINE_MEASURE_SCAN_ANALYSIS_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/measure/regions.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/measure/segment.hpp"

namespace ridgeline {

/// Where the datum plane comes from.
enum class datum_source : std::uint8_t {
  whole_map,  ///< robust fit over every valid cell (the default)
  roi,        ///< robust fit over the valid cells of scan_analysis_config::plane_roi
  none,       ///< no plane: the heights are used as they are (already relative to a datum)
};

/// The rules of the per-scan analysis (defaults: measure/scan_defaults.hpp).
struct scan_analysis_config {
  datum_source datum = datum_source::whole_map;
  cell_rect plane_roi{};                 ///< cells, with datum_source::roi; must lie inside the map
  plane_fit_config plane{};              ///< robust by default (MAD)
  rectify_height rectify = rectify_height::vertical_offset;  ///< exact eq.-16 volume on a tilted datum
  std::int32_t threshold_um = scan_defaults::threshold_um;   ///< segmentation: heights above this are "part"
  segment_config segment{0, scan_defaults::min_area_mm2, false};  ///< minimum height and area
  std::int32_t rim_margin_cells = scan_defaults::rim_margin_cells;  ///< 0: the region only
  /// Width of the ring outside the rim whose ground (|height| <= threshold_um) is each region's
  /// local datum (regions.hpp, region_volume_local_datum_mm3), cells; 0: the levelled plane.
  std::int32_t datum_ring_cells = scan_defaults::datum_ring_cells;
};

/// invalid_argument for threshold_um, rim_margin_cells or datum_ring_cells < 0; else ok (the
/// plane fit checks its own configuration and the ROI).
constexpr status validate(const scan_analysis_config& cfg) noexcept {
  return cfg.threshold_um < 0 || cfg.rim_margin_cells < 0 || cfg.datum_ring_cells < 0 ? status::invalid_argument
                                                                                      : status::ok;
}

/// One measured region: the measures of regions.hpp plus the rim-inclusive volume.
struct scan_region {
  region_measure measure{};
  double volume_with_rim_mm3 = 0.0;
  double local_datum_um = 0.0;   ///< the datum the rim volume was taken over (0 without a ring)
  std::size_t datum_ring_cells = 0;  ///< ground cells that made it
};

/// The datum found by level_to_datum.
struct datum_levelling {
  plane_fit_result plane{};   ///< with datum_source::none: Z = 0, nothing fitted
  rectify_stats rectified{};  ///< with datum_source::none: zero
};

/// The per-scan result.
struct scan_volume_result {
  plane_fit_result plane{};
  rectify_stats rectified{};
  segment_stats segmentation{};
  std::size_t region_count = 0;          ///< regions found (may exceed what the caller's array holds)
  std::size_t regions_written = 0;
};

/// Fits the datum plane (cfg.datum, cfg.plane_roi, cfg.plane) and rewrites `map` as heights
/// above it (cfg.rectify). Returns the fit's error (invalid_argument: ROI not inside the map
/// or a bad plane configuration; not_found: too few valid cells; numeric_failure: collinear
/// or vertical) with `map` unchanged, or rectify_to_plane's. datum_source::none: nothing.
inline result<datum_levelling> level_to_datum(const depth_map& map, const scan_analysis_config& cfg) noexcept {
  datum_levelling out;
  if (cfg.datum == datum_source::none) return out;
  const cell_rect roi = cfg.datum == datum_source::roi ? cfg.plane_roi : whole_map(map);
  const result<plane_fit_result> pf = fit_datum_plane(map, roi, cfg.plane);
  if (!pf) return pf.error();
  out.plane = *pf;
  const result<rectify_stats> rs = rectify_to_plane(map, pf->plane, cfg.rectify);
  if (!rs) return rs.error();
  out.rectified = *rs;
  return out;
}

/// The regions `seg` found on `map` (segmented already, at cfg.threshold_um or by the caller's
/// classifier), measured in the labeller's order into up to `capacity` entries of `out`: the
/// measures and the volume over the region dilated by cfg.rim_margin_cells above the local
/// datum of a cfg.datum_ring_cells ring (ground: |height| <= cfg.threshold_um). `mask` is
/// scratch of `mask_bytes` >= one byte per cell (only the boxes around the regions are touched).
/// Cost: the cells of each region's box grown by rim and ring, and the runs of its rows. Returns the number written; or the first
/// error of measure_region / region_volume_local_datum_mm3 (invalid_argument: mask too small).
template <std::size_t MaxRuns, std::size_t MaxLabels>
result<std::size_t> measure_scan_regions(const depth_map& map, const depth_segmenter<MaxRuns, MaxLabels>& seg,
                                         const scan_analysis_config& cfg, scan_region* out, std::size_t capacity,
                                         std::uint8_t* mask, std::size_t mask_bytes) noexcept {
  std::size_t written = 0;
  for (std::size_t k = 0; k < seg.region_count() && k < capacity; ++k) {
    // Only the runs of the region's rows, and only the box of its rim and ring in the mask: the
    // cost is the region's, not the map's (the same sums as over the whole run table and mask).
    const blob_moments& bm = seg.region_moments(k);
    const run_span band = runs_of_rows(seg.runs(), seg.run_count(), bm.y_min, bm.y_max);
    const result<region_measure> m = measure_region(map, seg.runs() + band.first, band.count, seg.region_blob(k));
    if (!m) return m.error();
    const result<local_datum_volume> v = detail::local_datum_volume_in_box(
        map, seg.runs() + band.first, band.count, seg.region_blob(k), cfg.rim_margin_cells, cfg.datum_ring_cells,
        cfg.threshold_um, mask, mask_bytes, false);
    if (!v) return v.error();
    out[k].measure = *m;
    out[k].volume_with_rim_mm3 = v->volume_mm3;
    out[k].local_datum_um = v->datum_um;
    out[k].datum_ring_cells = v->ring_cells;
    ++written;
  }
  return written;
}

/// The whole analysis of `map` (rewritten in place as heights above the datum): level_to_datum,
/// segmentation at cfg.threshold_um, measure_scan_regions into up to `capacity` entries of
/// `out`. Returns invalid_argument for a bad configuration (validate); level_to_datum's error;
/// buffer_full when the run or label table overflowed (seg.overflow() says which; nothing is
/// measured then); measure_scan_regions' error; ok otherwise, with result.region_count possibly
/// larger than capacity (only `capacity` written).
template <std::size_t MaxRuns, std::size_t MaxLabels>
result<scan_volume_result> analyse_scan_map(const depth_map& map, const scan_analysis_config& cfg,
                                            depth_segmenter<MaxRuns, MaxLabels>& seg, scan_region* out,
                                            std::size_t capacity, std::uint8_t* mask, std::size_t mask_bytes) noexcept {
  if (validate(cfg) != status::ok) return status::invalid_argument;
  scan_volume_result r;
  const result<datum_levelling> lv = level_to_datum(map, cfg);
  if (!lv) return lv.error();
  r.plane = lv->plane;
  r.rectified = lv->rectified;
  const status ss = seg.segment(map, cfg.threshold_um, cfg.segment);
  r.segmentation = seg.stats();
  if (ss != status::ok) return ss;
  r.region_count = seg.region_count();
  const result<std::size_t> n = measure_scan_regions(map, seg, cfg, out, capacity, mask, mask_bytes);
  if (!n) return n.error();
  r.regions_written = *n;
  return r;
}

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_SCAN_ANALYSIS_HPP
