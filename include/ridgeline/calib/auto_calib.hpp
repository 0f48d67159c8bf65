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

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/homography.hpp"
#include "ridgeline/calib/laser_plane.hpp"
#include "ridgeline/calib/lm.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/rotation.hpp"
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

/// Why a calibration was rejected or failed (the report's `issue`).
enum class calib_issue : std::uint8_t {
  none,
  bad_board,            ///< rows or cols < 2 or pitch <= 0 (invalid_argument)
  bad_image_size,       ///< width or height <= 0 (invalid_argument)
  too_few_steps,        ///< fewer steps (or poses) than the method needs (invalid_argument)
  too_many_steps,       ///< more than the fixed capacity (too_large)
  equal_z,              ///< two steps at the same Z (within 1e-6 mm) (invalid_argument)
  too_few_dots,         ///< a step or pose with fewer dots than min_dots (invalid_argument)
  dot_out_of_board,     ///< a dot index outside the board (invalid_argument)
  collinear_dots,       ///< a step's dots do not span the board plane (invalid_argument)
  workspace_too_small,  ///< more stripe points than the workspace holds (too_large)
  too_few_stripe_points,///< fewer than 3 stripe points survived interpolation (invalid_argument)
  stripe_collinear,     ///< the stripe points do not span a plane (invalid_argument)
  parallel_poses,       ///< two-step: the board poses are (near) parallel (invalid_argument)
  bad_world_pose,       ///< two-step: the world pose index is out of range (invalid_argument)
  init_failed,          ///< the linear initialisation failed (numeric_failure)
  refinement_failed,    ///< LM did not converge or met a singular system (numeric_failure)
};

constexpr const char* to_string(calib_issue i) noexcept {
  switch (i) {
    case calib_issue::none: return "ok";
    case calib_issue::bad_board: return "board needs >= 2 rows and columns and a positive pitch";
    case calib_issue::bad_image_size: return "image size must be positive";
    case calib_issue::too_few_steps: return "too few steps or poses";
    case calib_issue::too_many_steps: return "more steps or poses than the capacity";
    case calib_issue::equal_z: return "two steps at the same Z";
    case calib_issue::too_few_dots: return "too few dots at a step or pose";
    case calib_issue::dot_out_of_board: return "a dot index lies outside the board";
    case calib_issue::collinear_dots: return "the dots of a step or pose are collinear";
    case calib_issue::workspace_too_small: return "more stripe points than the workspace holds";
    case calib_issue::too_few_stripe_points: return "too few stripe points could be interpolated";
    case calib_issue::stripe_collinear: return "the stripe points do not span a plane";
    case calib_issue::parallel_poses: return "the board poses are parallel";
    case calib_issue::bad_world_pose: return "world pose index out of range";
    case calib_issue::init_failed: return "linear initialisation failed";
    case calib_issue::refinement_failed: return "refinement did not converge";
  }
  return "unknown";
}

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
  lm_options lm{};
};

struct auto_calib_report {
  calib_issue issue = calib_issue::none;
  lm_stop stop = lm_stop::bad_start;
  int iterations = 0;              ///< damped solves, all LM passes
  double final_cost = 0.0;         ///< weighted cost of the final pass
  double s2 = 0.0;                 ///< its variance factor, cost / (m - n)
  double reprojection_rms_px = 0.0;   ///< dots, Euclidean
  double reprojection_max_px = 0.0;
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
  Eigen::Matrix<double, auto_param::count, 1> value = Eigen::Matrix<double, auto_param::count, 1>::Zero();
  Eigen::Matrix<double, auto_param::count, 1> sigma = Eigen::Matrix<double, auto_param::count, 1>::Zero();
};

