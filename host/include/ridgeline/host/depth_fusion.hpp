// ridgeline host library: the fusion of the integrated photometric surface with the laser
// points into one dense, metric depth map (issue 15 item 5, seed section 3.4), over a whole
// image on the host. The per-row weighting is fusion/anchor.hpp's (weight 1 on a laser line,
// falling linearly with the distance to the nearest line on each side), the distance of every
// pixel to the nearest laser point fusion/laser_distance.hpp's.
#ifndef RIDGELINE_HOST_DEPTH_FUSION_HPP
#define RIDGELINE_HOST_DEPTH_FUSION_HPP

#include <cstdint>
#include <vector>

#include "ridgeline/fusion/anchor.hpp"
#include "ridgeline/host/normal_integration.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::host {

/// One triangulated laser point: the image row, the sub-pixel column of the laser centre and
/// the camera-frame depth Z (mm) of the triangulated point.
struct laser_depth_point {
  std::int32_t row = 0;
  float x_px = 0.0f;
  double z_mm = 0.0;
  std::int32_t frame = 0;  ///< the laser line (frame) it belongs to
};

/// What the fused map is made of (the last two are the benchmark's comparisons).
enum class fusion_mode : std::uint8_t {
  fused,             ///< ln Z_photometric + the laser residual interpolated between the lines
  laser_only,        ///< ln Z_laser interpolated between the lines, no photometric shape
  photometric_only,  ///< ln Z_photometric + one constant (the median laser residual)
};

struct fusion_options {
  fusion_mode mode = fusion_mode::fused;
  fusion::anchor_limits limits{};
  /// A laser point whose residual differs from the median of the residuals of its row by more
  /// than this (ln Z; 0.01 is 4 mm at 400 mm) is left out as an outlier (a wrong centre, a
  /// reflection); 0 keeps every point.
  double outlier_log_depth = 0.01;
  /// The residual of each point is replaced by the mean over the points of the same line
  /// (frame) within this many rows on either side before the interpolation: the photometric
  /// surface's error is smooth along a line, the laser's centre noise is not, so averaging
  /// 2 k + 1 rows lowers the laser's noise by sqrt(2 k + 1) and keeps the correction. 0: the
  /// residual of every point as it is (the fused map passes exactly through the points).
  std::int32_t line_smoothing_rows = 32;
  /// Then the interpolated residual field is averaged along each row over this many pixels on
  /// either side (its known values only): across the lines, whose noise is independent, where
  /// the line smoothing works along them. 0: none.
  std::int32_t field_smoothing_px = 24;
  /// Fuse each region of the surface on its own (label_regions): the outlier test, the line
  /// smoothing, the row and column interpolation and the field smoothing use only the points
  /// and values of the pixel's own region, so nothing is carried across a depth discontinuity
  /// (a wall, an occluding edge, a shadow), and a region no laser point reaches stays NaN.
  /// false: the whole image as one region (laser_only always is).
  bool split_regions = true;
  /// Pixels of an anchored region that the row and column interpolation leave unknown (rows
  /// and columns of the region that no point of it reaches within the limits) take the median
  /// residual of the region's points: the region's shape is the photometric one, its offset the
  /// laser's. false: they stay NaN.
  bool fill_regions = true;
  /// label_regions' erosion (px): bridges of known pixels up to twice this wide do not join
  /// two regions. Wider bridges (an occluding edge's corner where no shadow parts the two
  /// surfaces) are cut by the laser (step_log_depth).
  std::int32_t region_erosion_px = 2;
  /// With split_regions, depth steps the normals miss: neighbouring laser points (the same line
  /// on the next rows, the next line on a row) whose raw residuals differ by more than this (ln
  /// Z; 0.004 is 1.6 mm at 400 mm) are not joined, and each region is cut between the clusters
  /// of joined points: every pixel takes the cluster of the point whose growth reaches it
  /// first, the growth going through the pixels far from any unknown one (16 px, then 8, 4, 2,
  /// 0) before the narrow ones. 0: off.
  double step_log_depth = 0.004;
  /// Clusters of fewer points than this are dropped (counted as outliers) where their region
  /// holds a cluster of at least this many.
  std::int32_t min_cluster_points = 8;
  /// Pixels within this many px of a place where two regions touch (a cut through known
  /// pixels) are left unknown (counted in pixels_at_cuts). 0: none.
  std::int32_t cut_margin_px = 4;
};

