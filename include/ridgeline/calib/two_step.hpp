// ridgeline: the classic two-step calibration of a laser line-scan sensor (camera first, then
// the laser plane), the baseline the lifting-platform method (auto_calib.hpp) is compared with.
//
//  1. Camera (Zhang 2000): the board in >= min_poses free poses (default 15). Per pose the
//     board -> image homography (fit_homography), Zhang's closed-form intrinsics
//     (zhang_intrinsics), the pose of every board (pose_from_homography), distortion 0; then one
//     Levenberg-Marquardt refinement (lm.hpp) of fx, fy, cx, cy, k1, k2, k3, p1, p2 and all
//     board poses (rotation vector, t) over the dot reprojection errors (2 px per dot, W = I).
//  2. Laser plane: every stripe centre of a pose is undistorted to a ray and intersected with
//     that pose's board plane (camera frame, refined extrinsics); one plane is fitted to all
//     these 3-D points (PCA of the 3x3 scatter). Points of one pose lie on one line, so stripes
//     on >= 2 non-parallel poses are needed.
//  3. World frame: one more board image with the board on the platform at Z = 0 (its board
//     frame is the world frame): homography of the undistorted dots -> pose -> LM over that pose
//     alone with the refined camera held fixed, giving world_to_camera.
//
// Storage: no heap. All observation arrays belong to the caller. The camera refinement is a
// block (Schur-complement) LM: a 9 x 9 intrinsics block and one 6 x 6 block per pose, so the
// stack use grows linearly with MaxPoses (about 1.3 KB per pose in the solver; the solver
// object lives on the caller's stack, ~25 KB at MaxPoses 16).
// Errors: no exceptions; a status and report.issue (calib_issue of types.hpp).
#ifndef RIDGELINE_CALIB_TWO_STEP_HPP
#define RIDGELINE_CALIB_TWO_STEP_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/calib_report.hpp"
#include "ridgeline/calib/distortion_model.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/homography.hpp"
#include "ridgeline/calib/laser_plane.hpp"
#include "ridgeline/calib/lm.hpp"
#include "ridgeline/calib/reprojection.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/self_check.hpp"
#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/sym_solve.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// One free board pose: the dots of its board image and (optionally) the stripe centres of its
/// laser image. Arrays belong to the caller.
struct board_pose_view {
  const board_dot* dots = nullptr;
  std::size_t dot_count = 0;
  const image_point* stripe = nullptr;  ///< may be null: no laser image at this pose
  std::size_t stripe_count = 0;
};

/// Intrinsic parameter order of two_step_report::intrinsic_sigma.
namespace two_step_param {
enum : int { fx, fy, cx, cy, k1, k2, k3, p1, p2, count };
}

/// The documented minimum number of free board poses of the classic method.
inline constexpr std::size_t two_step_default_min_poses = 15;

struct two_step_options {
  std::size_t min_poses = two_step_default_min_poses;  ///< lower only for tests / experiments
  std::size_t min_dots_per_pose = 8;                    ///< >= 4 (a homography) in any case
  std::size_t min_stripe_poses = 2;                     ///< poses with stripe points (>= 2)
  /// The stripe points must span a plane: middle / largest scatter eigenvalue above this.
  double min_plane_spread = 1e-6;
  /// The distortion terms estimated (distortion_model.hpp); automatic by default.
  distortion_model distortion = distortion_model::automatic;
  double min_significance = 3.0;  ///< automatic: keep a term while |value| / sigma >= this
  lm_options lm{};
  calib_progress_fn progress = nullptr;  ///< called after every pass (may be null)
  void* progress_context = nullptr;
};

template <std::size_t MaxPoses = 16>
struct two_step_report {
  calib_issue issue = calib_issue::none;
  std::size_t bad_pose = 0;            ///< the offending pose for too_few_dots / collinear_dots
  // Step 1: camera.
  lm_stop stop = lm_stop::bad_start;
  int iterations = 0;                  ///< damped solves of the camera refinement
  double reprojection_rms_px = 0.0;    ///< dots of all poses, Euclidean
  double reprojection_max_px = 0.0;
  double s2 = 0.0;                     ///< variance factor cost / (2 dots - free parameters)
  std::size_t dots_used = 0;
  int free_parameters = 0;
  camera_intrinsics zhang_initial{};   ///< the closed-form start
  Eigen::Matrix<double, two_step_param::count, 1> intrinsic_sigma =
      Eigen::Matrix<double, two_step_param::count, 1>::Zero();
  pose board_to_camera[MaxPoses] = {};  ///< refined extrinsics of the poses
  std::size_t pose_count = 0;
  // Step 2: laser plane (camera frame).
  std::size_t stripe_points_used = 0;
  std::size_t stripe_points_dropped = 0;  ///< no undistortion or ray behind the camera
  std::size_t stripe_poses = 0;
  double plane_rms_um = 0.0;              ///< point-plane distances
  double plane_sigma_angle_rad = 0.0;     ///< from the scatter: rms / sqrt(eigenvalues), combined
  double plane_sigma_d_mm = 0.0;
  // Step 3: world frame.
  lm_stop world_stop = lm_stop::bad_start;
  int world_iterations = 0;
  double world_rms_px = 0.0;
  Eigen::Matrix<double, 6, 1> world_sigma = Eigen::Matrix<double, 6, 1>::Zero();  ///< r (rad), t (mm)
  Eigen::Matrix<double, 6, 6> world_covariance = Eigen::Matrix<double, 6, 6>::Zero();  ///< of (r, t)
  mapping_uncertainty predicted{};  ///< the self-check (two_step_calibrate, self_check.hpp)
  // What the passes found.
  std::uint32_t ill_determined_intrinsics = 0;  ///< bits of two_step_param: sigma NaN
  int correlated_i = -1, correlated_j = -1;     ///< the most correlated pair of intrinsics
  double correlation = 0.0;
  std::size_t worst_pose = 0;                   ///< the worst dot: its pose and board index
  std::int16_t worst_row = -1;
  std::int16_t worst_col = -1;
  distortion_selection distortion{};  ///< the model and, for automatic, what was fixed and why
  std::uint32_t warnings = 0;         ///< calib_warning bits
  calib_pass_report passes[max_calib_passes] = {};
  std::size_t pass_count = 0;
  calib_view_stats views[MaxPoses] = {};  ///< per free pose, after the camera refinement
};

