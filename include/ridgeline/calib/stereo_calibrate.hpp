// ridgeline: stereo calibration of the second seed's binocular head (issue 14 item 4) from
// images of the dot-grid board (calib/types.hpp, detected by calib/board_detect.hpp) seen by
// both cameras.
//
// The seed takes the two cameras as calibrated (seed section 2.4 uses the intrinsics and the
// relative pose for the epipolar constraint and the triangulation); it does not say how. This is
// the usual bundle-adjusted method:
//  1. Per camera, Zhang's method as the two-step calibration does it (calib/two_step.hpp):
//     homographies, closed-form intrinsics, board poses, then two_step's block LM camera solver
//     (detail::two_step_camera_solver) over the poses that camera sees, with the distortion
//     terms of the options (k1, k2, p1, p2 by default; `automatic` makes two_step's choice by
//     significance, calib/distortion_model.hpp). Each camera needs >= 3 poses.
//  2. The relative pose right_from_left from the poses seen by both: each gives one candidate
//     B_p A_p^-1 (A_p board -> left, B_p board -> right). The medoid candidate (least summed
//     rotation angle x baseline + translation distance to the others) is the reference; the
//     candidates within 3 median deviations of it (at least the reference) are averaged
//     (rotations by the chordal mean: the nearest rotation to their sum), so one bad pose
//     (a board detected with a wrong index, a view seen at a grazing angle) does not decide it.
//  3. One joint Levenberg-Marquardt over both cameras' intrinsics and distortion (9 + 9; the
//     terms each camera's stage fixed stay fixed), the relative pose (rotation vector, t: 6) and
//     every board pose in the LEFT camera frame (6 per pose), minimising all dots' reprojection
//     errors in both images (a right dot's pose is right_from_left * board_to_left). A board
//     pose may be seen by one camera only. Analytic derivatives (calib/reprojection.hpp, chain
//     rule through the composition). Block (Schur) structure as two_step's camera solver: a
//     24 x 24 block of the global parameters and one 6 x 6 block per board pose, the poses
//     eliminated per iteration (S = U - sum W_p V_p^-1 W_p^T). Sigmas from the reduced normal
//     matrix S times the variance factor s^2 = cost / (2 dots - free parameters): the
//     covariance of the intrinsics and of the relative pose with the board poses marginalised.
//
// Storage: no heap; the dots belong to the caller, the report (6.4 KB at MaxPoses 12, 8.3 KB
// at 32) too. Stack (GCC 12 -O2 -fstack-usage, the deepest call chain): about 3.3 KB per
// board pose (the joint solver's blocks, the per-camera views and two_step's camera solver)
// plus ~20 KB (24 x 24 matrices and their solves): ~60 KB at MaxPoses 12, ~120 KB at 32 (the
// default).
// Errors: no exceptions; a status and report.issue (calib_issue of types.hpp), see
// stereo_calibrate().
#ifndef RIDGELINE_CALIB_STEREO_CALIBRATE_HPP
#define RIDGELINE_CALIB_STEREO_CALIBRATE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/covariance.hpp"
#include "ridgeline/calib/distortion_model.hpp"
#include "ridgeline/calib/homography.hpp"
#include "ridgeline/calib/lm.hpp"
#include "ridgeline/calib/reprojection.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/sym_solve.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"

