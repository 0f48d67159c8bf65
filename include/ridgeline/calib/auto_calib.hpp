// ridgeline: automatic calibration on a lifting platform (transparent-adhesive paper, sect. 2.2,
// eq. 3-6): the board lies on a platform that lifts in known Z steps under a fixed camera and
// laser; at each step one board image (dots) and one laser image (stripe centres).
//
//  (a) Stripe points get world coordinates by interpolating the board's known dot positions at
//      that step: a LOCAL homography image -> board fitted to the 4 x 4 dots around the point
//      (the cell is found with the step's global homography). A single global homography per
//      step is off by the lens distortion (tens of um at the default test geometry); the local
//      one absorbs it to second order (tests/calib/auto_calib_test.cpp measures both).
//  (b) Initial intrinsics and pose: all board planes are parallel, so Zhang's homography
//      constraints degenerate (every view gives the same two). The dots of all steps together
//      are a non-coplanar 3-D point set, so a 3-D DLT of the projection matrix P = K [R | t]
//      (homography.hpp: projection_dlt) gives K and the one world -> camera pose directly,
//      whatever the camera tilt (a one-homography solution with the principal point at the
//      image centre fails for a fronto-parallel camera). Distortion then by least squares
//      (linear in k1..p2 with K and the pose fixed), and an LM pass over the dots alone.
//  (c) One joint maximum-likelihood refinement (eq. 3-5) of fx, fy, cx, cy, k1, k2, k3, p1, p2,
//      the pose (rotation vector, t) and the laser plane (q, the plane q . X_cam = 1) by LM
//      (eq. 6). Residuals: the reprojection error of every dot (2, px); for every stripe point
//      its distance from the laser plane (1, mm) and, optionally (stripe_reprojection), the
//      reprojection error of its interpolated world point (2, px: control points of eq. 3).
//      This keeps undistortion out of the inner loop and every residual in one unit per block.
//      W of eq. 6 is block diagonal from the residual covariance: a first joint pass with
//      weights from the initial residuals, then the 2x2 covariances of dot and stripe
//      reprojection residuals and the plane-distance variance give W for the final pass.
//
// Minimum input: 3 steps at distinct Z (2 would determine the DLT and the plane; the third is
// the only check of the plane), >= min_dots_per_step dots per step spanning the board plane,
// and stripe points on >= 2 steps.
// Caveat: an interpolated stripe point shares the noise of the dots around it, so residuals are
// correlated and the reported standard deviations of the laser plane are optimistic.
#ifndef RIDGELINE_CALIB_AUTO_CALIB_HPP
#define RIDGELINE_CALIB_AUTO_CALIB_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/calib_report.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/distortion_model.hpp"
#include "ridgeline/calib/homography.hpp"
#include "ridgeline/calib/laser_plane.hpp"
#include "ridgeline/calib/lm.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/reprojection.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/self_check.hpp"
#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/sym_solve.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// One platform position: its Z, the dots detected in the board image, the stripe centres
/// found in the laser image. All arrays belong to the caller.
struct platform_step {
  double z_mm = 0.0;
  const board_dot* dots = nullptr;
  std::size_t dot_count = 0;
  const image_point* stripe = nullptr;
  std::size_t stripe_count = 0;
};

/// A stripe centre with its interpolated world point (the solver's workspace, caller storage).
struct stripe_sample {
  double u_px = 0.0, v_px = 0.0;
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
  std::int32_t step = 0;
};

/// Parameter order of the joint refinement (report.value / report.sigma).
namespace auto_param {
enum : int { fx, fy, cx, cy, k1, k2, k3, p1, p2, rx, ry, rz, tx, ty, tz, qx, qy, qz, count };
}

inline constexpr std::size_t max_platform_steps = 64;

struct auto_calib_options {
  std::size_t min_dots_per_step = 8;
  /// Dots per side of the local interpolation window (4: the 4 x 4 dots around the point);
  /// 0 uses the step's global homography (for comparison only: distortion biases it).
  int interpolation_window = 4;
  /// A window with fewer detected dots drops the stripe point.
  int min_window_dots = 6;
  /// Also use the interpolated stripe points as reprojection control points (eq. 3). Off by
  /// default: they are derived from the same dots, so their residuals are not independent and
  /// the reported sigmas of the camera parameters then come out 2-4x too small (measured in
  /// tests/calib/auto_calib_test.cpp); the accuracy is the same either way.
  bool stripe_reprojection = false;
  /// After the first joint pass, interpolate the stripe points again through the model
  /// (undistorted, one homography per step; see auto_calibrate). false keeps the local
  /// distorted-image windows, corrected for the dots' perspective shift only (the method before
  /// issue 11; for comparison).
  bool model_interpolation = true;
  /// The distortion terms estimated (distortion_model.hpp); automatic by default.
  distortion_model distortion = distortion_model::automatic;
  double min_significance = 3.0;  ///< automatic: keep a term while |value| / sigma >= this
  lm_options lm{};
  calib_progress_fn progress = nullptr;  ///< called after every pass (may be null)
  void* progress_context = nullptr;
};

