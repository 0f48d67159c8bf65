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
};

struct fusion_report {
  std::int32_t points_used = 0;       ///< laser points that anchored the map
  std::int32_t points_outside = 0;    ///< off the image, non-positive depth, or no photometric depth near them
  std::int32_t points_outliers = 0;   ///< left out by outlier_log_depth
  std::int32_t pixels_known = 0;      ///< pixels with a fused depth
  double median_residual = 0.0;       ///< of ln Z_laser - ln Z_photometric over the points used
};

/// The fused depth map: `depth_mm` (width * height of `log_photometric`'s image, row by row)
/// receives camera-frame Z in mm, NaN where unknown (no photometric depth, or no laser line
/// within the limits). `log_photometric` is the integrated ln Z up to a constant
/// (poisson_dct_solver::solve), `known` its pixels with a normal (log_depth_gradients::known).
/// Fails (invalid_argument) when the sizes disagree or no laser point is usable.
io::outcome fuse_depth(std::int32_t width_px, std::int32_t height_px, const std::vector<double>& log_photometric,
                       const std::vector<std::uint8_t>& known, const std::vector<laser_depth_point>& points,
                       const fusion_options& options, std::vector<float>& depth_mm, fusion_report* report = nullptr);

/// The distance of every pixel to the nearest laser point (px; the points' pixels rounded),
/// fusion/laser_distance.hpp's transform; +inf everywhere without points.
std::vector<float> laser_distance_px(std::int32_t width_px, std::int32_t height_px,
                                     const std::vector<laser_depth_point>& points);

}  // namespace ridgeline::host

#endif  // RIDGELINE_HOST_DEPTH_FUSION_HPP