/// The names of two_step_param, for reports.
constexpr const char* two_step_param_name(int j) noexcept {
  constexpr const char* names[two_step_param::count] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2", "k3", "p1", "p2"};
  return j >= 0 && j < two_step_param::count ? names[j] : "?";
}

namespace detail {

inline Eigen::Matrix<double, 6, 1> pose_to_vector(const pose& p) noexcept {
  Eigen::Matrix<double, 6, 1> v;
  v.head<3>() = vector_from_rotation(p.R);
  v.tail<3>() = p.t_mm;
  return v;
}

inline bool reproject_dot(const camera_intrinsics& cam, const Eigen::Vector3d& r, const Eigen::Vector3d& tr,
                          const dot_grid_board& board, const board_dot& d, Eigen::Vector2d& e) noexcept {
  // The dot's centroid (the ellipse centre, board.dot_diameter_mm > 0) or its centre (0).
  Eigen::Vector2d xn = Eigen::Vector2d::Zero();
  if (!circle_centre_normalized(rotation_from_vector(r), tr, d.col * board.pitch_mm, d.row * board.pitch_mm,
                                0.5 * board.dot_diameter_mm, xn))
    return false;
  e = normalized_to_pixel(cam, xn) - Eigen::Vector2d(d.u_px, d.v_px);
  return true;
}

/// Step 1: intrinsics + all poses by Levenberg-Marquardt with the block (Schur) structure of
/// bundle adjustment: the normal equations [U W; W^T V] with U the 9 x 9 intrinsics block, V
/// block diagonal (one 6 x 6 block per pose), the poses eliminated per iteration
/// (S = U - sum W_p V_p^-1 W_p^T). Marquardt damping A_jj (1 + lambda), so no parameter scaling
/// is needed; Jacobians by central differences with step fd_step * scale_j.
template <std::size_t MaxPoses>
struct two_step_camera_solver {
  using vec9 = Eigen::Matrix<double, 9, 1>;
  using vec6 = Eigen::Matrix<double, 6, 1>;
  using mat9 = Eigen::Matrix<double, 9, 9>;
  using mat6 = Eigen::Matrix<double, 6, 6>;
  using mat96 = Eigen::Matrix<double, 9, 6>;
  const dot_grid_board* board = nullptr;
  const board_pose_view* poses = nullptr;
  std::size_t pose_count = 0;
  vec9 k = vec9::Zero();
  vec6 x[MaxPoses];
  vec9 k_scale = vec9::Ones();
  double t_scale[MaxPoses] = {};
  // Normal equations.
  mat9 U;
  mat6 V[MaxPoses];
  mat96 W[MaxPoses];
  vec9 gk;
  vec6 gp[MaxPoses];

  static bool res(const dot_grid_board& b, const vec9& k, const vec6& x, const board_dot& d, Eigen::Vector2d& e) noexcept {
    const camera_intrinsics c{k(0), k(1), k(2), k(3), k(4), k(5), k(6), k(7), k(8)};
    return reproject_dot(c, x.template head<3>(), x.template tail<3>(), b, d, e);
  }
  double cost(const vec9& kk, const vec6* xx, std::size_t* m) const noexcept {
    double c = 0.0;
    std::size_t cnt = 0;
    const camera_intrinsics cam{kk(0), kk(1), kk(2), kk(3), kk(4), kk(5), kk(6), kk(7), kk(8)};
    Eigen::Vector2d xn;
    for (std::size_t p = 0; p < pose_count; ++p) {
      const Eigen::Matrix3d R = rotation_from_vector(xx[p].template head<3>());  // once per pose
      const Eigen::Vector3d t = xx[p].template tail<3>();
      for (std::size_t i = 0; i < poses[p].dot_count; ++i) {
        const board_dot& d = poses[p].dots[i];
        if (!circle_centre_normalized(R, t, d.col * board->pitch_mm, d.row * board->pitch_mm, 0.5 * board->dot_diameter_mm, xn))
          return std::numeric_limits<double>::infinity();
        c += (normalized_to_pixel(cam, xn) - Eigen::Vector2d(d.u_px, d.v_px)).squaredNorm();
        cnt += 2;
      }
    }
    if (m) *m = cnt;
    return std::isfinite(c) ? c : std::numeric_limits<double>::infinity();
  }
  /// Intrinsic parameters held fixed (bit j of 0..8: a distortion term left out of the model).
  std::uint32_t k_fixed = 0;

