// ridgeline: what a calibration reports beyond its result, shared by the lifting-platform and
// the two-step methods: one record per least-squares pass, one per board view (a platform step
// or a free pose), warnings, and a progress hook a tool can print from.
#ifndef RIDGELINE_CALIB_CALIB_REPORT_HPP
#define RIDGELINE_CALIB_CALIB_REPORT_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/calib/lm.hpp"

namespace ridgeline {
namespace calib {

/// Which least-squares pass a record describes.
enum class calib_pass : std::uint8_t {
  camera = 0,     ///< intrinsics and pose(s) from the dots alone (both methods)
  joint_initial,  ///< auto: the joint refinement with weights from the initial residuals
  joint,          ///< auto: the joint refinement with weights from the first joint pass
  world_pose,     ///< two-step: the world board's pose with the camera fixed
};

constexpr const char* to_string(calib_pass p) noexcept {
  switch (p) {
    case calib_pass::camera: return "camera";
    case calib_pass::joint_initial: return "joint (initial weights)";
    case calib_pass::joint: return "joint";
    case calib_pass::world_pose: return "world pose";
  }
  return "?";
}

/// One least-squares pass. Parameter indices are those of the method's parameter order
/// (auto_param, or two_step_param for the intrinsics and 9 + 6 p + k for pose p's k-th value).
struct calib_pass_report {
  calib_pass pass = calib_pass::camera;
  lm_stop stop = lm_stop::bad_start;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double reprojection_rms_px = 0.0;  ///< of the dots, Euclidean, at the pass's end
  std::size_t residuals = 0;
  int free_parameters = 0;
  std::uint64_t fixed_mask = 0;           ///< held fixed (bits of the parameter order, < 64)
  std::uint64_t ill_determined_mask = 0;  ///< free but not determined by the data
  double min_relative_eigenvalue = 1.0;   ///< of the unit-diagonal normal matrix
  int correlated_i = -1;                  ///< the most correlated pair, -1 when none
  int correlated_j = -1;
  double correlation = 0.0;
  std::uint8_t distortion_fixed = 0;      ///< distortion terms held at 0 (bit 0 k1 .. 4 p2)
};

/// One board view (a platform step or a free pose) after the final pass.
struct calib_view_stats {
  std::uint32_t dots = 0;
  double reprojection_rms_px = 0.0;
  double worst_px = 0.0;        ///< the worst dot's reprojection error
  std::int16_t worst_row = -1;  ///< its board index
  std::int16_t worst_col = -1;
  std::uint32_t stripe_used = 0;
  std::uint32_t stripe_dropped = 0;  ///< outside the board, too few dots around, no ray
  double plane_rms_um = 0.0;          ///< the used stripe points' distance from the laser plane
};

/// Warnings on a calibration that was returned (bits of calib_report_warnings).
namespace calib_warning {
enum : std::uint32_t {
  /// A parameter other than a distortion term is not determined by the data: the calibration
  /// fits the board views but may map wrongly away from them (more steps over a larger lift, or
  /// more varied poses).
  ill_determined = 1u << 0,
  /// Two parameters are correlated beyond 1 - 1e-6: they trade off against each other so
  /// closely that the data tell little but their combination. (Correlations of 0.9999 between
  /// the principal point and the translation are normal for a narrow view: not warned.)
  strong_correlation = 1u << 1,
  /// A dot's reprojection error exceeds 6 x the RMS: a misdetected dot or a wrong board spec.
  outlier_dot = 1u << 2,
  /// Fewer than 3 x the free parameters of stripe points (auto) or fewer than 50 (two-step).
  few_stripe_points = 1u << 3,
  /// The calibration's own uncertainty, propagated to the stripe points (self_check.hpp), is
  /// large beside the stripe noise: mapped points are predicted to be more than
  /// imprecise_ratio_limit (1.5) x as far from the truth as the true calibration would put them.
  imprecise = 1u << 4,
};
}

/// Describes one warning bit in a sentence.
constexpr const char* calib_warning_text(std::uint32_t bit) noexcept {
  switch (bit) {
    case calib_warning::ill_determined:
      return "a camera or pose parameter is not determined by the data: the result may map wrongly away from the "
             "calibration views (use more steps over a larger lift, or more varied poses)";
    case calib_warning::strong_correlation: return "two parameters are correlated beyond 1 - 1e-6";
    case calib_warning::outlier_dot: return "a dot's reprojection error exceeds 6 x the RMS (misdetection?)";
    case calib_warning::few_stripe_points: return "few stripe points for the laser plane";
    case calib_warning::imprecise:
      return "the calibration's own uncertainty is large beside the stripe noise: mapped points are predicted to be "
             "more than 1.5 x as far from the truth as with an exact calibration (more views, more dots per view, "
             "less dot noise; two-step: the world board image alone fixes the world frame)";
    default: return "unknown warning";
  }
}

/// The correlation above which calib_warning::strong_correlation is set.
inline constexpr double strong_correlation_limit = 1.0 - 1e-6;

inline constexpr std::size_t max_calib_passes = 12;

/// Called after every pass (may be null): a tool prints progress from it. `context` is the
/// options' progress_context.
using calib_progress_fn = void (*)(void* context, const calib_pass_report& pass);

namespace detail {

template <int N>
inline calib_pass_report pass_report_of(calib_pass pass, const lm_report<N>& lm) noexcept {
  calib_pass_report r;
  r.pass = pass;
  r.stop = lm.reason;
  r.iterations = lm.iterations;
  r.initial_cost = lm.initial_cost;
  r.final_cost = lm.final_cost;
  r.residuals = lm.residual_count;
  r.free_parameters = lm.free_parameters;
  r.fixed_mask = lm.fixed_mask;
  r.ill_determined_mask = lm.ill_determined_mask;
  r.min_relative_eigenvalue = lm.min_relative_eigenvalue;
  r.correlated_i = lm.correlated_i;
  r.correlated_j = lm.correlated_j;
  r.correlation = lm.correlation;
  return r;
}

}  // namespace detail

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_CALIB_REPORT_HPP
