// ridgeline: which measured region is which feature of a simulated part. A region of a scan
// (measure/scan_analysis.hpp: centroid in map coordinates, X as the part's, Y = part Y -
// scan_setup::y_start_mm) is the feature whose footprint-box centre lies nearest its centroid,
// within max_match_distance_mm; one rule for the tests, the benchmarks and `ridgeline scan`.
#ifndef RIDGELINE_SIM_SCAN_MATCH_HPP
#define RIDGELINE_SIM_SCAN_MATCH_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline::sim {

/// A region farther than this from every feature's footprint centre is no feature's, mm.
inline constexpr double max_match_distance_mm = 3.0;

/// The centre of feature `f`'s footprint box in the map coordinates of a scan with `setup`, mm.
inline void feature_centre_in_map_mm(const scan_feature& f, const scan_setup& setup, double& x_mm,
                                     double& y_mm) noexcept {
  const detail::feature_geometry g = detail::make_feature_geometry(f);
  x_mm = 0.5 * (g.box[0] + g.box[1]);
  y_mm = 0.5 * (g.box[2] + g.box[3]) - setup.y_start_mm;
}

/// A region's feature.
struct region_match {
  std::int32_t feature = -1;  ///< index into part.features; -1: none within max_match_distance_mm
  double distance_mm = 0.0;   ///< centroid to that feature's footprint centre
};

/// For each of `count` regions, the nearest feature of `part` (scanned with `setup`) within
/// max_match_distance_mm into out[k] (ties: the lower feature index).
inline void match_regions_to_features(const scan_region* regions, std::size_t count, const scan_part& part,
                                      const scan_setup& setup, region_match* out) noexcept {
  for (std::size_t k = 0; k < count; ++k) {
    region_match m;
    double best = max_match_distance_mm;
    for (std::int32_t i = 0; i < part.feature_count && i < max_scan_features; ++i) {
      double cx = 0.0, cy = 0.0;
      feature_centre_in_map_mm(part.features[static_cast<std::size_t>(i)], setup, cx, cy);
      const double d = std::hypot(regions[k].measure.centroid_x_mm - cx, regions[k].measure.centroid_y_mm - cy);
      if (d < best) {
        best = d;
        m.feature = i;
        m.distance_mm = d;
      }
    }
    out[k] = m;
  }
}

/// The other way round: for each feature f of `feature_count`, the region matched to it (by
/// match_regions_to_features, `matches` of `count` regions) that lies nearest, into
/// region_of_feature[f]; -1 when no region is f's.
inline void regions_of_features(const region_match* matches, std::size_t count, std::int32_t feature_count,
                                std::int32_t* region_of_feature) noexcept {
  for (std::int32_t f = 0; f < feature_count; ++f) {
    std::int32_t best = -1;
    for (std::size_t k = 0; k < count; ++k)
      if (matches[k].feature == f && (best < 0 || matches[k].distance_mm < matches[best].distance_mm))
        best = static_cast<std::int32_t>(k);
    region_of_feature[f] = best;
  }
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SCAN_MATCH_HPP