  /// The normal equations at (k, x) with analytic derivatives (reprojection.hpp); fixed
  /// intrinsics get no column. `fd` is unused (kept for lm_options' interface).
  bool normal(double /*fd*/) noexcept {
    U.setZero();
    gk.setZero();
    const camera_intrinsics c{k(0), k(1), k(2), k(3), k(4), k(5), k(6), k(7), k(8)};
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, reprojection_column::count> J;
    for (std::size_t p = 0; p < pose_count; ++p) {
      V[p].setZero();
      W[p].setZero();
      gp[p].setZero();
      pose_with_derivatives pd;
      pd.set(x[p].template head<3>(), x[p].template tail<3>());
      for (std::size_t i = 0; i < poses[p].dot_count; ++i) {
        const board_dot& d = poses[p].dots[i];
        if (!dot_image(c, pd, d.col * board->pitch_mm, d.row * board->pitch_mm, 0.0, 0.5 * board->dot_diameter_mm, uv, J))
          return false;
        const Eigen::Vector2d e0 = uv - Eigen::Vector2d(d.u_px, d.v_px);
        Eigen::Matrix<double, 2, 9> Jk = J.template leftCols<9>();
        for (int j = 0; j < 9; ++j)
          if ((k_fixed >> j) & 1u) Jk.col(j).setZero();
        const Eigen::Matrix<double, 2, 6> Jp = J.template rightCols<6>();
        U.noalias() += Jk.transpose() * Jk;
        V[p].noalias() += Jp.transpose() * Jp;
        W[p].noalias() += Jk.transpose() * Jp;
        gk.noalias() += Jk.transpose() * e0;
        gp[p].noalias() += Jp.transpose() * e0;
      }
    }
    return U.allFinite() && gk.allFinite();
  }
  /// The damped step; false when a block is singular. Every solve is equilibrated
  /// (sym_solve.hpp), so the intrinsics' units (px beside a k3 whose effect is r^6) do not
  /// decide the pivot test.
  bool step(double lambda, vec9& dk, vec6* dx) const noexcept {
    mat9 S = U;
    vec9 r = -gk;
    for (int j = 0; j < 9; ++j) S(j, j) *= 1.0 + lambda;
    mat6 Vinv[MaxPoses];
    for (std::size_t p = 0; p < pose_count; ++p) {
      mat6 Vd = V[p];
      for (int j = 0; j < 6; ++j) Vd(j, j) *= 1.0 + lambda;
      if (!equilibrated_inverse<6>(Vd, Vinv[p])) return false;
      const mat96 WV = W[p] * Vinv[p];
      S.noalias() -= WV * W[p].transpose();
      r.noalias() += WV * gp[p];
    }
    for (int j = 0; j < 9; ++j)
      if ((k_fixed >> j) & 1u) { S.row(j).setZero(); S.col(j).setZero(); r(j) = 0.0; }
    if (!equilibrated_solve<9>(S, r, dk)) return false;
    for (std::size_t p = 0; p < pose_count; ++p) {
      dx[p] = Vinv[p] * (-gp[p] - W[p].transpose() * dk);
      if (!dx[p].allFinite()) return false;
    }
    return true;
  }
  /// The reduced normal matrix of the intrinsics, U - sum W V^-1 W^T (its inverse is their
  /// marginal covariance up to s2); false when a pose block is singular.
  bool reduced_normal(mat9& S) const noexcept {
    S = U;
    for (std::size_t p = 0; p < pose_count; ++p) {
      mat6 Vinv;
      if (!equilibrated_inverse<6>(V[p], Vinv)) return false;
      S.noalias() -= W[p] * Vinv * W[p].transpose();
    }
    for (int j = 0; j < 9; ++j)
      if ((k_fixed >> j) & 1u) { S.row(j).setZero(); S.col(j).setZero(); }
    return S.allFinite();
  }
  /// LM as lm.hpp: rejected steps raise lambda, accepted ones lower it; converged when both the
  /// relative step (scaled) and the relative cost decrease are below the tolerances.
  status run(const lm_options& opt, lm_stop& reason, int& iterations, double& final_cost, std::size_t& m) noexcept {
    iterations = 0;
    double c = cost(k, x, &m);
    if (!std::isfinite(c) || !normal(opt.fd_step)) { reason = lm_stop::bad_start; return status::invalid_argument; }
    double lambda = opt.lambda_initial;
    reason = lm_stop::max_iterations;
    vec9 dk;
    vec6 dx[MaxPoses];
    vec6 xt[MaxPoses];
    while (iterations < opt.max_iterations) {
      if (c <= 1e-300) { reason = lm_stop::zero_cost; break; }
      ++iterations;
      if (!step(lambda, dk, dx)) {
        lambda *= opt.lambda_up;
        if (lambda > opt.lambda_max) { reason = lm_stop::singular; break; }
        continue;
      }
      const vec9 kt = k + dk;
      double s2 = dk.cwiseQuotient(k_scale).squaredNorm(), n2 = k.cwiseQuotient(k_scale).squaredNorm();
      for (std::size_t p = 0; p < pose_count; ++p) {
        xt[p] = x[p] + dx[p];
        for (int j = 0; j < 6; ++j) {
          const double sc = j < 3 ? 1.0 : t_scale[p];
          s2 += (dx[p](j) / sc) * (dx[p](j) / sc);
          n2 += (x[p](j) / sc) * (x[p](j) / sc);
        }
      }
      const double ct = cost(kt, xt, nullptr);
      if (ct < c) {
        const double rel_step = std::sqrt(s2) / (std::sqrt(n2) + opt.step_tolerance);
        const double rel_dec = (c - ct) / c;
        k = kt;
        for (std::size_t p = 0; p < pose_count; ++p) x[p] = xt[p];
        c = ct;
        lambda = std::fmax(opt.lambda_min, lambda * opt.lambda_down);
        if (!normal(opt.fd_step)) { reason = lm_stop::singular; break; }
        if (rel_step < opt.step_tolerance && rel_dec < opt.cost_tolerance) { reason = lm_stop::converged; break; }
      } else {
        lambda *= opt.lambda_up;
        if (lambda > opt.lambda_max) { reason = lm_stop::damping_limit; break; }
      }
    }
    final_cost = c;
    if (reason == lm_stop::max_iterations || reason == lm_stop::singular) return status::numeric_failure;
    return status::ok;
  }
};

/// Step 3: one pose with the camera fixed, for lm_minimize<6, 2>.
struct two_step_pose_problem {
  const dot_grid_board* board = nullptr;
  const board_dot* dots = nullptr;
  std::size_t dot_count = 0;
  camera_intrinsics cam{};
  double t_scale = 100.0;
  std::size_t observation_count() const noexcept { return dot_count; }
  int residual_dim(std::size_t) const noexcept { return 2; }
  int active_parameters(std::size_t, int* idx) const noexcept {
    for (int j = 0; j < 6; ++j) idx[j] = j;
    return 6;
  }
  bool residual(std::size_t i, const Eigen::Matrix<double, 6, 1>& t, Eigen::Vector2d& e) const noexcept {
    return reproject_dot(cam, t.head<3>(), t.tail<3>(), *board, dots[i], e);
  }
  Eigen::Matrix2d weight(std::size_t) const noexcept { return Eigen::Matrix2d::Identity(); }
  double parameter_scale(int j) const noexcept { return j < 3 ? 1.0 : t_scale; }
};

inline bool dots_in_board(const dot_grid_board& board, const board_dot* d, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i)
    if (d[i].row < 0 || d[i].row >= board.rows || d[i].col < 0 || d[i].col >= board.cols) return false;
  return true;
}
inline bool dots_span_board(const board_dot* d, std::size_t n) noexcept {
  return pairs_span_plane_fn(n, [&](std::size_t i) {
    return point_pair{static_cast<double>(d[i].col), static_cast<double>(d[i].row), 0.0, 0.0};
  });
}

}  // namespace detail

