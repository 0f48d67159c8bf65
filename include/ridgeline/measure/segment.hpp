// ridgeline: connectivity-based segmentation of a rectified depth map.
//
// Paper section 4.2, Figure 13: the map is binarised (a height threshold, e.g. from Otsu, or
// the 3D Otsu classifier), run-length encoded and labelled by 8-connectivity on the runs
// (core/run_length_labels.hpp: union-find on fixed tables, overflow reported), and the regions
// are filtered geometrically: a region is kept when its highest cell reaches min_height_um and
// its area reaches min_area_mm2 ("convex depth features that exceed a predefined depth
// threshold"). Integer per-cell work; no heap.
#ifndef RIDGELINE_MEASURE_SEGMENT_HPP
#define RIDGELINE_MEASURE_SEGMENT_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/run_length_labels.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"

namespace ridgeline {

/// A classifier for depth_segmenter / run_labeller::label_rows: foreground is a valid cell
/// higher than threshold_um.
class height_above_classifier {
 public:
  constexpr height_above_classifier(const depth_map& map, std::int32_t threshold_um) noexcept
      : map_(&map), threshold_um_(threshold_um) {}
  void begin_row(std::int32_t y) noexcept { row_ = map_->row_ptr(y); }
  bool operator()(std::int32_t x) const noexcept {
    return row_[x] != depth_invalid_um && row_[x] > threshold_um_;
  }

 private:
  const depth_map* map_;
  std::int32_t threshold_um_;
  const std::int32_t* row_ = nullptr;
};

/// Geometric filtering of the labelled regions.
struct segment_config {
  std::int32_t min_height_um = 0;  ///< keep a region only if its highest cell is >= this
  double min_area_mm2 = 0.0;       ///< keep a region only if its area (cells x dx x dy) is >= this
  bool drop_border_regions = false;  ///< drop regions touching the map's first/last row or column
};

/// What segment() found and dropped: blobs == kept + dropped_low + dropped_small + dropped_border.
struct segment_stats {
  std::size_t runs = 0;            ///< foreground runs
  std::size_t blobs = 0;           ///< 8-connected regions before filtering
  std::size_t kept = 0;            ///< regions that passed the filters
  std::size_t dropped_low = 0;     ///< highest cell below min_height_um
  std::size_t dropped_small = 0;   ///< area below min_area_mm2
  std::size_t dropped_border = 0;  ///< touching the border (drop_border_regions)
};

/// Segments depth maps with room for MaxRuns runs and MaxLabels provisional labels (see
/// run_labeller; maps up to 32767 x 32767 cells). About 12 MaxRuns + 92 MaxLabels bytes.
template <std::size_t MaxRuns, std::size_t MaxLabels>
class depth_segmenter {
 public:
  /// Binarises `map` as height > threshold_um, labels and filters. Returns
  /// - ok: region_count() regions kept (possibly 0), stats() says how many were dropped;
  /// - invalid_argument: the map is empty (or null);
  /// - buffer_full: more runs than MaxRuns or labels than MaxLabels (overflow() says which);
  ///   no region is reported then.
  status segment(const depth_map& map, std::int32_t threshold_um, const segment_config& cfg) noexcept {
    height_above_classifier c(map, threshold_um);
    return segment_with(map, c, cfg);
  }

  /// As segment(), with any row classifier: classify.begin_row(y), then classify(x) -> bool
  /// (e.g. otsu3d_classifier). Foreground cells must be valid cells of `map`.
  template <typename RowClassifier>
  status segment_with(const depth_map& map, RowClassifier& classify, const segment_config& cfg) noexcept {
    stats_ = segment_stats{};
    region_count_ = 0;
    if (map.empty() || map.data() == nullptr) return status::invalid_argument;
    const status s = labels_.label_rows(map.width_cells(), map.height_cells(), classify);
    if (s != status::ok) return s;
    stats_.runs = labels_.run_count();
    stats_.blobs = labels_.blob_count();
    for (std::size_t b = 0; b < labels_.blob_count(); ++b) max_um_[b] = depth_invalid_um;
    for (std::size_t k = 0; k < labels_.run_count(); ++k) {
      const pixel_run& r = labels_.runs()[k];
      const std::int32_t* row = map.row_ptr(r.row);
      std::int32_t& m = max_um_[r.blob];
      for (std::int32_t x = r.x_first; x <= r.x_last; ++x) m = row[x] > m ? row[x] : m;
    }
    const double cell_mm2 = static_cast<double>(map.cell_area_um2()) * 1e-6;
    for (std::size_t b = 0; b < labels_.blob_count(); ++b) {
      const blob_moments& bm = labels_.blob(b);
      if (max_um_[b] < cfg.min_height_um) {
        ++stats_.dropped_low;
      } else if (static_cast<double>(bm.area_px) * cell_mm2 < cfg.min_area_mm2) {
        ++stats_.dropped_small;
      } else if (cfg.drop_border_regions && bm.touches_border) {
        ++stats_.dropped_border;
      } else {
        kept_[region_count_++] = static_cast<std::int32_t>(b);
      }
    }
    stats_.kept = region_count_;
    return status::ok;
  }

  /// Which table overflowed in the last segment() (none after success).
  labelling_overflow overflow() const noexcept { return labels_.overflow(); }
  const segment_stats& stats() const noexcept { return stats_; }

  /// Regions kept by the filters, in order of first appearance (top row first).
  std::size_t region_count() const noexcept { return region_count_; }
  /// The labeller's blob index of kept region k (the `blob` field of its runs).
  std::int32_t region_blob(std::size_t k) const noexcept {
    return RIDGELINE_ASSERT(k < region_count_), kept_[k];
  }
  /// Cell count, bounding box (cells) and integer moments of kept region k.
  const blob_moments& region_moments(std::size_t k) const noexcept { return labels_.blob(static_cast<std::size_t>(region_blob(k))); }
  /// Highest cell of kept region k, um.
  std::int32_t region_max_height_um(std::size_t k) const noexcept { return max_um_[region_blob(k)]; }

  /// All foreground runs (kept or not) in row order; run.blob is the labeller's blob index.
  const pixel_run* runs() const noexcept { return labels_.runs(); }
  std::size_t run_count() const noexcept { return labels_.run_count(); }
  const run_labeller<MaxRuns, MaxLabels>& labeller() const noexcept { return labels_; }

 private:
  run_labeller<MaxRuns, MaxLabels> labels_{};
  std::int32_t max_um_[MaxLabels] = {};
  std::int32_t kept_[MaxLabels] = {};
  std::size_t region_count_ = 0;
  segment_stats stats_{};
};

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_SEGMENT_HPP