struct auto_calib_report {
  calib_issue issue = calib_issue::none;
  lm_stop stop = lm_stop::bad_start;  ///< of the last pass run (the failing one on failure)
  calib_pass failed_pass = calib_pass::camera;  ///< refinement_failed: the pass that failed
  int iterations = 0;              ///< damped solves, all LM passes
  double final_cost = 0.0;         ///< weighted cost of the final pass
  double s2 = 0.0;                 ///< its variance factor, cost / (m - n)
  double reprojection_rms_px = 0.0;   ///< dots, Euclidean
  double reprojection_max_px = 0.0;
  std::int16_t worst_step = -1;       ///< the worst dot: its step and board index
  std::int16_t worst_row = -1;
  std::int16_t worst_col = -1;
  double stripe_reprojection_rms_px = 0.0;
  double stripe_world_rms_um = 0.0;   ///< |map(u, v) - interpolated world point|
  double stripe_world_max_um = 0.0;
  double plane_rms_um = 0.0;          ///< interpolated points from the laser plane
  std::size_t dots_used = 0;
  std::size_t stripe_points_used = 0;
  std::size_t stripe_points_dropped = 0;
  double sigma_dot_px = 0.0;          ///< residual standard deviations behind W (per coordinate)
  double sigma_stripe_px = 0.0;
  double sigma_plane_mm = 0.0;
  double max_radius_normalized = 0.0;  ///< the largest |x| of a dot, normalised coordinates
  /// Parameters of the final pass; sigma 0 for fixed ones, NaN for ill-determined ones.
  Eigen::Matrix<double, auto_param::count, 1> value = Eigen::Matrix<double, auto_param::count, 1>::Zero();
  Eigen::Matrix<double, auto_param::count, 1> sigma = Eigen::Matrix<double, auto_param::count, 1>::Zero();
  std::uint64_t fixed_mask = 0;           ///< of the final pass
  std::uint64_t ill_determined_mask = 0;  ///< of the final pass
  int correlated_i = -1, correlated_j = -1;  ///< the most correlated pair of the final pass
  double correlation = 0.0;
  distortion_selection distortion{};  ///< the model and, for automatic, what was fixed and why
  std::uint32_t warnings = 0;         ///< calib_warning bits
  mapping_uncertainty predicted{};    ///< the self-check (self_check.hpp) over the stripe points
  calib_pass_report passes[max_calib_passes] = {};
  std::size_t pass_count = 0;
  calib_view_stats steps[max_platform_steps] = {};  ///< per step, after the final pass
  std::size_t step_count = 0;
};

/// The names of auto_param, for reports.
constexpr const char* auto_param_name(int j) noexcept {
  constexpr const char* names[auto_param::count] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2",
                                                     "k3",    "p1",    "p2",    "rx",    "ry", "rz",
                                                     "tx_mm", "ty_mm", "tz_mm", "qx",    "qy", "qz"};
  return j >= 0 && j < auto_param::count ? names[j] : "?";
}

/// The world point on the board plane of a step (Z not set) for an image point, by a local
/// homography from the `window` x `window` dots around it (window 0: all dots, one global
/// homography). `global` is the step's image -> board homography, used to find the cell.
/// not_found when the point lies outside the board or the window has fewer than `min_dots`
/// dots; the homography's failures otherwise.
/// `shift(dot, du_px, dv_px)` gives the offset of a dot's detected centroid from the image of
/// its centre (the perspective shift of circular dots), subtracted before fitting; the overload
/// without it takes the centroids as they are.
/// The last local homography interpolate_board_point fitted, reused while the next point falls
/// in the same window (stripe points come in order along the line, so most share a window: this
/// removes most of the 16-point fits). Reset it (a new object) for another step or dot set.
struct board_window_cache {
  int c0 = -1, r0 = -1;
  status fit = status::not_found;
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
};

template <typename Shift>
inline status interpolate_board_point(const dot_grid_board& board, const board_dot* dots, std::size_t n,
                                      const Eigen::Matrix3d& global, double u_px, double v_px, int window,
                                      int min_dots, double& x_mm, double& y_mm, Shift&& shift,
                                      board_window_cache* cache = nullptr) noexcept {
  double gx = 0.0, gy = 0.0;
  if (!apply_homography(global, u_px, v_px, gx, gy)) return status::not_found;
  const double gc = gx / board.pitch_mm, gr = gy / board.pitch_mm;
  if (gc < -0.5 || gr < -0.5 || gc > board.cols - 0.5 || gr > board.rows - 0.5) return status::not_found;
  if (window <= 0) { x_mm = gx; y_mm = gy; return status::ok; }
  if (window > 8) window = 8;
  const int wc = window < board.cols ? window : board.cols;
  const int wr = window < board.rows ? window : board.rows;
  int c0 = static_cast<int>(std::floor(gc)) - (wc / 2 - 1);
  int r0 = static_cast<int>(std::floor(gr)) - (wr / 2 - 1);
  c0 = c0 < 0 ? 0 : (c0 > board.cols - wc ? board.cols - wc : c0);
  r0 = r0 < 0 ? 0 : (r0 > board.rows - wr ? board.rows - wr : r0);
  if (cache != nullptr && cache->c0 == c0 && cache->r0 == r0) {
    if (cache->fit != status::ok) return cache->fit;
    if (!apply_homography(cache->H, u_px, v_px, x_mm, y_mm)) return status::numeric_failure;
    return status::ok;
  }
  if (cache != nullptr) { cache->c0 = c0; cache->r0 = r0; cache->fit = status::not_found; }
  point_pair local[64];
  std::size_t k = 0;
  for (std::size_t i = 0; i < n && k < 64; ++i) {
    if (dots[i].col >= c0 && dots[i].col < c0 + wc && dots[i].row >= r0 && dots[i].row < r0 + wr)
    {
      double du = 0.0, dv = 0.0;
      shift(dots[i], du, dv);
      local[k++] = point_pair{dots[i].u_px - du, dots[i].v_px - dv, dots[i].col * board.pitch_mm, dots[i].row * board.pitch_mm};
    }
  }
  if (static_cast<int>(k) < min_dots) return status::not_found;
  const result<Eigen::Matrix3d> H = fit_homography(local, k);
  if (!H) {
    if (cache != nullptr) cache->fit = H.error();
    return H.error();
  }
  if (cache != nullptr) { cache->fit = status::ok; cache->H = *H; }
  if (!apply_homography(*H, u_px, v_px, x_mm, y_mm)) return status::numeric_failure;
  return status::ok;
}

inline status interpolate_board_point(const dot_grid_board& board, const board_dot* dots, std::size_t n,
                                      const Eigen::Matrix3d& global, double u_px, double v_px, int window,
                                      int min_dots, double& x_mm, double& y_mm) noexcept {
  return interpolate_board_point(board, dots, n, global, u_px, v_px, window, min_dots, x_mm, y_mm,
                                 [](const board_dot&, double&, double&) noexcept {});
}