namespace ridgeline {
namespace calib {

/// One board pose as the two cameras saw it: the detected dots of each image. A camera that did
/// not see the board (or whose detection failed) has dots null or count 0. Arrays belong to the
/// caller.
struct stereo_pose_view {
  const board_dot* left = nullptr;
  std::size_t left_count = 0;
  const board_dot* right = nullptr;
  std::size_t right_count = 0;
};

/// The cameras, for report fields that name one.
enum class stereo_camera : std::uint8_t { left = 0, right = 1 };

constexpr const char* to_string(stereo_camera c) noexcept { return c == stereo_camera::left ? "left" : "right"; }

struct stereo_calib_options {
  std::size_t min_poses_per_camera = 6;  ///< board views per camera (>= 3, Zhang's minimum)
  std::size_t min_common_poses = 3;      ///< poses seen by both cameras (>= 1)
  std::size_t min_dots_per_view = 8;     ///< >= 4 (a homography) in any case
  /// The distortion terms estimated, per camera; automatic: chosen in each camera's stage.
  /// Default k1, k2, p1, p2 rather than automatic: boards that both cameras see stay in the
  /// common view and leave the image corners empty, so the automatic choice fixes real terms
  /// (on simulated rigs it fixed every term of a camera with k2 = -0.09) and what they did
  /// moves into the rotation: 2-3 mrad, 6-10 of its sigmas, against ~1 sigma with k1k2p1p2.
  distortion_model distortion = distortion_model::k1k2p1p2;
  double min_significance = 3.0;  ///< automatic: keep a term while |value| / sigma >= this
  lm_options lm{};                ///< both stages (max_iterations per run)
};

/// Global parameter order of the joint solution (stereo_calib_report::covariance).
namespace stereo_param {
enum : int {
  left = 0,    ///< + two_step_param (fx, fy, cx, cy, k1, k2, k3, p1, p2)
  right = 9,   ///< + two_step_param
  rx = 18, ry, rz,  ///< right_from_left's rotation vector (rad)
  tx, ty, tz,       ///< right_from_left's translation (mm)
  count
};
}

/// Per camera: what its stage and the joint solution found.
struct stereo_camera_report {
  std::size_t views = 0;              ///< board poses this camera saw
  std::size_t dots = 0;
  double mono_rms_px = 0.0;           ///< its own Zhang + LM stage, before the joint solution
  int mono_iterations = 0;
  double reprojection_rms_px = 0.0;   ///< after the joint solution
  double reprojection_max_px = 0.0;
  std::size_t worst_pose = 0;         ///< where the largest residual is
  Eigen::Matrix<double, two_step_param::count, 1> sigma =
      Eigen::Matrix<double, two_step_param::count, 1>::Zero();  ///< 0: fixed, NaN: undetermined
  distortion_selection distortion{};  ///< the model and what the stage fixed
};

template <std::size_t MaxPoses = 32>
struct stereo_calib_report {
  calib_issue issue = calib_issue::none;
  stereo_camera bad_camera = stereo_camera::left;  ///< for too_few_dots, collinear_dots, ... and too_few_steps
  std::size_t bad_pose = 0;                        ///< the offending pose, where one is
  stereo_camera_report camera[2] = {};             ///< [0] left, [1] right
  std::size_t pose_count = 0;
  std::size_t common_poses = 0;                    ///< seen by both
  // The relative pose's start (step 2).
  std::size_t init_inliers = 0;                    ///< candidates averaged
  double init_spread_rad = 0.0;                    ///< median rotation deviation from the reference
  double init_spread_mm = 0.0;                     ///< median translation deviation
  // The joint solution (step 3).
  lm_stop stop = lm_stop::bad_start;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;     ///< px^2, all dots of both cameras
  double s2 = 0.0;                                 ///< variance factor, px^2 per residual
  int free_parameters = 0;
  double baseline_mm = 0.0;                        ///< |t|: the distance between the camera centres
  double baseline_sigma_mm = 0.0;
  double rotation_sigma_rad = 0.0;                 ///< sqrt(trace) of the rotation vector's covariance
  /// Covariance of the global parameters (stereo_param order), board poses marginalised;
  /// fixed or undetermined parameters have zero rows.
  Eigen::Matrix<double, stereo_param::count, stereo_param::count> covariance =
      Eigen::Matrix<double, stereo_param::count, stereo_param::count>::Zero();
  Eigen::Matrix<double, 6, 1> pose_sigma = Eigen::Matrix<double, 6, 1>::Zero();  ///< r (rad), t (mm)
  std::uint64_t ill_determined = 0;                ///< bits of stereo_param
  pose board_to_left[MaxPoses] = {};               ///< the refined board poses (left frame)
};

namespace detail {

inline camera_intrinsics intrinsics_of(const Eigen::Matrix<double, 9, 1>& k) noexcept {
  return camera_intrinsics{k(0), k(1), k(2), k(3), k(4), k(5), k(6), k(7), k(8)};
}

/// The mask of two_step_param bits fixed by a set of free distortion terms.
inline std::uint32_t fixed_intrinsics(std::uint8_t terms) noexcept {
  std::uint32_t m = 0;
  for (int q = 0; q < distortion_term::count; ++q)
    if (((terms >> q) & 1u) == 0) m |= 1u << (two_step_param::k1 + q);
  return m;
}

/// Step 1 for one camera: Zhang + two_step's camera solver with the distortion choice over its
/// `n` views. Fills k, its fixed mask and scales, the poses and the camera's report part.
template <std::size_t MaxPoses>
inline calib_issue stereo_camera_stage(const dot_grid_board& board, const board_pose_view* views, std::size_t n,
                                       const stereo_calib_options& opt, Eigen::Matrix<double, 9, 1>& k,
                                       Eigen::Matrix<double, 9, 1>& k_scale, std::uint32_t& k_fixed, pose* board_to_cam,
                                       stereo_camera_report& rep, std::size_t& bad_view) noexcept {
  Eigen::Matrix3d H[MaxPoses];
  for (std::size_t p = 0; p < n; ++p) {
    const board_pose_view& v = views[p];
    const result<Eigen::Matrix3d> h = fit_homography_fn(v.dot_count, [&](std::size_t i) {
      return point_pair{v.dots[i].col * board.pitch_mm, v.dots[i].row * board.pitch_mm, v.dots[i].u_px, v.dots[i].v_px};
    });
    if (!h) { bad_view = p; return calib_issue::init_failed; }
    H[p] = *h;
  }
  const result<camera_intrinsics> k0 = zhang_intrinsics(H, n);
  if (!k0) return k0.error() == status::invalid_argument ? calib_issue::parallel_poses : calib_issue::init_failed;
  two_step_camera_solver<MaxPoses> sol;
  sol.board = &board;
  sol.poses = views;
  sol.pose_count = n;
  sol.k << k0->fx_px, k0->fy_px, k0->cx_px, k0->cy_px, 0.0, 0.0, 0.0, 0.0, 0.0;
  const double f0 = std::fmax(1.0, 0.5 * (std::fabs(k0->fx_px) + std::fabs(k0->fy_px)));
  double rmax = 1e-3;  // the field the dots reach, for the distortion terms' step scales
  for (std::size_t p = 0; p < n; ++p)
    for (std::size_t i = 0; i < views[p].dot_count; ++i)
      rmax = std::fmax(rmax, std::hypot((views[p].dots[i].u_px - k0->cx_px) / k0->fx_px,
                                        (views[p].dots[i].v_px - k0->cy_px) / k0->fy_px));
  const double r2 = rmax * rmax;
  sol.k_scale << f0, f0, f0, f0, 1.0 / r2, 1.0 / (r2 * r2), 1.0 / (r2 * r2 * r2), 1.0 / rmax, 1.0 / rmax;
  for (std::size_t p = 0; p < n; ++p) {
    const result<pose> ps = pose_from_homography(H[p], *k0);
    if (!ps) { bad_view = p; return calib_issue::init_failed; }
    sol.x[p] = pose_to_vector(*ps);
    sol.t_scale[p] = std::fmax(1.0, ps->t_mm.norm());
  }
  std::uint8_t terms = distortion_terms(opt.distortion);
  rep.distortion = distortion_selection{};
  rep.distortion.model = opt.distortion;
  rep.distortion.min_significance = opt.min_significance;
  for (int q = 0; q < distortion_term::count; ++q)
    rep.distortion.state[q] = ((terms >> q) & 1u) ? distortion_term_state::estimated : distortion_term_state::not_in_model;
  rep.mono_iterations = 0;
  for (;;) {
    sol.k_fixed = fixed_intrinsics(terms);
    lm_stop stop = lm_stop::bad_start;
    int its = 0;
    double cost = 0.0;
    std::size_t m = 0;
    const status s = sol.run(opt.lm, stop, its, cost, m);
    rep.mono_iterations += its;
    if (s != status::ok) return calib_issue::refinement_failed;
    rep.mono_rms_px = std::sqrt(cost / static_cast<double>(m / 2 > 0 ? m / 2 : 1));
    Eigen::Matrix<double, 9, 9> S;
    if (!sol.reduced_normal(S)) return calib_issue::refinement_failed;
    int nfix = 0;
    std::uint64_t free_mask = 0;
    for (int j = 0; j < 9; ++j) {
      if ((sol.k_fixed >> j) & 1u) ++nfix;
      else free_mask |= std::uint64_t{1} << j;
    }
    const std::size_t nfree = static_cast<std::size_t>(9 - nfix) + 6 * n;
    const double s2 = m > nfree ? cost / static_cast<double>(m - nfree) : 0.0;
    const covariance_summary<9> cov = analyse_normal<9>(S, free_mask, s2, opt.lm.min_relative_eigenvalue);
    double val[distortion_term::count], sig[distortion_term::count];
    for (int q = 0; q < distortion_term::count; ++q) { val[q] = sol.k(4 + q); sig[q] = cov.sigma(4 + q); }
    const int q = select_distortion_step(rep.distortion, terms, val, sig);
    if (q < 0) break;
    sol.k(4 + q) = 0.0;
  }
  k = sol.k;
  k_scale = sol.k_scale;
  k_fixed = sol.k_fixed;
  for (std::size_t p = 0; p < n; ++p) {
    board_to_cam[p].R = rotation_from_vector(sol.x[p].template head<3>());
    board_to_cam[p].t_mm = sol.x[p].template tail<3>();
  }
  return calib_issue::none;
}

/// The rotation angle of R (rad).
inline double rotation_angle(const Eigen::Matrix3d& R) noexcept {
  return std::acos(std::fmax(-1.0, std::fmin(1.0, 0.5 * (R.trace() - 1.0))));
}

/// In place: the median of v[0..n) (n >= 1; v is reordered; insertion sort, n is small).
inline double median_of(double* v, std::size_t n) noexcept {
  for (std::size_t i = 1; i < n; ++i)
    for (std::size_t j = i; j > 0 && v[j - 1] > v[j]; --j) {
      const double t = v[j];
      v[j] = v[j - 1];
      v[j - 1] = t;
    }
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Step 2: the robust start of right_from_left from n candidates (see the header comment);
/// identity and 0 inliers for n = 0 or n > MaxPoses.
template <std::size_t MaxPoses>
inline pose robust_relative_pose(const pose* cand, std::size_t n, std::size_t& inliers, double& spread_rad,
                                 double& spread_mm) noexcept {
  inliers = 0;
  spread_rad = spread_mm = 0.0;
  if (n == 0 || n > MaxPoses) return pose{};
  double scale_mm = 0.0;
  for (std::size_t i = 0; i < n; ++i) scale_mm += cand[i].t_mm.norm() / static_cast<double>(n);
  std::size_t best = 0;
  double best_score = HUGE_VAL;
  for (std::size_t i = 0; i < n; ++i) {
    double score = 0.0;
    for (std::size_t j = 0; j < n; ++j)
      score += rotation_angle(cand[i].R * cand[j].R.transpose()) * scale_mm + (cand[i].t_mm - cand[j].t_mm).norm();
    if (score < best_score) { best_score = score; best = i; }
  }
  double da[MaxPoses] = {}, dt[MaxPoses] = {}, sa[MaxPoses] = {}, st[MaxPoses] = {};
  for (std::size_t j = 0; j < n; ++j) {
    sa[j] = da[j] = rotation_angle(cand[best].R * cand[j].R.transpose());
    st[j] = dt[j] = (cand[best].t_mm - cand[j].t_mm).norm();
  }
  spread_rad = median_of(sa, n);
  spread_mm = median_of(st, n);
  // A floor keeps equal candidates (noise-free data) from excluding each other.
  const double lim_rad = std::fmax(3.0 * spread_rad, 1e-9), lim_mm = std::fmax(3.0 * spread_mm, 1e-9 * scale_mm);
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < n; ++j) {
    if (j != best && (da[j] > lim_rad || dt[j] > lim_mm)) continue;
    sum += cand[j].R;
    tsum += cand[j].t_mm;
    ++inliers;
  }
  pose out;
  out.R = nearest_rotation(sum);
  out.t_mm = tsum / static_cast<double>(inliers);
  return out;
}

/// Step 3: the joint block LM (see the header comment). Global vector g: stereo_param order.
template <std::size_t MaxPoses>
struct stereo_joint_solver {
  static constexpr int NG = stereo_param::count;
  using vecg = Eigen::Matrix<double, NG, 1>;
  using matg = Eigen::Matrix<double, NG, NG>;
  using vec6 = Eigen::Matrix<double, 6, 1>;
  using mat6 = Eigen::Matrix<double, 6, 6>;
  using matg6 = Eigen::Matrix<double, NG, 6>;
  const dot_grid_board* board = nullptr;
  const stereo_pose_view* poses = nullptr;
  std::size_t pose_count = 0;
  vecg g = vecg::Zero();
  vec6 x[MaxPoses];
  vecg g_scale = vecg::Ones();
  double t_scale[MaxPoses] = {};
  std::uint32_t g_fixed = 0;  ///< bits of stereo_param held fixed
  matg U;
  mat6 V[MaxPoses];
  matg6 W[MaxPoses];
  vecg gg;
  vec6 gp[MaxPoses];