/// The world point on the board plane of a step (Z not set) for an image point, by a local
/// homography from the `window` x `window` dots around it (window 0: all dots, one global
/// homography). `global` is the step's image -> board homography, used to find the cell.
/// not_found when the point lies outside the board or the window has fewer than `min_dots`
/// dots; the homography's failures otherwise.
/// `shift(dot, du_px, dv_px)` gives the offset of a dot's detected centroid from the image of
/// its centre (the perspective shift of circular dots), subtracted before fitting; the overload
/// without it takes the centroids as they are.
template <typename Shift>
inline status interpolate_board_point(const dot_grid_board& board, const board_dot* dots, std::size_t n,
                                      const Eigen::Matrix3d& global, double u_px, double v_px, int window,
                                      int min_dots, double& x_mm, double& y_mm, Shift&& shift) noexcept {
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
  if (!H) return H.error();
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

/// The least-squares problem of the joint refinement, for lm_minimize<18, 2>.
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

  std::size_t dot_count() const noexcept { return dot_offset[step_count]; }
  std::size_t observation_count() const noexcept { return dot_count() + (with_stripes ? 2 * stripe_count : 0); }
  int residual_dim(std::size_t i) const noexcept { return i < dot_count() + stripe_count ? 2 : 1; }
  int active_parameters(std::size_t i, int* idx) const noexcept {
    if (i < dot_count() + stripe_count) {
      for (int j = 0; j < 15; ++j) idx[j] = j;
      return 15;
    }
    for (int j = 0; j < 9; ++j) idx[j] = 9 + j;
    return 9;
  }
  Eigen::Matrix2d weight(std::size_t i) const noexcept {
    if (i < dot_count()) return w_dot;
    if (i < dot_count() + stripe_count) return w_stripe;
    Eigen::Matrix2d w = Eigen::Matrix2d::Zero();
    w(0, 0) = w_plane;
    return w;
  }
  double parameter_scale(int j) const noexcept { return scale[j]; }

  static camera_intrinsics camera_of(const vec& t) noexcept {
    return camera_intrinsics{t(0), t(1), t(2), t(3), t(4), t(5), t(6), t(7), t(8)};
  }
  /// The world point and image point of observation i < dot_count() + stripe_count.
  void point_of(std::size_t i, Eigen::Vector3d& X, Eigen::Vector2d& uv) const noexcept {
    if (i < dot_count()) {
      std::size_t s = 0;
      while (i >= dot_offset[s + 1]) ++s;
      const board_dot& d = steps[s].dots[i - dot_offset[s]];
      X = Eigen::Vector3d(d.col * board->pitch_mm, d.row * board->pitch_mm, steps[s].z_mm);
      uv = Eigen::Vector2d(d.u_px, d.v_px);
      return;
    }
    const stripe_sample& q = stripe[i - dot_count()];
    X = Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm);
    uv = Eigen::Vector2d(q.u_px, q.v_px);
  }
  bool residual(std::size_t i, const vec& t, Eigen::Vector2d& e) const noexcept {
    const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(t(9), t(10), t(11)));
    const Eigen::Vector3d tr(t(12), t(13), t(14));
    if (i < dot_count() + stripe_count) {
      Eigen::Vector3d X;
      Eigen::Vector2d uv;
      point_of(i, X, uv);
      if (i < dot_count()) {
        // A dot: where its centroid appears (the ellipse centre of the circle on the plane
        // Z = z of its step; board->dot_diameter_mm 0: the projected centre).
        Eigen::Vector2d xn = Eigen::Vector2d::Zero();
        if (!circle_centre_normalized(R, R.col(2) * X.z() + tr, X.x(), X.y(), 0.5 * board->dot_diameter_mm, xn))
          return false;
        e = normalized_to_pixel(camera_of(t), xn) - uv;
        return true;
      }
      const Eigen::Vector3d c = R * X + tr;
      if (!(c.z() > 1e-9)) return false;
      e = normalized_to_pixel(camera_of(t), Eigen::Vector2d(c.x() / c.z(), c.y() / c.z())) - uv;
      return true;
    }
    const stripe_sample& q = stripe[i - dot_count() - stripe_count];
    const Eigen::Vector3d c = R * Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) + tr;
    const Eigen::Vector3d qv(t(15), t(16), t(17));
    const double nq = qv.norm();
    if (!(nq > 0.0)) return false;
    e(0) = (qv.dot(c) - 1.0) / nq;  // signed distance (mm) from the plane q . X = 1
    e(1) = 0.0;
    return true;
  }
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
  for (std::size_t i = 0; i < nd + 2 * ns; ++i) {
    e.setZero();
    if (!p.residual(i, t, e)) continue;
    if (i < nd) cov_dot.noalias() += e * e.transpose();
    else if (i < nd + ns) cov_stripe.noalias() += e * e.transpose();
    else var_plane += e(0) * e(0);
  }
  if (nd) cov_dot /= static_cast<double>(nd);
  if (ns) { cov_stripe /= static_cast<double>(ns); var_plane /= static_cast<double>(ns); }
}

}  // namespace detail