namespace detail {

/// The two-step method's self-check. Its three stages are estimated one after the other (camera
/// and board poses; the laser plane from the stripes on those boards; the world pose with the
/// camera held), so their errors are correlated and a sum of their separate covariances is far
/// too pessimistic (seen: 90 um predicted where 4 um were measured). Instead the camera's
/// uncertainty is carried through the later stages to first order: along each principal
/// direction of the intrinsics' covariance the board poses and the world pose follow by their
/// conditional update (dx = -V^-1 W^T dk, from the bundle's own normal blocks), the laser plane
/// is fitted again from the stripe points on the moved boards, and the mapped stripe points
/// move by dX. To that come the stages' own conditional noise: each free pose's (through the
/// plane), the world pose's, and the stripe scatter's about the plane. Up to 64 sample points;
/// the plane refits use every `stride`-th stripe point (at most ~400).
template <std::size_t MaxPoses>
inline mapping_uncertainty two_step_self_check(const two_step_camera_solver<MaxPoses>& sol, const dot_grid_board& board,
                                               const board_pose_view* poses, std::size_t pose_count,
                                               const board_dot* world_dots, std::size_t world_count,
                                               const sensor_calibration& cal, const Eigen::Matrix<double, 9, 9>& Ck,
                                               double s2, const Eigen::Matrix<double, 6, 6>& Cw, double plane_rms_mm,
                                               std::size_t stripe_total) noexcept {
  mapping_uncertainty out;
  using vec9 = Eigen::Matrix<double, 9, 1>;
  using vec6 = Eigen::Matrix<double, 6, 1>;
  // Sample points: up to 64 stripe points spread over the poses, with their across-stripe
  // direction (from the neighbours) for the noise term.
  constexpr std::size_t max_samples = 64;
  image_point sample[max_samples];
  Eigen::Vector2d across[max_samples];
  std::size_t ns = 0;
  const std::size_t per_pose = max_samples / (pose_count ? pose_count : 1) > 0 ? max_samples / pose_count : 1;
  for (std::size_t p = 0; p < pose_count && ns < max_samples; ++p) {
    const board_pose_view& v = poses[p];
    if (v.stripe == nullptr || v.stripe_count < 8) continue;
    const std::size_t step = v.stripe_count / per_pose > 0 ? v.stripe_count / per_pose : 1;
    for (std::size_t i = 1; i + 1 < v.stripe_count && ns < max_samples; i += step) {
      const Eigen::Vector2d along(v.stripe[i + 1].u_px - v.stripe[i - 1].u_px, v.stripe[i + 1].v_px - v.stripe[i - 1].v_px);
      if (!(along.norm() > 1e-9) || along.norm() > 50.0) continue;
      sample[ns] = v.stripe[i];
      across[ns] = Eigen::Vector2d(-along.y(), along.x()).normalized();
      ++ns;
    }
  }
  if (ns == 0) return out;
  const std::size_t stride = stripe_total / 400 > 0 ? stripe_total / 400 : 1;
  // The laser plane from the stripe points on the boards (k, x[]), the same subsample always.
  const auto plane_of = [&](const vec9& k, const vec6* x, plane& pl) noexcept {
    const camera_intrinsics c{k(0), k(1), k(2), k(3), k(4), k(5), k(6), k(7), k(8)};
    plane_accumulator acc;
    for (std::size_t p = 0; p < pose_count; ++p) {
      const board_pose_view& v = poses[p];
      if (v.stripe == nullptr) continue;
      const Eigen::Matrix3d R = rotation_from_vector(x[p].template head<3>());
      plane bpl;
      bpl.n = R.col(2);
      bpl.d_mm = bpl.n.dot(x[p].template tail<3>());
      for (std::size_t i = p % stride; i < v.stripe_count; i += stride) {
        const result<Eigen::Vector3d> ray = pixel_to_ray(c, v.stripe[i].u_px, v.stripe[i].v_px);
        if (!ray) continue;
        const result<Eigen::Vector3d> X = intersect_ray_plane(Eigen::Vector3d::Zero(), *ray, bpl);
        if (X) acc.add(*X);
      }
    }
    const result<plane> f = acc.fit();
    if (!f) return false;
    pl = *f;
    return true;
  };
  const auto calibration = [&](const vec9& k, const vec6& w, const plane& pl) noexcept {
    sensor_calibration c = cal;
    c.camera = camera_intrinsics{k(0), k(1), k(2), k(3), k(4), k(5), k(6), k(7), k(8)};
    c.world_to_camera.R = rotation_from_vector(w.template head<3>());
    c.world_to_camera.t_mm = w.template tail<3>();
    c.laser_in_camera = pl;
    return c;
  };
  vec6 w0;
  w0.head<3>() = vector_from_rotation(cal.world_to_camera.R);
  w0.tail<3>() = cal.world_to_camera.t_mm;
  plane pl0;
  if (!plane_of(sol.k, sol.x, pl0)) return out;
  Eigen::Vector3d X0[max_samples];
  {
    const sensor_calibration c0 = calibration(sol.k, w0, pl0);
    for (std::size_t i = 0; i < ns; ++i) {
      const result<Eigen::Vector3d> X = map_to_world(c0, sample[i].u_px, sample[i].v_px);
      if (!X) return out;
      X0[i] = *X;
    }
  }
  double var_sum = 0.0;  // sum over perturbations of the mean |dX|^2 over the samples
  const auto add_change = [&](const vec9& k, const vec6& w, const plane& pl) noexcept {
    const sensor_calibration c = calibration(k, w, pl);
    double sum = 0.0;
    for (std::size_t i = 0; i < ns; ++i) {
      const result<Eigen::Vector3d> X = map_to_world(c, sample[i].u_px, sample[i].v_px);
      if (!X) return false;
      sum += (*X - X0[i]).squaredNorm();
    }
    var_sum += sum / static_cast<double>(ns);
    return true;
  };
  // The world board's blocks with the camera: V_w = sum Jp^T Jp, W_w = sum Jk^T Jp.
  Eigen::Matrix<double, 6, 6> Vw = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 9, 6> Ww = Eigen::Matrix<double, 9, 6>::Zero();
  {
    pose_with_derivatives pd;
    pd.set(w0.head<3>(), w0.tail<3>());
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, reprojection_column::count> J;
    for (std::size_t i = 0; i < world_count; ++i) {
      const board_dot& d = world_dots[i];
      if (!dot_image(cal.camera, pd, d.col * board.pitch_mm, d.row * board.pitch_mm, 0.0, 0.5 * board.dot_diameter_mm, uv, J))
        continue;
      const Eigen::Matrix<double, 2, 9> Jk = J.template leftCols<9>();
      const Eigen::Matrix<double, 2, 6> Jp = J.template rightCols<6>();
      Vw.noalias() += Jp.transpose() * Jp;
      Ww.noalias() += Jk.transpose() * Jp;
    }
  }
  Eigen::Matrix<double, 6, 6> Vw_inv;
  if (!equilibrated_inverse<6>(Vw, Vw_inv)) return out;
  Eigen::Matrix<double, 6, 6> Vinv[MaxPoses];
  for (std::size_t p = 0; p < pose_count; ++p)
    if (!equilibrated_inverse<6>(sol.V[p], Vinv[p])) return out;
  vec6 xs[MaxPoses];
  // 1. The camera's uncertainty, carried through the board poses, the plane and the world pose.
  {
    const symmetric_eigen<9> es(Ck);
    if (es.info() != Eigen::Success) return out;
    for (int e = 0; e < 9; ++e) {
      const double lambda = es.eigenvalues()(e);
      if (!(lambda > 0.0)) continue;
      const vec9 dk = std::sqrt(lambda) * es.eigenvectors().col(e);
      const vec9 k = sol.k + dk;
      for (std::size_t p = 0; p < pose_count; ++p) xs[p] = sol.x[p] - Vinv[p] * (sol.W[p].transpose() * dk);
      const vec6 w = w0 - Vw_inv * (Ww.transpose() * dk);
      plane pl;
      if (!plane_of(k, xs, pl) || !add_change(k, w, pl)) return out;
    }
  }
  // 2. Each free pose's own noise (camera held), through the plane.
  for (std::size_t p = 0; p < pose_count; ++p) {
    if (poses[p].stripe == nullptr || poses[p].stripe_count == 0) continue;
    const Eigen::Matrix<double, 6, 6> Cp = s2 * Vinv[p];
    const symmetric_eigen<6> es(Cp);
    if (es.info() != Eigen::Success) return out;
    for (std::size_t q = 0; q < pose_count; ++q) xs[q] = sol.x[q];
    for (int e = 0; e < 6; ++e) {
      const double lambda = es.eigenvalues()(e);
      if (!(lambda > 0.0)) continue;
      xs[p] = sol.x[p] + std::sqrt(lambda) * es.eigenvectors().col(e);
      plane pl;
      if (!plane_of(sol.k, xs, pl) || !add_change(sol.k, w0, pl)) return out;
    }
  }
  // 3. The world pose's own noise.
  {
    const symmetric_eigen<6> es(Cw);
    if (es.info() != Eigen::Success) return out;
    for (int e = 0; e < 6; ++e) {
      const double lambda = es.eigenvalues()(e);
      if (!(lambda > 0.0)) continue;
      if (!add_change(sol.k, w0 + std::sqrt(lambda) * es.eigenvectors().col(e), pl0)) return out;
    }
  }
  // 4. The stripe scatter about the plane: an offset of rms / sqrt(N) along the normal and
  // tilts of rms / sqrt(N) / (the points' spread) are small beside 1-3; approximated by the
  // offset alone.
  {
    plane pl = pl0;
    pl.d_mm += plane_rms_mm / std::sqrt(static_cast<double>(stripe_total > 0 ? stripe_total : 1));
    if (!add_change(sol.k, w0, pl)) return out;
  }
  // The noise term, as in self_check.hpp.
  stripe_noise_estimate noise;
  for (std::size_t p = 0; p < pose_count; ++p) noise.add(cal.camera, poses[p].stripe, poses[p].stripe_count);
  double noise_sum = 0.0;
  for (std::size_t i = 0; i < ns; ++i) {
    const result<Eigen::Vector3d> a = map_to_world(cal, sample[i].u_px + 0.5 * across[i].x(), sample[i].v_px + 0.5 * across[i].y());
    const result<Eigen::Vector3d> b = map_to_world(cal, sample[i].u_px - 0.5 * across[i].x(), sample[i].v_px - 0.5 * across[i].y());
    if (!a || !b) return out;
    noise_sum += (*a - *b).squaredNorm();
  }
  out.samples = ns;
  out.stripe_sigma_px = noise.sigma_px();
  out.calibration_um = 1000.0 * std::sqrt(var_sum);
  out.noise_um = 1000.0 * out.stripe_sigma_px * std::sqrt(noise_sum / static_cast<double>(ns));
  out.ratio = out.noise_um > 0.0 ? std::sqrt(1.0 + out.calibration_um * out.calibration_um / (out.noise_um * out.noise_um))
                                 : HUGE_VAL;
  return out;
}

}  // namespace detail