namespace detail {

/// The least-squares problem of the joint refinement, for lm_minimize<18, 2>. Derivatives are
/// analytic (reprojection.hpp); the rotation and its derivatives are computed once per
/// parameter vector and cached.
class auto_calib_problem {
 public:
  static constexpr int N = auto_param::count;
  using vec = Eigen::Matrix<double, N, 1>;

  const dot_grid_board* board = nullptr;
  const platform_step* steps = nullptr;
  const std::size_t* dot_offset = nullptr;  // step_count + 1 prefix sums
  std::size_t step_count = 0;
  const stripe_sample* stripe = nullptr;
  std::size_t stripe_count = 0;
  bool with_stripes = false;
  Eigen::Matrix2d w_dot = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d w_stripe = Eigen::Matrix2d::Identity();
  double w_plane = 1.0;
  double scale[N] = {};

  /// Observations: the dots [0, nd), the stripe points' reprojection [nd, nd + nr) (nr = ns
  /// with stripe_reprojection, else 0: a zero weight would only cost time), their distances
  /// from the laser plane [nd + nr, nd + nr + ns) (with_stripes).
  bool stripe_reprojection = false;
  std::size_t dot_count() const noexcept { return dot_offset[step_count]; }
  std::size_t reprojected_stripes() const noexcept { return stripe_reprojection ? stripe_count : 0; }
  std::size_t observation_count() const noexcept {
    return dot_count() + (with_stripes ? reprojected_stripes() + stripe_count : 0);
  }
  int residual_dim(std::size_t i) const noexcept { return i < dot_count() + reprojected_stripes() ? 2 : 1; }
  int active_parameters(std::size_t i, int* idx) const noexcept {
    if (i < dot_count() + reprojected_stripes()) {
      for (int j = 0; j < 15; ++j) idx[j] = j;
      return 15;
    }
    for (int j = 0; j < 9; ++j) idx[j] = 9 + j;
    return 9;
  }
  Eigen::Matrix2d weight(std::size_t i) const noexcept {
    if (i < dot_count()) return w_dot;
    if (i < dot_count() + reprojected_stripes()) return w_stripe;
    Eigen::Matrix2d w = Eigen::Matrix2d::Zero();
    w(0, 0) = w_plane;
    return w;
  }
  double parameter_scale(int j) const noexcept { return scale[j]; }

  static camera_intrinsics camera_of(const vec& t) noexcept {
    return camera_intrinsics{t(0), t(1), t(2), t(3), t(4), t(5), t(6), t(7), t(8)};
  }
  /// The step of dot observation i < dot_count().
  std::size_t step_of_dot(std::size_t i) const noexcept {
    std::size_t s = 0;
    while (i >= dot_offset[s + 1]) ++s;
    return s;
  }
  /// The world point and image point of observation i < dot_count() + stripe_count.
  void point_of(std::size_t i, Eigen::Vector3d& X, Eigen::Vector2d& uv) const noexcept {
    if (i < dot_count()) {
      const std::size_t s = step_of_dot(i);
      const board_dot& d = steps[s].dots[i - dot_offset[s]];
      X = Eigen::Vector3d(d.col * board->pitch_mm, d.row * board->pitch_mm, steps[s].z_mm);
      uv = Eigen::Vector2d(d.u_px, d.v_px);
      return;
    }
    const stripe_sample& q = stripe[i - dot_count()];
    X = Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm);
    uv = Eigen::Vector2d(q.u_px, q.v_px);
  }
  /// Residual and Jacobian (columns in the order of active_parameters).
  bool jacobian(std::size_t i, const vec& t, Eigen::Vector2d& e, Eigen::Matrix<double, 2, N>& J) const noexcept {
    const pose_with_derivatives& p = pose_of(t);
    if (i < dot_count() + reprojected_stripes()) {
      Eigen::Vector3d X;
      Eigen::Vector2d uv;
      point_of(i, X, uv);
      // A dot: where its centroid appears (the ellipse centre of the circle on the plane Z = z
      // of its step; board->dot_diameter_mm 0: the projected centre). A stripe point: its image.
      const double radius = i < dot_count() ? 0.5 * board->dot_diameter_mm : 0.0;
      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, reprojection_column::count> Jr;
      if (!dot_image(camera_of(t), p, X.x(), X.y(), X.z(), radius, px, Jr)) return false;
      e = px - uv;
      J.template leftCols<15>() = Jr;
      return true;
    }
    const stripe_sample& q = stripe[i - dot_count() - reprojected_stripes()];
    const Eigen::Vector3d X(q.x_mm, q.y_mm, q.z_mm);
    const Eigen::Vector3d c = p.R * X + p.t_mm;
    const Eigen::Vector3d qv(t(15), t(16), t(17));
    const double nq = qv.norm();
    if (!(nq > 0.0)) return false;
    const double dist = (qv.dot(c) - 1.0) / nq;  // signed distance (mm) from the plane q . X = 1
    e(0) = dist;
    e(1) = 0.0;
    J.setZero();
    for (int k = 0; k < 3; ++k) J(0, k) = qv.dot(p.dR[k] * X) / nq;   // rotation
    for (int k = 0; k < 3; ++k) J(0, 3 + k) = qv(k) / nq;             // translation
    for (int k = 0; k < 3; ++k) J(0, 6 + k) = c(k) / nq - dist * qv(k) / (nq * nq);  // q
    return true;
  }
  /// The residual alone (the cost evaluations: no derivatives).
  bool residual(std::size_t i, const vec& t, Eigen::Vector2d& e) const noexcept {
    const pose_with_derivatives& p = pose_of(t);
    if (i < dot_count() + reprojected_stripes()) {
      Eigen::Vector3d X;
      Eigen::Vector2d uv;
      point_of(i, X, uv);
      const double radius = i < dot_count() ? 0.5 * board->dot_diameter_mm : 0.0;
      Eigen::Vector2d xn;
      if (!circle_centre_normalized(p.R, p.R.col(2) * X.z() + p.t_mm, X.x(), X.y(), radius, xn)) return false;
      e = normalized_to_pixel(camera_of(t), xn) - uv;
      return true;
    }
    const stripe_sample& q = stripe[i - dot_count() - reprojected_stripes()];
    const Eigen::Vector3d c = p.R * Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) + p.t_mm;
    const Eigen::Vector3d qv(t(15), t(16), t(17));
    const double nq = qv.norm();
    if (!(nq > 0.0)) return false;
    e(0) = (qv.dot(c) - 1.0) / nq;
    e(1) = 0.0;
    return true;
  }
  /// By stripe point k (whatever the observation layout): its reprojection residual (px) and
  /// its signed distance from the laser plane (mm, in e(0)).
  bool stripe_image_residual(std::size_t k, const vec& t, Eigen::Vector2d& e) const noexcept {
    const stripe_sample& q = stripe[k];
    Eigen::Vector2d px;
    Eigen::Matrix<double, 2, reprojection_column::count> Jr;
    if (!dot_image(camera_of(t), pose_of(t), q.x_mm, q.y_mm, q.z_mm, 0.0, px, Jr)) return false;
    e = px - Eigen::Vector2d(q.u_px, q.v_px);
    return true;
  }
  bool plane_residual(std::size_t k, const vec& t, Eigen::Vector2d& e) const noexcept {
    return residual(dot_count() + reprojected_stripes() + k, t, e);
  }

 private:
  const pose_with_derivatives& pose_of(const vec& t) const noexcept {
    if (!cache_valid_ || t(9) != cache_r_[0] || t(10) != cache_r_[1] || t(11) != cache_r_[2] ||
        t(12) != cache_t_[0] || t(13) != cache_t_[1] || t(14) != cache_t_[2]) {
      cache_.set(Eigen::Vector3d(t(9), t(10), t(11)), Eigen::Vector3d(t(12), t(13), t(14)));
      for (int k = 0; k < 3; ++k) { cache_r_[k] = t(9 + k); cache_t_[k] = t(12 + k); }
      cache_valid_ = true;
    }
    return cache_;
  }
  mutable pose_with_derivatives cache_{};
  mutable double cache_r_[3] = {};
  mutable double cache_t_[3] = {};
  mutable bool cache_valid_ = false;
};