/// Runs the lifting-platform calibration. `workspace` (caller storage, >= the total number of
/// stripe points) receives the stripe points with their interpolated world points.
/// Returns ok and fills `out` (camera, world_to_camera, laser plane in the camera frame, image
/// size) and `report`; on failure `out` is unchanged and report.issue says why:
/// invalid_argument (degenerate input), too_large (capacity), numeric_failure (the
/// initialisation or LM failed).
inline status auto_calibrate(const dot_grid_board& board, const platform_step* steps, std::size_t step_count,
                             std::int32_t width_px, std::int32_t height_px, stripe_sample* workspace,
                             std::size_t workspace_capacity, sensor_calibration& out, auto_calib_report& report,
                             const auto_calib_options& opt = auto_calib_options{}) noexcept {
  using vec = detail::auto_calib_problem::vec;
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

  // (a) Interpolated world points of the stripe centres.
  std::size_t ns = 0;
  for (std::size_t s = 0; s < step_count; ++s) {
    const platform_step& st = steps[s];
    if (st.stripe == nullptr || st.stripe_count == 0) continue;
    const result<Eigen::Matrix3d> global = fit_homography_fn(st.dot_count, [&](std::size_t i) {
      return point_pair{st.dots[i].u_px, st.dots[i].v_px, st.dots[i].col * board.pitch_mm, st.dots[i].row * board.pitch_mm};
    });
    if (!global) return fail(calib_issue::init_failed, status::numeric_failure);
    for (std::size_t i = 0; i < st.stripe_count; ++i) {
      stripe_sample q;
      q.u_px = st.stripe[i].u_px;
      q.v_px = st.stripe[i].v_px;
      q.z_mm = st.z_mm;
      q.step = static_cast<std::int32_t>(s);
      if (interpolate_board_point(board, st.dots, st.dot_count, *global, q.u_px, q.v_px, opt.interpolation_window,
                                  opt.min_window_dots, q.x_mm, q.y_mm) != status::ok) {
        ++report.stripe_points_dropped;
        continue;
      }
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
  {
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
      const double dx = (uv.x() - cam.cx_px) / cam.fx_px - x, dy = (uv.y() - cam.cy_px) / cam.fy_px - y;
      ata.noalias() += a * a.transpose() + b * b.transpose();
      atb += a * dx + b * dy;
    }
    const symmetric_solver<5> ldlt(ata);
    const Eigen::Matrix<double, 5, 1> k = ldlt.solve(atb);
    if (ldlt.info() == Eigen::Success && k.allFinite()) {
      cam.k1 = k(0); cam.k2 = k(1); cam.k3 = k(2); cam.p1 = k(3); cam.p2 = k(4);
    }
  }
  vec theta;
  const Eigen::Vector3d rv = vector_from_rotation(wc.R);
  theta << cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px, cam.k1, cam.k2, cam.k3, cam.p1, cam.p2, rv.x(), rv.y(), rv.z(),
      wc.t_mm.x(), wc.t_mm.y(), wc.t_mm.z(), 0.0, 0.0, 0.0;
  const double f0 = 0.5 * (cam.fx_px + cam.fy_px);
  const double t0 = wc.t_mm.norm() > 1.0 ? wc.t_mm.norm() : 1.0;
  const double sc[auto_param::count] = {f0, f0, f0, f0, 1.0, 1.0, 1.0, 0.1, 0.1, 1.0, 1.0, 1.0, t0, t0, t0, 1.0, 1.0, 1.0};
  for (int j = 0; j < auto_param::count; ++j) prob.scale[j] = sc[j];

  // Camera alone from the dots (the plane parameters are then unobserved and held fixed).
  lm_report<auto_param::count> lm;
  prob.with_stripes = false;
  status st = lm_minimize<auto_param::count, 2>(prob, theta, lm, opt.lm);
  report.iterations += lm.iterations;
  if (st != status::ok) { report.stop = lm.reason; return fail(calib_issue::refinement_failed, status::numeric_failure); }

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
    st = lm_minimize<auto_param::count, 2>(prob, theta, lm, opt.lm);
    report.iterations += lm.iterations;
    report.stop = lm.reason;
    if (st != status::ok) return fail(calib_issue::refinement_failed, status::numeric_failure);
    // Circular dots: the detected centroids are not the images of the dot centres (perspective,
    // camera_model.hpp: circle_centre_normalized), and the stripe points were interpolated from
    // the centroids. After the first pass the model knows the shift of every dot: the stripe
    // points are interpolated again from the shift-corrected centroids, and the second pass
    // refines on them. (Measured on rendered images, bench_calibration: without this the world
    // error of the automatic method doubles once the dot model is the ellipse centre.)
    if (pass == 0 && board.dot_diameter_mm > 0.0) {
      const camera_intrinsics cam = detail::auto_calib_problem::camera_of(theta);
      const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
      const Eigen::Vector3d tr(theta(12), theta(13), theta(14));
      for (std::size_t i = 0; i < ns; ++i) {
        stripe_sample& q = workspace[i];
        const platform_step& stp = steps[static_cast<std::size_t>(q.step)];
        const Eigen::Vector3d tz = R.col(2) * stp.z_mm + tr;
        const auto shift = [&](const board_dot& d, double& du, double& dv) noexcept {
          Eigen::Vector2d e = Eigen::Vector2d::Zero();
          const Eigen::Vector3d c = R * Eigen::Vector3d(d.col * board.pitch_mm, d.row * board.pitch_mm, 0.0) + tz;
          if (!(c.z() > 1e-9) || !circle_centre_normalized(R, tz, d.col * board.pitch_mm, d.row * board.pitch_mm,
                                                            0.5 * board.dot_diameter_mm, e))
            return;
          const Eigen::Vector2d a = normalized_to_pixel(cam, e);
          const Eigen::Vector2d b = normalized_to_pixel(cam, Eigen::Vector2d(c.x() / c.z(), c.y() / c.z()));
          du = a.x() - b.x();
          dv = a.y() - b.y();
        };
        const result<Eigen::Matrix3d> global = fit_homography_fn(stp.dot_count, [&](std::size_t k) {
          return point_pair{stp.dots[k].u_px, stp.dots[k].v_px, stp.dots[k].col * board.pitch_mm, stp.dots[k].row * board.pitch_mm};
        });
        double x = 0.0, y = 0.0;
        if (global && interpolate_board_point(board, stp.dots, stp.dot_count, *global, q.u_px, q.v_px,
                                              opt.interpolation_window, opt.min_window_dots, x, y, shift) == status::ok) {
          q.x_mm = x;
          q.y_mm = y;
        }
      }
    }
  }
  report.final_cost = lm.final_cost;
  report.s2 = lm.s2;
  report.value = theta;
  report.sigma = lm.sigma;

  sensor_calibration cal;
  cal.camera = detail::auto_calib_problem::camera_of(theta);
  cal.world_to_camera.R = rotation_from_vector(Eigen::Vector3d(theta(9), theta(10), theta(11)));
  cal.world_to_camera.t_mm = Eigen::Vector3d(theta(12), theta(13), theta(14));
  const Eigen::Vector3d q(theta(15), theta(16), theta(17));
  cal.laser_in_camera.n = q.normalized();
  cal.laser_in_camera.d_mm = 1.0 / q.norm();
  cal.image_width_px = width_px;
  cal.image_height_px = height_px;

  // Figures of merit.
  double sum = 0.0, mx = 0.0, ssum = 0.0, wsum = 0.0, wmax = 0.0, psum = 0.0;
  std::size_t wn = 0;
  Eigen::Vector2d e;
  for (std::size_t i = 0; i < nd + 2 * ns; ++i) {
    e.setZero();
    if (!prob.residual(i, theta, e)) continue;
    if (i < nd) { sum += e.squaredNorm(); mx = std::fmax(mx, e.norm()); }
    else if (i < nd + ns) ssum += e.squaredNorm();
    else psum += e(0) * e(0);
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
  out = cal;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_AUTO_CALIB_HPP