/// The pose of a board (board frame -> camera) from its dots with a known camera: homography of
/// the undistorted dots, pose_from_homography, LM over the 6 pose parameters. Fills the world
/// fields of `report` (stop, iterations, rms, sigma). Returns ok, invalid_argument (too few /
/// collinear / out-of-board dots) or numeric_failure.
template <std::size_t MaxPoses>
inline status two_step_board_pose(const dot_grid_board& board, const camera_intrinsics& cam, const board_dot* dots,
                                  std::size_t n, pose& out, two_step_report<MaxPoses>& report,
                                  const lm_options& lm = lm_options{}) noexcept {
  if (dots == nullptr || n < 4 || !detail::dots_in_board(board, dots, n) || !detail::dots_span_board(dots, n))
    return status::invalid_argument;
  camera_intrinsics pinhole = cam;
  pinhole.k1 = pinhole.k2 = pinhole.k3 = pinhole.p1 = pinhole.p2 = 0.0;
  bool undist_ok = true;
  const result<Eigen::Matrix3d> H = fit_homography_fn(n, [&](std::size_t i) {
    const result<Eigen::Vector2d> x = undistort_px(cam, dots[i].u_px, dots[i].v_px);
    if (!x) undist_ok = false;
    const Eigen::Vector2d xn = x ? *x : Eigen::Vector2d((dots[i].u_px - cam.cx_px) / cam.fx_px, (dots[i].v_px - cam.cy_px) / cam.fy_px);
    return point_pair{dots[i].col * board.pitch_mm, dots[i].row * board.pitch_mm, cam.fx_px * xn.x() + cam.cx_px,
                      cam.fy_px * xn.y() + cam.cy_px};
  });
  if (!H || !undist_ok) return status::numeric_failure;
  const result<pose> p0 = pose_from_homography(*H, pinhole);
  if (!p0) return status::numeric_failure;
  detail::two_step_pose_problem prob;
  prob.board = &board;
  prob.dots = dots;
  prob.dot_count = n;
  prob.cam = cam;
  prob.t_scale = std::fmax(1.0, p0->t_mm.norm());
  Eigen::Matrix<double, 6, 1> theta = detail::pose_to_vector(*p0);
  lm_report<6> rep;
  const status s = lm_minimize<6, 2>(prob, theta, rep, lm);
  report.world_stop = rep.reason;
  report.world_iterations = rep.iterations;
  report.world_rms_px = std::sqrt(rep.final_cost / static_cast<double>(n));
  report.world_sigma = rep.sigma;
  report.world_covariance = analyse_normal<6>(rep.normal, 0x3f, rep.s2).covariance;
  if (s != status::ok) return s;
  out.R = rotation_from_vector(theta.head<3>());
  out.t_mm = theta.tail<3>();
  return status::ok;
}