inline Eigen::Matrix2d inverse_covariance_2d(const Eigen::Matrix2d& cov_in, double floor_var) noexcept {
  symmetric_eigen<2> es(cov_in);
  Eigen::Vector2d ev = es.eigenvalues();
  for (int i = 0; i < 2; ++i) ev(i) = 1.0 / std::fmax(ev(i), floor_var);
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

/// Residual covariances of the three blocks at theta (means about zero).
inline void residual_covariances(const auto_calib_problem& p, const auto_calib_problem::vec& t, Eigen::Matrix2d& cov_dot,
                                 Eigen::Matrix2d& cov_stripe, double& var_plane) noexcept {
  cov_dot.setZero();
  cov_stripe.setZero();
  var_plane = 0.0;
  Eigen::Vector2d e;
  const std::size_t nd = p.dot_count(), ns = p.stripe_count;
  for (std::size_t i = 0; i < nd; ++i)
    if (p.residual(i, t, e)) cov_dot.noalias() += e * e.transpose();
  for (std::size_t k = 0; k < ns; ++k) {
    if (p.stripe_image_residual(k, t, e)) cov_stripe.noalias() += e * e.transpose();
    e.setZero();
    if (p.plane_residual(k, t, e)) var_plane += e(0) * e(0);
  }
  if (nd) cov_dot /= static_cast<double>(nd);
  if (ns) { cov_stripe /= static_cast<double>(ns); var_plane /= static_cast<double>(ns); }
}

}  // namespace detail