  /// The board -> right pose of board pose x (board -> left) under g's relative pose.
  static void right_pose(const vecg& gv, const vec6& xp, Eigen::Matrix3d& R, Eigen::Vector3d& t) noexcept {
    const Eigen::Matrix3d Rr = rotation_from_vector(gv.template segment<3>(stereo_param::rx));
    R = Rr * rotation_from_vector(xp.template head<3>());
    t = Rr * xp.template tail<3>() + gv.template segment<3>(stereo_param::tx);
  }
  /// Sum of squared residuals (px^2) of one camera's dots under pose (R, t); false: undefined.
  bool add_cost(const camera_intrinsics& cam, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const board_dot* d,
                std::size_t n, double& c, std::size_t& cnt) const noexcept {
    Eigen::Vector2d xn;
    for (std::size_t i = 0; i < n; ++i) {
      if (!circle_centre_normalized(R, t, d[i].col * board->pitch_mm, d[i].row * board->pitch_mm, 0.5 * board->dot_diameter_mm, xn))
        return false;
      c += (normalized_to_pixel(cam, xn) - Eigen::Vector2d(d[i].u_px, d[i].v_px)).squaredNorm();
      cnt += 2;
    }
    return true;
  }
  double cost(const vecg& gv, const vec6* xx, std::size_t* m) const noexcept {
    const camera_intrinsics cl = intrinsics_of(gv.template segment<9>(stereo_param::left));
    const camera_intrinsics cr = intrinsics_of(gv.template segment<9>(stereo_param::right));
    double c = 0.0;
    std::size_t cnt = 0;
    for (std::size_t p = 0; p < pose_count; ++p) {
      const Eigen::Matrix3d R = rotation_from_vector(xx[p].template head<3>());
      if (!add_cost(cl, R, xx[p].template tail<3>(), poses[p].left, poses[p].left_count, c, cnt))
        return std::numeric_limits<double>::infinity();
      if (poses[p].right_count == 0) continue;
      Eigen::Matrix3d Rc;
      Eigen::Vector3d tc;
      right_pose(gv, xx[p], Rc, tc);
      if (!add_cost(cr, Rc, tc, poses[p].right, poses[p].right_count, c, cnt)) return std::numeric_limits<double>::infinity();
    }
    if (m) *m = cnt;
    return std::isfinite(c) ? c : std::numeric_limits<double>::infinity();
  }
  /// The normal equations at (g, x), analytic derivatives; fixed parameters get no column.
  bool normal() noexcept {
    U.setZero();
    gg.setZero();
    const camera_intrinsics cl = intrinsics_of(g.template segment<9>(stereo_param::left));
    const camera_intrinsics cr = intrinsics_of(g.template segment<9>(stereo_param::right));
    Eigen::Matrix3d Rr, dRr[3];
    rotation_with_derivatives(g.template segment<3>(stereo_param::rx), Rr, dRr);
    const Eigen::Vector3d tr = g.template segment<3>(stereo_param::tx);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, reprojection_column::count> J, JB;
    Eigen::Matrix<double, 2, NG> Jg;
    Eigen::Matrix<double, 2, 6> Jp;
    const auto accumulate = [&](std::size_t p, const Eigen::Vector2d& e) noexcept {
      for (int j = 0; j < NG; ++j)
        if ((g_fixed >> j) & 1u) Jg.col(j).setZero();
      U.noalias() += Jg.transpose() * Jg;
      V[p].noalias() += Jp.transpose() * Jp;
      W[p].noalias() += Jg.transpose() * Jp;
      gg.noalias() += Jg.transpose() * e;
      gp[p].noalias() += Jp.transpose() * e;
    };
    for (std::size_t p = 0; p < pose_count; ++p) {
      V[p].setZero();
      W[p].setZero();
      gp[p].setZero();
      pose_with_derivatives pl;
      pl.set(x[p].template head<3>(), x[p].template tail<3>());
      const stereo_pose_view& v = poses[p];
      for (std::size_t i = 0; i < v.left_count; ++i) {
        const board_dot& d = v.left[i];
        if (!dot_image(cl, pl, d.col * board->pitch_mm, d.row * board->pitch_mm, 0.0, 0.5 * board->dot_diameter_mm, uv, J))
          return false;
        Jg.setZero();
        Jg.template block<2, 9>(0, stereo_param::left) = J.template leftCols<9>();
        Jp = J.template rightCols<6>();
        accumulate(p, uv - Eigen::Vector2d(d.u_px, d.v_px));
      }
      if (v.right_count == 0) continue;
      // Right: R_c = R_r R_p, t_c = R_r t_p + t_r. dot_image differentiates through dR[k]:
      // once with dR = dR_r[k] R_p (the relative rotation), once with R_r dR_p[k] (the pose's);
      // its translation columns are d uv / d t_c, and d t_c = dR_r[k] t_p, d t_c / d t_p = R_r.
      pose_with_derivatives pa, pb;
      pa.R = pb.R = Rr * pl.R;
      pa.t_mm = pb.t_mm = Rr * pl.t_mm + tr;
      for (int k = 0; k < 3; ++k) {
        pa.dR[k] = dRr[k] * pl.R;
        pb.dR[k] = Rr * pl.dR[k];
      }
      for (std::size_t i = 0; i < v.right_count; ++i) {
        const board_dot& d = v.right[i];
        const double x0 = d.col * board->pitch_mm, y0 = d.row * board->pitch_mm, rad = 0.5 * board->dot_diameter_mm;
        if (!dot_image(cr, pa, x0, y0, 0.0, rad, uv, J) || !dot_image(cr, pb, x0, y0, 0.0, rad, uv, JB)) return false;
        const Eigen::Matrix<double, 2, 3> Jt = J.template block<2, 3>(0, reprojection_column::tx);
        Jg.setZero();
        Jg.template block<2, 9>(0, stereo_param::right) = J.template leftCols<9>();
        for (int k = 0; k < 3; ++k)
          Jg.col(stereo_param::rx + k) = J.col(reprojection_column::rx + k) + Jt * (dRr[k] * pl.t_mm);
        Jg.template block<2, 3>(0, stereo_param::tx) = Jt;
        Jp.template leftCols<3>() = JB.template block<2, 3>(0, reprojection_column::rx);
        Jp.template rightCols<3>() = Jt * Rr;
        accumulate(p, uv - Eigen::Vector2d(d.u_px, d.v_px));
      }
    }
    return U.allFinite() && gg.allFinite();
  }
  /// The damped step (Marquardt, equilibrated solves as two_step's solver); false: singular.
  bool step(double lambda, vecg& dg, vec6* dx) const noexcept {
    matg S = U;
    vecg r = -gg;
    for (int j = 0; j < NG; ++j) S(j, j) *= 1.0 + lambda;
    mat6 Vinv[MaxPoses];
    for (std::size_t p = 0; p < pose_count; ++p) {
      mat6 Vd = V[p];
      for (int j = 0; j < 6; ++j) Vd(j, j) *= 1.0 + lambda;
      if (!equilibrated_inverse<6>(Vd, Vinv[p])) return false;
      const matg6 WV = W[p] * Vinv[p];
      S.noalias() -= WV * W[p].transpose();
      r.noalias() += WV * gp[p];
    }
    for (int j = 0; j < NG; ++j)
      if ((g_fixed >> j) & 1u) { S.row(j).setZero(); S.col(j).setZero(); r(j) = 0.0; }
    if (!equilibrated_solve<NG>(S, r, dg)) return false;
    for (std::size_t p = 0; p < pose_count; ++p) {
      dx[p] = Vinv[p] * (-gp[p] - W[p].transpose() * dg);
      if (!dx[p].allFinite()) return false;
    }
    return true;
  }
  /// U - sum W V^-1 W^T: its inverse is the global parameters' covariance up to s2.
  bool reduced_normal(matg& S) const noexcept {
    S = U;
    for (std::size_t p = 0; p < pose_count; ++p) {
      mat6 Vinv;
      if (!equilibrated_inverse<6>(V[p], Vinv)) return false;
      S.noalias() -= W[p] * Vinv * W[p].transpose();
    }
    for (int j = 0; j < NG; ++j)
      if ((g_fixed >> j) & 1u) { S.row(j).setZero(); S.col(j).setZero(); }
    return S.allFinite();
  }
  /// LM as two_step_camera_solver::run.
  status run(const lm_options& opt, lm_stop& reason, int& iterations, double& initial_cost, double& final_cost,
             std::size_t& m) noexcept {
    iterations = 0;
    double c = cost(g, x, &m);
    initial_cost = c;
    if (!std::isfinite(c) || !normal()) { reason = lm_stop::bad_start; return status::invalid_argument; }
    double lambda = opt.lambda_initial;
    reason = lm_stop::max_iterations;
    vecg dg;
    vec6 dx[MaxPoses];
    vec6 xt[MaxPoses];
    while (iterations < opt.max_iterations) {
      if (c <= 1e-300) { reason = lm_stop::zero_cost; break; }
      ++iterations;
      if (!step(lambda, dg, dx)) {
        lambda *= opt.lambda_up;
        if (lambda > opt.lambda_max) { reason = lm_stop::singular; break; }
        continue;
      }
      const vecg gt = g + dg;
      double s2 = dg.cwiseQuotient(g_scale).squaredNorm(), n2 = g.cwiseQuotient(g_scale).squaredNorm();
      for (std::size_t p = 0; p < pose_count; ++p) {
        xt[p] = x[p] + dx[p];
        for (int j = 0; j < 6; ++j) {
          const double sc = j < 3 ? 1.0 : t_scale[p];
          s2 += (dx[p](j) / sc) * (dx[p](j) / sc);
          n2 += (x[p](j) / sc) * (x[p](j) / sc);
        }
      }
      const double ct = cost(gt, xt, nullptr);
      if (ct < c) {
        const double rel_step = std::sqrt(s2) / (std::sqrt(n2) + opt.step_tolerance);
        const double rel_dec = (c - ct) / c;
        g = gt;
        for (std::size_t p = 0; p < pose_count; ++p) x[p] = xt[p];
        c = ct;
        lambda = std::fmax(opt.lambda_min, lambda * opt.lambda_down);
        if (!normal()) { reason = lm_stop::singular; break; }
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

}  // namespace detail

/// Calibrates a pair of cameras from `pose_count` board poses (<= MaxPoses), each seen by one
/// or both cameras (see stereo_pose_view), the images `left_width_px` x `left_height_px` and
/// `right_width_px` x `right_height_px`. Returns ok and fills `out` (world frame = the left
/// camera's; X_right = R X_left + t) and `report`; on failure `out` is unchanged and
/// report.issue says why:
///  - invalid_argument: bad_board; bad_image_size; too_few_steps (a camera with fewer than
///    opt.min_poses_per_camera views [report.bad_camera], or fewer than opt.min_common_poses
///    poses seen by both); too_few_dots, dot_out_of_board, collinear_dots [bad_pose,
///    bad_camera: a view with 0 < dots < min_dots_per_view, a dot off the board, or dots on one
///    line]; parallel_poses (a camera's views leave Zhang's system singular);
///  - too_large: too_many_steps (pose_count > MaxPoses);
///  - numeric_failure: init_failed, refinement_failed (a camera's stage [bad_camera] or the
///    joint LM did not converge, or a board pose is not determined at the solution).
template <std::size_t MaxPoses = 32>
inline status stereo_calibrate(const dot_grid_board& board, const stereo_pose_view* poses, std::size_t pose_count,
                               std::int32_t left_width_px, std::int32_t left_height_px, std::int32_t right_width_px,
                               std::int32_t right_height_px, stereo::stereo_rig& out, stereo_calib_report<MaxPoses>& report,
                               const stereo_calib_options& opt = stereo_calib_options{}) noexcept {
  static_assert(MaxPoses >= 3, "stereo_calibrate needs room for at least 3 board poses.");
  report = stereo_calib_report<MaxPoses>{};
  const auto fail = [&](calib_issue i, status s) { report.issue = i; return s; };
  if (board.rows < 2 || board.cols < 2 || !(board.pitch_mm > 0.0)) return fail(calib_issue::bad_board, status::invalid_argument);
  if (left_width_px <= 0 || left_height_px <= 0 || right_width_px <= 0 || right_height_px <= 0)
    return fail(calib_issue::bad_image_size, status::invalid_argument);
  if (poses == nullptr) return fail(calib_issue::too_few_steps, status::invalid_argument);
  if (pose_count > MaxPoses) return fail(calib_issue::too_many_steps, status::too_large);
  const std::size_t min_dots = opt.min_dots_per_view < 4 ? 4 : opt.min_dots_per_view;
  // Validate every view; collect each camera's views.
  board_pose_view views[2][MaxPoses];
  std::size_t index[2][MaxPoses];  // view -> pose
  std::size_t nv[2] = {0, 0};
  for (std::size_t p = 0; p < pose_count; ++p) {
    int seen = 0;
    for (int c = 0; c < 2; ++c) {
      const board_dot* d = c == 0 ? poses[p].left : poses[p].right;
      const std::size_t n = c == 0 ? poses[p].left_count : poses[p].right_count;
      if (d == nullptr || n == 0) continue;
      report.bad_pose = p;
      report.bad_camera = static_cast<stereo_camera>(c);
      if (n < min_dots) return fail(calib_issue::too_few_dots, status::invalid_argument);
      if (!detail::dots_in_board(board, d, n)) return fail(calib_issue::dot_out_of_board, status::invalid_argument);
      if (!detail::dots_span_board(d, n)) return fail(calib_issue::collinear_dots, status::invalid_argument);
      views[c][nv[c]] = board_pose_view{d, n, nullptr, 0};
      index[c][nv[c]++] = p;
      report.camera[c].dots += n;
      ++seen;
    }
    if (seen == 2) ++report.common_poses;
  }
  report.bad_pose = 0;
  report.pose_count = pose_count;
  const std::size_t min_views = opt.min_poses_per_camera < 3 ? 3 : opt.min_poses_per_camera;
  for (int c = 0; c < 2; ++c) {
    report.camera[c].views = nv[c];
    if (nv[c] < min_views) {
      report.bad_camera = static_cast<stereo_camera>(c);
      return fail(calib_issue::too_few_steps, status::invalid_argument);
    }
  }
  if (report.common_poses < (opt.min_common_poses < 1 ? 1 : opt.min_common_poses))
    return fail(calib_issue::too_few_steps, status::invalid_argument);

  // 1. Each camera alone.
  detail::stereo_joint_solver<MaxPoses> sol;
  sol.board = &board;
  sol.poses = poses;
  sol.pose_count = pose_count;
  pose cam_pose[2][MaxPoses];
  for (int c = 0; c < 2; ++c) {
    Eigen::Matrix<double, 9, 1> k, ks;
    std::uint32_t fixed = 0;
    std::size_t bad = 0;
    const calib_issue i = detail::stereo_camera_stage<MaxPoses>(board, views[c], nv[c], opt, k, ks, fixed, cam_pose[c],
                                                                report.camera[c], bad);
    if (i != calib_issue::none) {
      report.bad_camera = static_cast<stereo_camera>(c);
      report.bad_pose = index[c][bad];
      return fail(i, i == calib_issue::parallel_poses ? status::invalid_argument : status::numeric_failure);
    }
    const int base = c == 0 ? stereo_param::left : stereo_param::right;
    sol.g.template segment<9>(base) = k;
    sol.g_scale.template segment<9>(base) = ks;
    sol.g_fixed |= fixed << base;
  }

  // 2. The relative pose from the poses both saw, and every board pose in the left frame.
  {
    pose cand[MaxPoses];
    std::size_t nc = 0;
    std::size_t view_of[2][MaxPoses];
    for (int c = 0; c < 2; ++c)
      for (std::size_t p = 0; p < pose_count; ++p) view_of[c][p] = MaxPoses;
    for (int c = 0; c < 2; ++c)
      for (std::size_t v = 0; v < nv[c]; ++v) view_of[c][index[c][v]] = v;
    for (std::size_t p = 0; p < pose_count; ++p) {
      if (view_of[0][p] == MaxPoses || view_of[1][p] == MaxPoses) continue;
      const pose& A = cam_pose[0][view_of[0][p]];
      const pose& B = cam_pose[1][view_of[1][p]];
      cand[nc].R = B.R * A.R.transpose();
      cand[nc].t_mm = B.t_mm - cand[nc].R * A.t_mm;
      ++nc;
    }
    const pose rel = detail::robust_relative_pose<MaxPoses>(cand, nc, report.init_inliers, report.init_spread_rad,
                                                            report.init_spread_mm);
    sol.g.template segment<3>(stereo_param::rx) = vector_from_rotation(rel.R);
    sol.g.template segment<3>(stereo_param::tx) = rel.t_mm;
    const double tn = std::fmax(1.0, rel.t_mm.norm());
    sol.g_scale.template segment<3>(stereo_param::rx).setOnes();
    sol.g_scale.template segment<3>(stereo_param::tx).setConstant(tn);
    for (std::size_t p = 0; p < pose_count; ++p) {
      pose A;
      if (view_of[0][p] != MaxPoses) {
        A = cam_pose[0][view_of[0][p]];
      } else {  // seen by the right camera only: board -> left = rel^-1 * (board -> right)
        const pose& B = cam_pose[1][view_of[1][p]];
        A.R = rel.R.transpose() * B.R;
        A.t_mm = rel.R.transpose() * (B.t_mm - rel.t_mm);
      }
      sol.x[p] = detail::pose_to_vector(A);
      sol.t_scale[p] = std::fmax(1.0, A.t_mm.norm());
    }
  }

  // 3. The joint refinement.
  std::size_t m = 0;
  const status s = sol.run(opt.lm, report.stop, report.iterations, report.initial_cost, report.final_cost, m);
  if (s != status::ok) return fail(calib_issue::refinement_failed, status::numeric_failure);
  Eigen::Matrix<double, stereo_param::count, stereo_param::count> S;
  if (!sol.reduced_normal(S)) return fail(calib_issue::refinement_failed, status::numeric_failure);
  std::uint64_t free_mask = 0;
  int nfree_g = 0;
  for (int j = 0; j < stereo_param::count; ++j)
    if (((sol.g_fixed >> j) & 1u) == 0) { free_mask |= std::uint64_t{1} << j; ++nfree_g; }
  report.free_parameters = nfree_g + 6 * static_cast<int>(pose_count);
  const std::size_t nfree = static_cast<std::size_t>(report.free_parameters);
  report.s2 = m > nfree ? report.final_cost / static_cast<double>(m - nfree) : 0.0;
  const covariance_summary<stereo_param::count> cov =
      analyse_normal<stereo_param::count>(S, free_mask, report.s2, opt.lm.min_relative_eigenvalue);
  report.covariance = cov.covariance;
  report.ill_determined = cov.ill_determined_mask;
  for (int c = 0; c < 2; ++c)
    for (int j = 0; j < two_step_param::count; ++j) report.camera[c].sigma(j) = cov.sigma((c == 0 ? stereo_param::left : stereo_param::right) + j);
  for (int j = 0; j < 6; ++j) report.pose_sigma(j) = cov.sigma(stereo_param::rx + j);
  const Eigen::Vector3d t = sol.g.template segment<3>(stereo_param::tx);
  report.baseline_mm = t.norm();
  {
    const Eigen::Vector3d u = t / (report.baseline_mm > 0.0 ? report.baseline_mm : 1.0);
    const Eigen::Matrix3d Ct = cov.covariance.template block<3, 3>(stereo_param::tx, stereo_param::tx);
    report.baseline_sigma_mm = std::sqrt(std::fmax(0.0, u.dot(Ct * u)));
    report.rotation_sigma_rad =
        std::sqrt(std::fmax(0.0, cov.covariance.template block<3, 3>(stereo_param::rx, stereo_param::rx).trace()));
  }
  // Per camera residuals at the solution.
  {
    const camera_intrinsics cam[2] = {detail::intrinsics_of(sol.g.template segment<9>(stereo_param::left)),
                                      detail::intrinsics_of(sol.g.template segment<9>(stereo_param::right))};
    double sum[2] = {0.0, 0.0};
    for (std::size_t p = 0; p < pose_count; ++p) {
      report.board_to_left[p].R = rotation_from_vector(sol.x[p].template head<3>());
      report.board_to_left[p].t_mm = sol.x[p].template tail<3>();
      for (int c = 0; c < 2; ++c) {
        Eigen::Matrix3d R = report.board_to_left[p].R;
        Eigen::Vector3d tp = report.board_to_left[p].t_mm;
        if (c == 1) sol.right_pose(sol.g, sol.x[p], R, tp);
        const board_dot* d = c == 0 ? poses[p].left : poses[p].right;
        const std::size_t n = c == 0 ? poses[p].left_count : poses[p].right_count;
        Eigen::Vector2d xn;
        for (std::size_t i = 0; i < n && d != nullptr; ++i) {
          if (!circle_centre_normalized(R, tp, d[i].col * board.pitch_mm, d[i].row * board.pitch_mm, 0.5 * board.dot_diameter_mm, xn))
            continue;
          const double e = (normalized_to_pixel(cam[c], xn) - Eigen::Vector2d(d[i].u_px, d[i].v_px)).norm();
          sum[c] += e * e;
          if (e > report.camera[c].reprojection_max_px) { report.camera[c].reprojection_max_px = e; report.camera[c].worst_pose = p; }
        }
      }
    }
    for (int c = 0; c < 2; ++c)
      report.camera[c].reprojection_rms_px = std::sqrt(sum[c] / static_cast<double>(report.camera[c].dots));
    out.left.camera = cam[0];
    out.right.camera = cam[1];
  }
  out.left.width_px = left_width_px;
  out.left.height_px = left_height_px;
  out.right.width_px = right_width_px;
  out.right.height_px = right_height_px;
  out.right_from_left.R = rotation_from_vector(sol.g.template segment<3>(stereo_param::rx));
  out.right_from_left.t_mm = t;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_STEREO_CALIBRATE_HPP