/// Runs the two-step calibration: `poses` (>= opt.min_poses, <= MaxPoses) free board poses for
/// the camera and the laser plane, `world_dots` the board on the platform at Z = 0 for the
/// world frame. Returns ok and fills `out` and `report`; on failure `out` is unchanged and
/// report.issue says why: invalid_argument (bad_board, bad_image_size, too_few_steps,
/// too_few_dots, dot_out_of_board, collinear_dots [report.bad_pose; the world board is pose
/// index pose_count], parallel_poses, too_few_stripe_points, stripe_collinear), too_large
/// (too_many_steps), numeric_failure (init_failed, refinement_failed).
template <std::size_t MaxPoses = 16>
inline status two_step_calibrate(const dot_grid_board& board, const board_pose_view* poses, std::size_t pose_count,
                                 const board_dot* world_dots, std::size_t world_dot_count, std::int32_t width_px,
                                 std::int32_t height_px, sensor_calibration& out, two_step_report<MaxPoses>& report,
                                 const two_step_options& opt = two_step_options{}) noexcept {
  static_assert(MaxPoses >= 3, "two_step_calibrate needs room for at least 3 poses.");
  report = two_step_report<MaxPoses>{};
  const auto fail = [&](calib_issue i, status s) { report.issue = i; return s; };
  if (board.rows < 2 || board.cols < 2 || !(board.pitch_mm > 0.0)) return fail(calib_issue::bad_board, status::invalid_argument);
  if (width_px <= 0 || height_px <= 0) return fail(calib_issue::bad_image_size, status::invalid_argument);
  const std::size_t min_poses = opt.min_poses < 3 ? 3 : opt.min_poses;
  if (poses == nullptr || pose_count < min_poses) return fail(calib_issue::too_few_steps, status::invalid_argument);
  if (pose_count > MaxPoses) return fail(calib_issue::too_many_steps, status::too_large);
  const std::size_t min_dots = opt.min_dots_per_pose < 4 ? 4 : opt.min_dots_per_pose;
  std::size_t offset[MaxPoses + 1] = {};
  for (std::size_t p = 0; p <= pose_count; ++p) {
    const board_dot* d = p < pose_count ? poses[p].dots : world_dots;
    const std::size_t n = p < pose_count ? poses[p].dot_count : world_dot_count;
    report.bad_pose = p;
    if (d == nullptr || n < min_dots) return fail(calib_issue::too_few_dots, status::invalid_argument);
    if (!detail::dots_in_board(board, d, n)) return fail(calib_issue::dot_out_of_board, status::invalid_argument);
    if (!detail::dots_span_board(d, n)) return fail(calib_issue::collinear_dots, status::invalid_argument);
    if (p < pose_count) offset[p + 1] = offset[p] + n;
  }
  report.bad_pose = 0;

  // 1a. Homographies, Zhang's intrinsics, poses.
  Eigen::Matrix3d H[MaxPoses];
  for (std::size_t p = 0; p < pose_count; ++p) {
    const board_pose_view& v = poses[p];
    const result<Eigen::Matrix3d> h = fit_homography_fn(v.dot_count, [&](std::size_t i) {
      return point_pair{v.dots[i].col * board.pitch_mm, v.dots[i].row * board.pitch_mm, v.dots[i].u_px, v.dots[i].v_px};
    });
    if (!h) { report.bad_pose = p; return fail(calib_issue::init_failed, status::numeric_failure); }
    H[p] = *h;
  }
  const result<camera_intrinsics> k0 = zhang_intrinsics(H, pose_count);
  if (!k0) {
    if (k0.error() == status::invalid_argument) return fail(calib_issue::parallel_poses, status::invalid_argument);
    return fail(calib_issue::init_failed, status::numeric_failure);
  }
  report.zhang_initial = *k0;
  detail::two_step_camera_solver<MaxPoses> sol;
  sol.board = &board;
  sol.poses = poses;
  sol.pose_count = pose_count;
  sol.k << k0->fx_px, k0->fy_px, k0->cx_px, k0->cy_px, 0.0, 0.0, 0.0, 0.0, 0.0;
  const double f0 = std::fmax(1.0, 0.5 * (std::fabs(k0->fx_px) + std::fabs(k0->fy_px)));
  sol.k_scale << f0, f0, f0, f0, 0.1, 0.1, 0.1, 0.01, 0.01;
  for (std::size_t p = 0; p < pose_count; ++p) {
    const result<pose> ps = pose_from_homography(H[p], *k0);
    if (!ps) { report.bad_pose = p; return fail(calib_issue::init_failed, status::numeric_failure); }
    sol.x[p] = detail::pose_to_vector(*ps);
    sol.t_scale[p] = std::fmax(1.0, ps->t_mm.norm());
  }

  // 1b. Joint refinement of intrinsics and extrinsics (block LM), with the automatic choice of
  // distortion terms: fix the least significant one and refit, while one is below
  // min_significance.
  std::uint8_t terms = distortion_terms(opt.distortion);
  report.distortion.model = opt.distortion;
  report.distortion.min_significance = opt.min_significance;
  for (int q = 0; q < distortion_term::count; ++q)
    report.distortion.state[q] = ((terms >> q) & 1u) ? distortion_term_state::estimated : distortion_term_state::not_in_model;
  {
    // Distortion scales follow what the data reach (k_i by r_max^(2i), p_i by r_max): they set
    // the step test's units only, the solves are equilibrated.
    double rmax = 1e-3;
    for (std::size_t p = 0; p < pose_count; ++p)
      for (std::size_t i = 0; i < poses[p].dot_count; ++i)
        rmax = std::fmax(rmax, std::hypot((poses[p].dots[i].u_px - k0->cx_px) / k0->fx_px,
                                          (poses[p].dots[i].v_px - k0->cy_px) / k0->fy_px));
    const double r2 = rmax * rmax;
    sol.k_scale(4) = 1.0 / r2;
    sol.k_scale(5) = 1.0 / (r2 * r2);
    sol.k_scale(6) = 1.0 / (r2 * r2 * r2);
    sol.k_scale(7) = sol.k_scale(8) = 1.0 / rmax;
  }
  report.dots_used = offset[pose_count];
  const auto fixed_of = [](std::uint8_t t) noexcept {
    std::uint32_t m = 0;
    for (int q = 0; q < distortion_term::count; ++q)
      if (((t >> q) & 1u) == 0) m |= 1u << (two_step_param::k1 + q);
    return m;
  };
  const auto record = [&](calib_pass pass, lm_stop stop, int iterations, double c0, double c1, std::size_t m,
                          int nfree) noexcept {
    calib_pass_report r;
    r.pass = pass;
    r.stop = stop;
    r.iterations = iterations;
    r.initial_cost = c0;
    r.final_cost = c1;
    r.residuals = m;
    r.free_parameters = nfree;
    r.reprojection_rms_px = std::sqrt(c1 / static_cast<double>(m / 2 > 0 ? m / 2 : 1));
    r.distortion_fixed = static_cast<std::uint8_t>(~terms & 0x1fu);
    return r;
  };
  Eigen::Matrix<double, 9, 9> C = Eigen::Matrix<double, 9, 9>::Zero();
  covariance_summary<9> cov;
  for (;;) {
    sol.k_fixed = fixed_of(terms);
    double cost = 0.0;
    std::size_t m = 0;
    const double c0 = sol.cost(sol.k, sol.x, nullptr);
    int its = 0;
    const status s1 = sol.run(opt.lm, report.stop, its, cost, m);
    report.iterations += its;
    int nfix = 0;
    for (int j = 0; j < 9; ++j) nfix += (sol.k_fixed >> j) & 1u;
    report.free_parameters = 9 - nfix + 6 * static_cast<int>(pose_count);
    calib_pass_report pr = record(calib_pass::camera, report.stop, its, c0, cost, m, report.free_parameters);
    const std::size_t nfree = static_cast<std::size_t>(report.free_parameters);
    report.s2 = m > nfree ? cost / static_cast<double>(m - nfree) : 0.0;
    Eigen::Matrix<double, 9, 9> S;
    const bool have_s = s1 == status::ok && sol.reduced_normal(S);
    std::uint64_t free_mask = 0;
    for (int j = 0; j < 9; ++j)
      if (((sol.k_fixed >> j) & 1u) == 0) free_mask |= std::uint64_t{1} << j;
    if (have_s) {
      cov = analyse_normal<9>(S, free_mask, report.s2, opt.lm.min_relative_eigenvalue);
      pr.fixed_mask = ~free_mask & 0x1ffu;
      pr.ill_determined_mask = cov.ill_determined_mask;
      pr.min_relative_eigenvalue = cov.min_relative_eigenvalue;
      pr.correlated_i = cov.correlated_i;
      pr.correlated_j = cov.correlated_j;
      pr.correlation = cov.correlation;
    }
    if (report.pass_count < max_calib_passes) report.passes[report.pass_count++] = pr;
    if (opt.progress) opt.progress(opt.progress_context, pr);
    if (s1 != status::ok) return fail(calib_issue::refinement_failed, status::numeric_failure);
    // A pose block that cannot be inverted at the solution: its board's pose is not determined.
    if (!have_s) return fail(calib_issue::refinement_failed, status::numeric_failure);
    C = cov.covariance;
    double val[distortion_term::count], sig[distortion_term::count];
    for (int q = 0; q < distortion_term::count; ++q) { val[q] = sol.k(4 + q); sig[q] = cov.sigma(4 + q); }
    const int q = select_distortion_step(report.distortion, terms, val, sig);
    if (q < 0) break;
    sol.k(4 + q) = 0.0;
  }
  for (int j = 0; j < two_step_param::count; ++j) report.intrinsic_sigma(j) = cov.sigma(j);
  report.ill_determined_intrinsics = static_cast<std::uint32_t>(cov.ill_determined_mask);
  report.correlated_i = cov.correlated_i;
  report.correlated_j = cov.correlated_j;
  report.correlation = cov.correlation;
  const camera_intrinsics cam{sol.k(0), sol.k(1), sol.k(2), sol.k(3), sol.k(4), sol.k(5), sol.k(6), sol.k(7), sol.k(8)};
  {
    double sum = 0.0, mx = 0.0;
    Eigen::Vector2d e;
    for (std::size_t p = 0; p < pose_count; ++p) {
      calib_view_stats& v = report.views[p];
      v.dots = static_cast<std::uint32_t>(poses[p].dot_count);
      double psum = 0.0;
      for (std::size_t i = 0; i < poses[p].dot_count; ++i) {
        const board_dot& d = poses[p].dots[i];
        if (!sol.res(board, sol.k, sol.x[p], d, e)) continue;
        const double en = e.norm();
        sum += e.squaredNorm();
        psum += e.squaredNorm();
        if (en > v.worst_px) { v.worst_px = en; v.worst_row = d.row; v.worst_col = d.col; }
        if (en > mx) { mx = en; report.worst_pose = p; report.worst_row = d.row; report.worst_col = d.col; }
      }
      v.reprojection_rms_px = v.dots ? std::sqrt(psum / static_cast<double>(v.dots)) : 0.0;
    }
    report.reprojection_rms_px = std::sqrt(sum / static_cast<double>(offset[pose_count]));
    report.reprojection_max_px = mx;
  }
  report.pose_count = pose_count;
  for (std::size_t p = 0; p < pose_count; ++p) {
    report.board_to_camera[p].R = rotation_from_vector(sol.x[p].template head<3>());
    report.board_to_camera[p].t_mm = sol.x[p].template tail<3>();
  }

  // 2. Laser plane: stripe rays on the board planes, PCA of the scatter (two passes, no storage).
  const auto for_each_stripe_point = [&](auto&& fn) {
    for (std::size_t p = 0; p < pose_count; ++p) {
      const board_pose_view& v = poses[p];
      if (v.stripe == nullptr || v.stripe_count == 0) continue;
      const pose& bp = report.board_to_camera[p];
      plane bpl;
      bpl.n = bp.R.col(2);
      bpl.d_mm = bpl.n.dot(bp.t_mm);
      for (std::size_t i = 0; i < v.stripe_count; ++i) {
        const result<Eigen::Vector3d> ray = pixel_to_ray(cam, v.stripe[i].u_px, v.stripe[i].v_px);
        if (!ray) { fn(p, false, Eigen::Vector3d::Zero()); continue; }
        const result<Eigen::Vector3d> X = intersect_ray_plane(Eigen::Vector3d::Zero(), *ray, bpl);
        fn(p, X.has_value(), X ? *X : Eigen::Vector3d::Zero());
      }
    }
  };
  plane_accumulator acc;
  std::size_t last_pose = MaxPoses, stripe_poses = 0;
  for_each_stripe_point([&](std::size_t p, bool ok, const Eigen::Vector3d& X) {
    if (!ok) { ++report.stripe_points_dropped; ++report.views[p].stripe_dropped; return; }
    if (p != last_pose) { ++stripe_poses; last_pose = p; }
    ++report.views[p].stripe_used;
    acc.add(X);
  });
  report.stripe_points_used = acc.count();
  report.stripe_poses = stripe_poses;
  if (acc.count() < 3) return fail(calib_issue::too_few_stripe_points, status::invalid_argument);
  const std::size_t min_sp = opt.min_stripe_poses < 2 ? 2 : opt.min_stripe_poses;
  if (stripe_poses < min_sp) return fail(calib_issue::stripe_collinear, status::invalid_argument);
  double plane_rms = 0.0;
  const result<plane> lp = acc.fit(&plane_rms);
  if (!lp) return fail(calib_issue::stripe_collinear, status::invalid_argument);
  // Second pass: the scatter about the centroid for the spread test and the plane's sigmas.
  const Eigen::Vector3d centroid = lp->n * lp->d_mm;  // a point on the plane; refined below
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  for_each_stripe_point([&](std::size_t, bool ok, const Eigen::Vector3d& X) {
    if (!ok) return;
    const Eigen::Vector3d d = X - centroid;
    sum += d;
    outer.noalias() += d * d.transpose();
  });
  const double np = static_cast<double>(acc.count());
  const Eigen::Vector3d mean = sum / np;
  const Eigen::Matrix3d scatter = outer - np * mean * mean.transpose();
  symmetric_eigen<3> es(scatter);
  if (es.info() != Eigen::Success) return fail(calib_issue::stripe_collinear, status::invalid_argument);
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(1) > opt.min_plane_spread * ev(2))) return fail(calib_issue::stripe_collinear, status::invalid_argument);
  {
    // Total least squares: tilt about in-plane axis e_k has variance rms^2 / lambda_k; the offset
    // at the origin d = n . c gets rms^2 / N plus the tilts times the centroid's lever arm.
    const Eigen::Vector3d c = centroid + mean;
    const double r2 = plane_rms * plane_rms;
    const double va = r2 / ev(1) + r2 / ev(2);
    const double l1 = es.eigenvectors().col(1).dot(c), l2 = es.eigenvectors().col(2).dot(c);
    report.plane_sigma_angle_rad = std::sqrt(va);
    report.plane_sigma_d_mm = std::sqrt(r2 / np + r2 / ev(1) * l1 * l1 + r2 / ev(2) * l2 * l2);
  }
  report.plane_rms_um = 1000.0 * plane_rms;

  // 3. World frame from the board on the platform.
  pose w2c{};
  const status s3 = two_step_board_pose<MaxPoses>(board, cam, world_dots, world_dot_count, w2c, report, opt.lm);
  {
    calib_pass_report pr;
    pr.pass = calib_pass::world_pose;
    pr.stop = report.world_stop;
    pr.iterations = report.world_iterations;
    pr.reprojection_rms_px = report.world_rms_px;
    pr.residuals = 2 * world_dot_count;
    pr.free_parameters = 6;
    pr.distortion_fixed = static_cast<std::uint8_t>(~terms & 0x1fu);
    if (report.pass_count < max_calib_passes) report.passes[report.pass_count++] = pr;
    if (opt.progress) opt.progress(opt.progress_context, pr);
  }
  if (s3 != status::ok) { report.bad_pose = pose_count; return fail(calib_issue::refinement_failed, status::numeric_failure); }

  sensor_calibration cal;
  cal.camera = cam;
  cal.world_to_camera = w2c;
  cal.laser_in_camera = *lp;
  cal.image_width_px = width_px;
  cal.image_height_px = height_px;
  report.predicted = detail::two_step_self_check<MaxPoses>(sol, board, poses, pose_count, world_dots, world_dot_count, cal,
                                                           C, report.s2, report.world_covariance, plane_rms, acc.count());
  if (report.predicted.samples > 0 && report.predicted.ratio > imprecise_ratio_limit)
    report.warnings |= calib_warning::imprecise;
  // Warnings: what a person should look at before trusting the result.
  if (report.ill_determined_intrinsics != 0) report.warnings |= calib_warning::ill_determined;
  for (int j = 0; j < 6; ++j)
    if (!std::isfinite(report.world_sigma(j))) report.warnings |= calib_warning::ill_determined;
  if (std::fabs(report.correlation) > strong_correlation_limit) report.warnings |= calib_warning::strong_correlation;
  if (report.reprojection_max_px > 6.0 * report.reprojection_rms_px && report.reprojection_max_px > 0.05)
    report.warnings |= calib_warning::outlier_dot;
  if (report.stripe_points_used < 50) report.warnings |= calib_warning::few_stripe_points;
  out = cal;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_TWO_STEP_HPP