/// Runs the lifting-platform calibration. `workspace` (caller storage, >= the total number of
/// stripe points) receives the stripe points with their interpolated world points.
/// Returns ok and fills `out` (camera, world_to_camera, laser plane in the camera frame, image
/// size) and `report` (every pass, every step, the distortion terms kept and why, warnings:
/// a returned calibration whose parameters the data do not all determine carries
/// calib_warning::ill_determined). On failure `out` is unchanged and report.issue says why:
/// invalid_argument (degenerate input), too_large (capacity), numeric_failure (the
/// initialisation failed, or a pass did not converge: report.failed_pass and report.stop).
/// A pass that converges is never turned into a failure by its covariance.
inline status auto_calibrate(const dot_grid_board& board, const platform_step* steps, std::size_t step_count,
                             std::int32_t width_px, std::int32_t height_px, stripe_sample* workspace,
                             std::size_t workspace_capacity, sensor_calibration& out, auto_calib_report& report,
                             const auto_calib_options& opt = auto_calib_options{}) noexcept {
  using vec = detail::auto_calib_problem::vec;
  constexpr int N = auto_param::count;
  report = auto_calib_report{};
  const auto fail = [&](calib_issue i, status s) { report.issue = i; return s; };
  if (board.rows < 2 || board.cols < 2 || !(board.pitch_mm > 0.0)) return fail(calib_issue::bad_board, status::invalid_argument);
  if (width_px <= 0 || height_px <= 0) return fail(calib_issue::bad_image_size, status::invalid_argument);
  if (steps == nullptr || step_count < 3) return fail(calib_issue::too_few_steps, status::invalid_argument);
  if (step_count > max_platform_steps) return fail(calib_issue::too_many_steps, status::too_large);
  std::size_t dot_offset[max_platform_steps + 1] = {};
  std::size_t stripe_total = 0;
  for (std::size_t s = 0; s < step_count; ++s) {
    for (std::size_t r = 0; r < s; ++r)
      if (std::fabs(steps[s].z_mm - steps[r].z_mm) < 1e-6) return fail(calib_issue::equal_z, status::invalid_argument);
    const platform_step& st = steps[s];
    if (st.dots == nullptr || st.dot_count < opt.min_dots_per_step || st.dot_count < 4)
      return fail(calib_issue::too_few_dots, status::invalid_argument);
    for (std::size_t i = 0; i < st.dot_count; ++i)
      if (st.dots[i].row < 0 || st.dots[i].row >= board.rows || st.dots[i].col < 0 || st.dots[i].col >= board.cols)
        return fail(calib_issue::dot_out_of_board, status::invalid_argument);
    if (!pairs_span_plane_fn(st.dot_count, [&](std::size_t i) {
          return point_pair{static_cast<double>(st.dots[i].col), static_cast<double>(st.dots[i].row), 0.0, 0.0};
        }))
      return fail(calib_issue::collinear_dots, status::invalid_argument);
    dot_offset[s + 1] = dot_offset[s] + st.dot_count;
    stripe_total += st.stripe == nullptr ? 0 : st.stripe_count;
  }
  if (stripe_total > workspace_capacity || (stripe_total > 0 && workspace == nullptr))
    return fail(calib_issue::workspace_too_small, status::too_large);
  report.step_count = step_count;

  // (a) Interpolated world points of the stripe centres.
  std::size_t ns = 0;
  for (std::size_t s = 0; s < step_count; ++s) {
    const platform_step& st = steps[s];
    report.steps[s].dots = static_cast<std::uint32_t>(st.dot_count);
    if (st.stripe == nullptr || st.stripe_count == 0) continue;
    const result<Eigen::Matrix3d> global = fit_homography_fn(st.dot_count, [&](std::size_t i) {
      return point_pair{st.dots[i].u_px, st.dots[i].v_px, st.dots[i].col * board.pitch_mm, st.dots[i].row * board.pitch_mm};
    });
    if (!global) return fail(calib_issue::init_failed, status::numeric_failure);
    board_window_cache cache;
    for (std::size_t i = 0; i < st.stripe_count; ++i) {
      stripe_sample q;
      q.u_px = st.stripe[i].u_px;
      q.v_px = st.stripe[i].v_px;
      q.z_mm = st.z_mm;
      q.step = static_cast<std::int32_t>(s);
      if (interpolate_board_point(board, st.dots, st.dot_count, *global, q.u_px, q.v_px, opt.interpolation_window,
                                  opt.min_window_dots, q.x_mm, q.y_mm, [](const board_dot&, double&, double&) noexcept {},
                                  &cache) != status::ok) {
        ++report.stripe_points_dropped;
        ++report.steps[s].stripe_dropped;
        continue;
      }
      ++report.steps[s].stripe_used;
      workspace[ns++] = q;
    }
  }
  if (ns < 3) return fail(calib_issue::too_few_stripe_points, status::invalid_argument);
  report.stripe_points_used = ns;
  report.dots_used = dot_offset[step_count];

  // (b) 3-D DLT over the dots of all steps, then distortion by linear least squares.
  detail::auto_calib_problem prob;
  prob.board = &board;
  prob.steps = steps;
  prob.dot_offset = dot_offset;
  prob.step_count = step_count;
  prob.stripe = workspace;
  prob.stripe_count = ns;
  prob.stripe_reprojection = opt.stripe_reprojection;
  const std::size_t nd = dot_offset[step_count];
  camera_intrinsics cam{};
  pose wc{};
  const status dlt = projection_dlt_fn(nd, [&](std::size_t i) {
    Eigen::Vector3d X;
    Eigen::Vector2d uv;
    prob.point_of(i, X, uv);
    return point_correspondence{X.x(), X.y(), X.z(), uv.x(), uv.y()};
  }, cam, wc);
  if (dlt != status::ok) return fail(calib_issue::init_failed, status::numeric_failure);
  // The distortion terms' scales follow what the data reach: k_i by r_max^(2i), p_i by r_max.
  double rmax = 0.0;
  for (std::size_t i = 0; i < nd; ++i) {
    Eigen::Vector3d X;
    Eigen::Vector2d uv;
    prob.point_of(i, X, uv);
    const Eigen::Vector3d c = wc.R * X + wc.t_mm;
    if (c.z() > 0.0) rmax = std::fmax(rmax, std::sqrt(c.x() * c.x() + c.y() * c.y()) / c.z());
  }
  rmax = std::fmax(rmax, 1e-3);
  report.max_radius_normalized = rmax;
  const double r2m = rmax * rmax;
  const double term_scale[distortion_term::count] = {1.0 / r2m, 1.0 / (r2m * r2m), 1.0 / (r2m * r2m * r2m), 1.0 / rmax,
                                                     1.0 / rmax};
  std::uint8_t terms = distortion_terms(opt.distortion);
  report.distortion.model = opt.distortion;
  report.distortion.min_significance = opt.min_significance;
  for (int k = 0; k < distortion_term::count; ++k)
    report.distortion.state[k] = ((terms >> k) & 1u) ? distortion_term_state::estimated : distortion_term_state::not_in_model;
  {
    // Linear in the free terms with K and the pose fixed; columns scaled to unit size at r_max.
    Eigen::Matrix<double, 5, 5> ata = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> atb = Eigen::Matrix<double, 5, 1>::Zero();
    for (std::size_t i = 0; i < nd; ++i) {
      Eigen::Vector3d X;
      Eigen::Vector2d uv;
      prob.point_of(i, X, uv);
      const Eigen::Vector3d c = wc.R * X + wc.t_mm;
      const double x = c.x() / c.z(), y = c.y() / c.z(), r2 = x * x + y * y;
      Eigen::Matrix<double, 5, 1> a, b;
      a << x * r2, x * r2 * r2, x * r2 * r2 * r2, 2.0 * x * y, r2 + 2.0 * x * x;
      b << y * r2, y * r2 * r2, y * r2 * r2 * r2, r2 + 2.0 * y * y, 2.0 * x * y;
      for (int k = 0; k < 5; ++k) {
        const double f = ((terms >> k) & 1u) ? 1.0 / term_scale[k] : 0.0;
        a(k) *= f;
        b(k) *= f;
      }
      const double dx = (uv.x() - cam.cx_px) / cam.fx_px - x, dy = (uv.y() - cam.cy_px) / cam.fy_px - y;
      ata.noalias() += a * a.transpose() + b * b.transpose();
      atb += a * dx + b * dy;
    }
    for (int k = 0; k < 5; ++k)
      if (((terms >> k) & 1u) == 0) { ata.row(k).setZero(); ata.col(k).setZero(); ata(k, k) = 1.0; atb(k) = 0.0; }
    const symmetric_solver<5> ldlt(ata);
    const Eigen::Matrix<double, 5, 1> k = ldlt.solve(atb);
    if (ldlt.info() == Eigen::Success && k.allFinite()) {
      cam.k1 = k(0) / term_scale[0]; cam.k2 = k(1) / term_scale[1]; cam.k3 = k(2) / term_scale[2];
      cam.p1 = k(3) / term_scale[3]; cam.p2 = k(4) / term_scale[4];
    }
  }
  vec theta;
  const Eigen::Vector3d rv = vector_from_rotation(wc.R);
  theta << cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.k1, cam.k2, cam.k3, cam.p1, cam.p2, rv.x(), rv.y(), rv.z(),
      wc.t_mm.x(), wc.t_mm.y(), wc.t_mm.z(), 0.0, 0.0, 0.0;
  const double f0 = 0.5 * (cam.fx_px + cam.fy_px);
  const double t0 = wc.t_mm.norm() > 1.0 ? wc.t_mm.norm() : 1.0;
  const double sc[auto_param::count] = {f0, f0, f0, f0, term_scale[0], term_scale[1], term_scale[2], term_scale[3],
                                        term_scale[4], 1.0, 1.0, 1.0, t0, t0, t0, 1.0, 1.0, 1.0};
  for (int j = 0; j < auto_param::count; ++j) prob.scale[j] = sc[j];
  const auto distortion_mask = [](std::uint8_t free_terms) noexcept {
    std::uint64_t m = 0;
    for (int k = 0; k < distortion_term::count; ++k)
      if (((free_terms >> k) & 1u) == 0) m |= std::uint64_t{1} << (auto_param::k1 + k);
    return m;
  };
  const auto dot_rms = [&](const vec& t) noexcept {
    double sum = 0.0;
    Eigen::Vector2d e;
    for (std::size_t i = 0; i < nd; ++i)
      if (prob.residual(i, t, e)) sum += e.squaredNorm();
    return std::sqrt(sum / static_cast<double>(nd));
  };
  const auto record = [&](calib_pass pass, const lm_report<N>& lm) noexcept {
    calib_pass_report r = detail::pass_report_of(pass, lm);
    r.reprojection_rms_px = dot_rms(theta);
    r.distortion_fixed = static_cast<std::uint8_t>(~terms & 0x1fu);
    report.iterations += lm.iterations;
    report.stop = lm.reason;
    if (report.pass_count < max_calib_passes) report.passes[report.pass_count++] = r;
    if (opt.progress) opt.progress(opt.progress_context, r);
  };
  lm_options lo = opt.lm;
  lm_report<N> lm;

  // Camera alone from the dots (the plane parameters are then unobserved and held fixed), with
  // the automatic choice of distortion terms: fix the least significant one and refit, while
  // one is below min_significance.
  prob.with_stripes = false;
  for (;;) {
    lo.fixed_mask = opt.lm.fixed_mask | distortion_mask(terms);
    const status st = lm_minimize<N, 2>(prob, theta, lm, lo);
    record(calib_pass::camera, lm);
    if (st != status::ok) { report.failed_pass = calib_pass::camera; return fail(calib_issue::refinement_failed, status::numeric_failure); }
    double val[distortion_term::count], sig[distortion_term::count];
    for (int k = 0; k < distortion_term::count; ++k) { val[k] = theta(auto_param::k1 + k); sig[k] = lm.sigma(auto_param::k1 + k); }
    const int k = select_distortion_step(report.distortion, terms, val, sig);
    if (k < 0) break;
    theta(auto_param::k1 + k) = 0.0;
  }
  lo.fixed_mask = opt.lm.fixed_mask | distortion_mask(terms);

  // The laser plane from the interpolated points in the camera frame.
  {
    const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
    const Eigen::Vector3d tr(theta(12), theta(13), theta(14));
    plane_accumulator acc;
    for (std::size_t i = 0; i < ns; ++i)
      acc.add(R * Eigen::Vector3d(workspace[i].x_mm, workspace[i].y_mm, workspace[i].z_mm) + tr);
    const result<plane> pl = acc.fit();
    if (!pl) return fail(calib_issue::stripe_collinear, status::invalid_argument);
    if (!(pl->d_mm > 1e-9)) return fail(calib_issue::init_failed, status::numeric_failure);
    const Eigen::Vector3d q = pl->n / pl->d_mm;
    theta(15) = q.x(); theta(16) = q.y(); theta(17) = q.z();
    const double qs = q.norm();
    prob.scale[15] = prob.scale[16] = prob.scale[17] = qs;
  }

  // (c) Joint refinement, eq. 6, twice: W from the residual covariance of the previous state.
  prob.with_stripes = true;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix2d cd, cs;
    double vp = 0.0;
    detail::residual_covariances(prob, theta, cd, cs, vp);
    prob.w_dot = detail::inverse_covariance_2d(cd, 1e-12);
    prob.w_stripe = opt.stripe_reprojection ? detail::inverse_covariance_2d(cs, 1e-12) : Eigen::Matrix2d::Zero();
    prob.w_plane = 1.0 / std::fmax(vp, 1e-12);
    report.sigma_dot_px = std::sqrt(0.5 * cd.trace());
    report.sigma_stripe_px = std::sqrt(0.5 * cs.trace());
    report.sigma_plane_mm = std::sqrt(vp);
    const status st = lm_minimize<N, 2>(prob, theta, lm, lo);
    const calib_pass which = pass == 0 ? calib_pass::joint_initial : calib_pass::joint;
    record(which, lm);
    if (st != status::ok) { report.failed_pass = which; return fail(calib_issue::refinement_failed, status::numeric_failure); }
    // Circular dots: the detected centroids are not the images of the dot centres (perspective,
    // camera_model.hpp: circle_centre_normalized), and the stripe points were interpolated from
    // the centroids. After the first pass the model knows the shift of every dot: the stripe
    // points are interpolated again from the shift-corrected centroids, and the second pass
    // refines on them. (Measured on rendered images, bench_calibration: without this the world
    // error of the automatic method doubles once the dot model is the ellipse centre.)
    if (pass == 0 && opt.model_interpolation) {
      // The stripe points again, now through the model: undistorted with the first pass's
      // camera, each step's dots corrected from their ellipse centre to their centre's image
      // (both in normalised coordinates), one homography per step (exact for a plane under a
      // pinhole) maps them to the board. The local distorted-image homography of (a) is only a
      // start: with a strong lens on a coarse board (k1 ~ 0.27, 5 x 6 dots) its window's
      // curvature biases the points by several um (tests/calib/calib_sweep_test.cpp).
      const camera_intrinsics cam1 = detail::auto_calib_problem::camera_of(theta);
      const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
      const Eigen::Vector3d tr(theta(12), theta(13), theta(14));
      for (std::size_t s = 0; s < step_count; ++s) {
        const platform_step& stp = steps[s];
        if (stp.stripe == nullptr || stp.stripe_count == 0) continue;
        const Eigen::Vector3d tz = R.col(2) * stp.z_mm + tr;
        bool ok = true;
        const result<Eigen::Matrix3d> H = fit_homography_fn(stp.dot_count, [&](std::size_t k) {
          const board_dot& d = stp.dots[k];
          const double x = d.col * board.pitch_mm, y = d.row * board.pitch_mm;
          const result<Eigen::Vector2d> xn = undistort_px(cam1, d.u_px, d.v_px);
          Eigen::Vector2d e = Eigen::Vector2d::Zero();
          const Eigen::Vector3d c = R * Eigen::Vector3d(x, y, 0.0) + tz;
          if (!xn || !(c.z() > 1e-9) || !circle_centre_normalized(R, tz, x, y, 0.5 * board.dot_diameter_mm, e)) {
            ok = false;
            return point_pair{0.0, 0.0, x, y};
          }
          const Eigen::Vector2d centre = *xn - (e - Eigen::Vector2d(c.x() / c.z(), c.y() / c.z()));
          return point_pair{centre.x(), centre.y(), x, y};
        });
        if (!H || !ok) continue;  // keep the points of (a)
        for (std::size_t i = 0; i < ns; ++i) {
          stripe_sample& q = workspace[i];
          if (static_cast<std::size_t>(q.step) != s) continue;
          const result<Eigen::Vector2d> xn = undistort_px(cam1, q.u_px, q.v_px);
          double x = 0.0, y = 0.0;
          if (xn && apply_homography(*H, xn->x(), xn->y(), x, y)) {
            q.x_mm = x;
            q.y_mm = y;
          }
        }
      }
    } else if (pass == 0 && board.dot_diameter_mm > 0.0) {
      const camera_intrinsics cam1 = detail::auto_calib_problem::camera_of(theta);
      const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
      const Eigen::Vector3d tr(theta(12), theta(13), theta(14));
      for (std::size_t s = 0; s < step_count; ++s) {
        const platform_step& stp = steps[s];
        if (stp.stripe == nullptr || stp.stripe_count == 0) continue;
        const Eigen::Vector3d tz = R.col(2) * stp.z_mm + tr;
        const auto shift = [&](const board_dot& d, double& du, double& dv) noexcept {
          Eigen::Vector2d e = Eigen::Vector2d::Zero();
          const Eigen::Vector3d c = R * Eigen::Vector3d(d.col * board.pitch_mm, d.row * board.pitch_mm, 0.0) + tz;
          if (!(c.z() > 1e-9) || !circle_centre_normalized(R, tz, d.col * board.pitch_mm, d.row * board.pitch_mm,
                                                            0.5 * board.dot_diameter_mm, e))
            return;
          const Eigen::Vector2d a = normalized_to_pixel(cam1, e);
          const Eigen::Vector2d b = normalized_to_pixel(cam1, Eigen::Vector2d(c.x() / c.z(), c.y() / c.z()));
          du = a.x() - b.x();
          dv = a.y() - b.y();
        };
        const result<Eigen::Matrix3d> global = fit_homography_fn(stp.dot_count, [&](std::size_t k) {
          return point_pair{stp.dots[k].u_px, stp.dots[k].v_px, stp.dots[k].col * board.pitch_mm, stp.dots[k].row * board.pitch_mm};
        });
        if (!global) continue;
        board_window_cache cache;
        for (std::size_t i = 0; i < ns; ++i) {
          stripe_sample& q = workspace[i];
          if (static_cast<std::size_t>(q.step) != s) continue;
          double x = 0.0, y = 0.0;
          if (interpolate_board_point(board, stp.dots, stp.dot_count, *global, q.u_px, q.v_px,
                                      opt.interpolation_window, opt.min_window_dots, x, y, shift, &cache) == status::ok) {
            q.x_mm = x;
            q.y_mm = y;
          }
        }
      }
    }
  }
  report.final_cost = lm.final_cost;
  report.s2 = lm.s2;
  report.value = theta;
  report.sigma = lm.sigma;
  report.fixed_mask = lm.fixed_mask;
  report.ill_determined_mask = lm.ill_determined_mask;
  report.correlated_i = lm.correlated_i;
  report.correlated_j = lm.correlated_j;
  report.correlation = lm.correlation;

  sensor_calibration cal;
  cal.camera = detail::auto_calib_problem::camera_of(theta);
  cal.world_to_camera.R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
  cal.world_to_camera.t_mm = Eigen::Vector3d(theta(12), theta(13), theta(14));
  const Eigen::Vector3d q(theta(15), theta(16), theta(17));
  cal.laser_in_camera.n = q.normalized();
  cal.laser_in_camera.d_mm = 1.0 / q.norm();
  cal.image_width_px = width_px;
  cal.image_height_px = height_px;

  // Figures of merit, overall and per step.
  double sum = 0.0, mx = 0.0, ssum = 0.0, wsum = 0.0, wmax = 0.0, psum = 0.0;
  double step_sum[max_platform_steps] = {}, step_psum[max_platform_steps] = {};
  std::size_t wn = 0;
  Eigen::Vector2d e;
  for (std::size_t i = 0; i < nd + 2 * ns; ++i) {
    e.setZero();
    const bool ok = i < nd ? prob.residual(i, theta, e)
                           : (i < nd + ns ? prob.stripe_image_residual(i - nd, theta, e)
                                          : prob.plane_residual(i - nd - ns, theta, e));
    if (!ok) continue;
    if (i < nd) {
      const std::size_t s = prob.step_of_dot(i);
      const board_dot& d = steps[s].dots[i - dot_offset[s]];
      const double en = e.norm();
      sum += e.squaredNorm();
      step_sum[s] += e.squaredNorm();
      if (en > report.steps[s].worst_px) {
        report.steps[s].worst_px = en;
        report.steps[s].worst_row = d.row;
        report.steps[s].worst_col = d.col;
      }
      if (en > mx) { mx = en; report.worst_step = static_cast<std::int16_t>(s); report.worst_row = d.row; report.worst_col = d.col; }
    } else if (i < nd + ns) {
      ssum += e.squaredNorm();
    } else {
      psum += e(0) * e(0);
      step_psum[workspace[i - nd - ns].step] += e(0) * e(0);
    }
  }
  for (std::size_t s = 0; s < step_count; ++s) {
    calib_view_stats& v = report.steps[s];
    v.reprojection_rms_px = v.dots ? std::sqrt(step_sum[s] / static_cast<double>(v.dots)) : 0.0;
    v.plane_rms_um = v.stripe_used ? 1000.0 * std::sqrt(step_psum[s] / static_cast<double>(v.stripe_used)) : 0.0;
  }
  for (std::size_t i = 0; i < ns; ++i) {
    const result<Eigen::Vector3d> w = map_to_world(cal, workspace[i].u_px, workspace[i].v_px);
    if (!w) continue;
    const double d = (*w - Eigen::Vector3d(workspace[i].x_mm, workspace[i].y_mm, workspace[i].z_mm)).norm() * 1000.0;
    wsum += d * d;
    wmax = std::fmax(wmax, d);
    ++wn;
  }
  report.reprojection_rms_px = std::sqrt(sum / static_cast<double>(nd));
  report.reprojection_max_px = mx;
  report.stripe_reprojection_rms_px = std::sqrt(ssum / static_cast<double>(ns));
  report.plane_rms_um = 1000.0 * std::sqrt(psum / static_cast<double>(ns));
  report.stripe_world_rms_um = wn ? std::sqrt(wsum / static_cast<double>(wn)) : 0.0;
  report.stripe_world_max_um = wmax;

  // The self-check: the parameters' covariance and the stripe noise, propagated to the stripe
  // points of every step.
  {
    std::uint64_t free_mask = 0;
    for (int j = 0; j < N; ++j)
      if (((lm.fixed_mask >> j) & 1u) == 0) free_mask |= std::uint64_t{1} << j;
    const covariance_summary<N> cv = analyse_normal<N>(lm.normal, free_mask, lm.s2, opt.lm.min_relative_eigenvalue);
    stripe_noise_estimate noise;
    for (std::size_t s = 0; s < step_count; ++s) noise.add(cal.camera, steps[s].stripe, steps[s].stripe_count);
    double c2 = 0.0, n2 = 0.0;
    std::size_t samples = 0;
    for (std::size_t s = 0; s < step_count; ++s) {
      const mapping_uncertainty m = predict_mapping_uncertainty(cal, cv.covariance, steps[s].stripe, steps[s].stripe_count,
                                                                noise.sigma_px(), 64 / step_count + 1);
      c2 += m.calibration_um * m.calibration_um * static_cast<double>(m.samples);
      n2 += m.noise_um * m.noise_um * static_cast<double>(m.samples);
      samples += m.samples;
    }
    mapping_uncertainty& pu = report.predicted;
    pu.samples = samples;
    pu.stripe_sigma_px = noise.sigma_px();
    if (samples) {
      pu.calibration_um = std::sqrt(c2 / static_cast<double>(samples));
      pu.noise_um = std::sqrt(n2 / static_cast<double>(samples));
      pu.ratio = pu.noise_um > 0.0 ? std::sqrt(1.0 + c2 / n2) : HUGE_VAL;
      if (pu.ratio > imprecise_ratio_limit) report.warnings |= calib_warning::imprecise;
    }
  }
  // Warnings: what a person should look at before trusting the result.
  if (report.ill_determined_mask != 0) report.warnings |= calib_warning::ill_determined;
  if (std::fabs(report.correlation) > strong_correlation_limit) report.warnings |= calib_warning::strong_correlation;
  if (mx > 6.0 * report.reprojection_rms_px && mx > 0.05) report.warnings |= calib_warning::outlier_dot;
  if (ns < 3u * static_cast<std::size_t>(lm.free_parameters)) report.warnings |= calib_warning::few_stripe_points;
  out = cal;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_AUTO_CALIB_HPP