struct fusion_report {
  std::int32_t points_used = 0;       ///< laser points that anchored the map
  std::int32_t points_outside = 0;    ///< off the image, non-positive depth, or no photometric depth near them
  std::int32_t points_outliers = 0;   ///< left out by outlier_log_depth
  std::int32_t pixels_known = 0;      ///< pixels with a fused depth
  double median_residual = 0.0;       ///< of ln Z_laser - ln Z_photometric over the points used
  std::int32_t regions = 0;           ///< regions of the surface (label_regions; 1 without split_regions)
  std::int32_t regions_unanchored = 0;  ///< regions without a usable laser point: left NaN
  std::int32_t pixels_unanchored = 0;   ///< their pixels (known normals, no depth: nothing invented)
  std::int32_t pixels_region_filled = 0;  ///< pixels given their region's median residual (fill_regions)
  std::int32_t pixels_at_cuts = 0;        ///< known pixels left unknown next to a cut (cut_margin_px)
};

/// The regions of the surface: the connected parts (4-neighbours) of the pixels with a normal
/// (`known`, width * height), cut where the normals stop (shadows, grazing walls, background):
/// `labels` receives 1..count per pixel, 0 where unknown. With `erode` the parts are found on
/// the known pixels at least erode_px steps from an unknown one, and the rest of the known
/// pixels then join the region of a neighbour, so a bridge up to 2 erode_px wide (a few noisy
/// normals on a wall, the corner of an occluding edge) does not join two surfaces. Returns the
/// count.
/// The erosion fuse_depth uses for `options` on an image `width_px` wide.
inline std::int32_t region_erosion_for(const fusion_options& options, std::int32_t width_px) {
  (void)width_px;
  return options.region_erosion_px > 0 ? options.region_erosion_px : 0;
}

std::int32_t label_regions(std::int32_t width_px, std::int32_t height_px, const std::vector<std::uint8_t>& known,
                           std::int32_t erode_px, std::vector<std::int32_t>& labels);

/// The fused depth map: `depth_mm` (width * height of `log_photometric`'s image, row by row)
/// receives camera-frame Z in mm, NaN where unknown (no photometric depth, or no laser line
/// within the limits). `log_photometric` is the integrated ln Z up to a constant
/// (poisson_dct_solver::solve), `known` its pixels with a normal (log_depth_gradients::known).
/// `regions` (optional, width * height): the region labels to use with split_regions (e.g.
/// the labels the integration was cut with); without them label_regions(known) is used.
/// `regions_out` (optional) receives the labels the fusion ended with (the regions cut again
/// between the laser's clusters; the photometric-only mode: the input labels), for the next
/// integration to be cut with.
/// Fails (invalid_argument) when the sizes disagree or no laser point is usable.
io::outcome fuse_depth(std::int32_t width_px, std::int32_t height_px, const std::vector<double>& log_photometric,
                       const std::vector<std::uint8_t>& known, const std::vector<laser_depth_point>& points,
                       const fusion_options& options, std::vector<float>& depth_mm, fusion_report* report = nullptr,
                       const std::vector<std::int32_t>* regions = nullptr,
                       std::vector<std::int32_t>* regions_out = nullptr);

/// The distance of every pixel to the nearest laser point (px; the points' pixels rounded),
/// fusion/laser_distance.hpp's transform; +inf everywhere without points.
std::vector<float> laser_distance_px(std::int32_t width_px, std::int32_t height_px,
                                     const std::vector<laser_depth_point>& points);

}  // namespace ridgeline::host

#endif  // RIDGELINE_HOST_DEPTH_FUSION_HPP
