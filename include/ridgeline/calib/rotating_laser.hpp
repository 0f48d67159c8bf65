// ridgeline: calibration of a rotating laser plane (sweep::rotating_laser) from board frames
// (seed section 3.1, the laser plane calibration, extended to a plane that turns about an axis).
//
// Data: a dot board (calib/board_detect.hpp) at two or more poses in front of a calibrated
// camera; at each pose the laser sweeps with the same angle schedule, frame n at the same
// angle in every pose. Each pose's board plane comes from its dots (two_step_board_pose); each
// frame's laser centres on the board, intersected with that board plane
// (sweep/triangulate.hpp), are 3-D points of frame n's laser plane: board_points().
//
// The estimate (rotating_laser_calibrate):
//   1. per frame, a plane fit (calib/laser_plane.hpp, plane_accumulator) where two or more poses
//      see the frame (one pose gives a line only);
//   2. the axis as the common line of those planes: its direction the eigenvector of the
//      smallest eigenvalue of sum n n^T (perpendicular to every normal), its point the least
//      squares solution of n_f . P = d_f with P . k = 0 relative to the planes' centroid;
//   3. each frame's angle about the axis from the first plane's normal (the reference), and
//      angle0 + n step by a line fit over the frame numbers;
//   4. a joint Levenberg-Marquardt (calib/lm.hpp) of the rotating model over all points, the
//      residual the signed point-plane distance n(angle0 + n step) . (X - P), mm. Parameters:
//      the axis direction (2, a rotation of the initial axis frame), the axis point (2, across
//      the axis), angle0 and step. With angles per_frame (an encoder's, not uniform) the angles
//      are free per frame and a Schur-complement LM (the same damping as lm.hpp) solves the
//      4 axis parameters with one angle per frame.
// normal_at_zero is the initial reference normal carried along by the axis rotation; with it
// fixed, angle0 is what is estimated (the two are one degree of freedom).
//
// Doubles and fixed-size Eigen only; the per-frame tables are MaxFrames long (template): about
// 300 bytes of stack per frame of capacity in rotating_laser_calibrate (75 KB at 256), and
// 25 bytes per frame in the report (keep it static or in a longer-lived object). Points of
// frames that only one pose sees are not used (their plane is not known to the fit).
#ifndef RIDGELINE_CALIB_ROTATING_LASER_HPP
#define RIDGELINE_CALIB_ROTATING_LASER_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/laser_plane.hpp"
#include "ridgeline/calib/lm.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/sym_solve.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sweep/board_line.hpp"
#include "ridgeline/sweep/triangulate.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline {
namespace calib {

/// One laser point on a board: camera frame, mm, on the board plane of pose `pose`, lit by
/// frame `frame` of the sweep.
struct laser_board_point {
  std::int32_t frame = 0;
  std::int32_t pose = 0;
  double x_mm[3] = {0.0, 0.0, 0.0};
};

/// The board plane of a board pose (board frame -> camera), in the camera frame: the board's
/// z = 0 plane, n = R e_z, d = n . t.
inline sweep::frame_plane board_plane_of_pose(const pose& board_to_camera) noexcept {
  sweep::frame_plane p;
  for (int i = 0; i < 3; ++i) p.n[i] = board_to_camera.R(i, 2);
  p.d_mm = board_to_camera.R.col(2).dot(board_to_camera.t_mm);
  return p;
}

/// Intersects the rays of `n` laser centres (distorted pixels) of frame `frame` at pose `pose`
/// with that pose's board plane and appends the points to out[*count ..) (at most capacity).
/// Returns the number appended; centres whose triangulation fails (sweep::triangulation_status)
/// are skipped and counted in *failed (may be null). When out is full the rest is dropped and
/// counted in *dropped (may be null).
inline std::size_t board_points(const camera_intrinsics& cam, const pose& board_to_camera, std::int32_t pose_index,
                                std::int32_t frame, const image_point* centres, std::size_t n,
                                laser_board_point* out, std::size_t capacity, std::size_t* count,
                                std::size_t* failed = nullptr, std::size_t* dropped = nullptr) noexcept {
  if (centres == nullptr || out == nullptr || count == nullptr) return 0;
  const sweep::frame_plane board = board_plane_of_pose(board_to_camera);
  std::size_t added = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const sweep::triangulated_point t = sweep::triangulate_px(cam, board, centres[i].u_px, centres[i].v_px);
    if (!t.ok()) { if (failed) ++*failed; continue; }
    if (*count >= capacity) { if (dropped) ++*dropped; continue; }
    laser_board_point& p = out[(*count)++];
    p.frame = frame;
    p.pose = pose_index;
    p.x_mm[0] = t.x_mm; p.x_mm[1] = t.y_mm; p.x_mm[2] = t.z_mm;
    ++added;
  }
  return added;
}

/// What board_points_from_profile did with one frame's profile.
struct profile_points_report {
  std::size_t centres = 0;   ///< valid stripe centres in the profile
  std::size_t outliers = 0;  ///< dropped by the board line fit (seed section 3.1)
  std::size_t failed = 0;    ///< triangulation failures (undistortion, ray parallel to the board)
  std::size_t dropped = 0;   ///< no room left in `out`
  sweep::board_line_fit line{};  ///< the line fit (status invalid_argument when not run)
};

/// One frame's extracted profile (points[i] the centre of line i, frame_extractor's output,
/// `count` lines, along `axis`) at pose `pose_index` -> board points: with `fit_line`, the
/// board line of seed section 3.1 (sweep/board_line.hpp) is fitted first, its outliers are
/// dropped and the inliers are replaced by their projections onto the line; then each centre's
/// ray meets the board plane (board_points). A profile with fewer than line_opt.min_points
/// centres, or whose line fit fails, adds nothing. Returns the number of points appended.
template <std::size_t MaxPoints = 2048>
inline std::size_t board_points_from_profile(const camera_intrinsics& cam, const pose& board_to_camera,
                                             std::int32_t pose_index, std::int32_t frame, stripe_axis axis,
                                             const stripe_point* points, std::size_t count, bool fit_line,
                                             laser_board_point* out, std::size_t capacity, std::size_t* out_count,
                                             profile_points_report* report = nullptr,
                                             const sweep::board_line_options& line_opt = sweep::board_line_options{}) noexcept {
  profile_points_report rep;
  if (points == nullptr || out == nullptr || out_count == nullptr || count > MaxPoints) {
    if (report) *report = rep;
    return 0;
  }
  image_point c[MaxPoints];
  std::size_t n = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (!points[i].valid()) continue;
    sweep::stripe_pixel(axis, static_cast<std::int32_t>(i), points[i], c[n].u_px, c[n].v_px);
    ++n;
  }
  rep.centres = n;
  std::size_t added = 0;
  if (n >= line_opt.min_points) {
    if (fit_line) {
      std::uint8_t outl[MaxPoints];
      sweep::board_line_options lo = line_opt;
      lo.project = true;
      rep.line = sweep::fit_board_line<MaxPoints>(cam, c, n, nullptr, nullptr, outl, lo);
      if (rep.line.ok()) {
        std::size_t k = 0;
        for (std::size_t i = 0; i < n; ++i)
          if (!outl[i]) c[k++] = c[i];
        rep.outliers = n - k;
        added = board_points(cam, board_to_camera, pose_index, frame, c, k, out, capacity, out_count, &rep.failed,
                             &rep.dropped);
      }
    } else {
      added = board_points(cam, board_to_camera, pose_index, frame, c, n, out, capacity, out_count, &rep.failed,
                           &rep.dropped);
    }
  }
  if (report) *report = rep;
  return added;
}

/// How the angles of the frames are modelled.
enum class laser_angles : std::uint8_t {
  uniform = 0,  ///< angle0 + n step (a stepper or galvanometer driven at a constant rate)
  per_frame,    ///< a free angle per frame (an encoder's reading, any schedule)
};

/// Why a rotating-laser calibration failed.
enum class rotating_laser_issue : std::uint8_t {
  none = 0,
  bad_input,           ///< null points, a frame outside 0 .. MaxFrames - 1 or a negative pose (invalid_argument)
  too_few_poses,       ///< fewer than 2 board poses among the points (invalid_argument)
  too_few_frames,      ///< fewer than min_frames (>= 3) frames with a plane from 2 or more poses
                       ///< (invalid_argument): frames seen by one pose only, too few points, or
                       ///< points of a frame collinear (the boards of its poses cut the laser
                       ///< plane along one line)
  parallel_planes,     ///< the frame planes do not turn (their normals agree within 0.05 degrees):
                       ///< no axis (invalid_argument)
  not_a_pencil,        ///< the frame planes do not share a line: their normals leave a common plane,
                       ///< or their distances from the axis exceed max_pencil_rms_mm (invalid_argument)
  refinement_failed,   ///< the joint LM did not converge (numeric_failure)
};

constexpr const char* to_string(rotating_laser_issue i) noexcept {
  switch (i) {
    case rotating_laser_issue::none: return "ok";
    case rotating_laser_issue::bad_input: return "bad input (frame out of range, null points)";
    case rotating_laser_issue::too_few_poses: return "fewer than 2 board poses";
    case rotating_laser_issue::too_few_frames: return "too few frames seen by 2 or more poses";
    case rotating_laser_issue::parallel_planes: return "the laser planes do not turn (no axis)";
    case rotating_laser_issue::not_a_pencil: return "the laser planes do not share a common line";
    case rotating_laser_issue::refinement_failed: return "the joint refinement did not converge";
  }
  return "unknown";
}

struct rotating_laser_options {
  laser_angles angles = laser_angles::uniform;
  std::size_t min_frames = 3;           ///< frames with a plane from >= 2 poses, at least 3
  std::size_t min_points_per_frame = 6; ///< fewer points: the frame is not fitted
  double max_pencil_rms_mm = 1.0;       ///< of n_f . P - d_f over the frames at the axis
  double max_normal_spread = 0.02;      ///< smallest / middle eigenvalue of sum n n^T
  lm_options lm{};
};

/// The outcome, per frame too (frames 0 .. MaxFrames - 1).
template <std::size_t MaxFrames = 256>
struct rotating_laser_report {
  rotating_laser_issue issue = rotating_laser_issue::none;
  std::size_t points = 0;        ///< points used
  std::size_t poses = 0;         ///< distinct poses among them
  std::size_t frames = 0;        ///< frames with a plane from >= 2 poses (used by the fit)
  std::int32_t first_frame = 0;  ///< smallest and largest such frame
  std::int32_t last_frame = 0;
  double frame_fit_rms_mm = 0.0; ///< RMS of the per-frame plane fits (step 1)
  double pencil_rms_mm = 0.0;    ///< RMS of n_f . P - d_f at the initial axis (step 2)
  double initial_rms_mm = 0.0;   ///< RMS point-plane distance of the model before the LM
  double rms_mm = 0.0;           ///< ... after: the calibration's residual
  double max_abs_mm = 0.0;       ///< largest |point-plane distance| after
  lm_stop stop = lm_stop::bad_start;
  std::int32_t iterations = 0;
  bool fitted[MaxFrames] = {};         ///< frame f had a plane fit (>= 2 poses)
  double angle_rad[MaxFrames] = {};    ///< the frame's angle: angle0 + f step, or per_frame's own
  double frame_rms_mm[MaxFrames] = {}; ///< the frame's RMS residual against the final model
  std::size_t frame_points[MaxFrames] = {};
};

namespace detail {

// The model during refinement: an initial axis frame (k0, e1, e2 orthonormal, n00 = e1) and
// small changes: rotation w1 e1 + w2 e2 of the frame, point offset p1 e1 + p2 e2 (rotated).
struct rl_frame {
  Eigen::Vector3d k0, e1, e2, p0;
};

inline void rl_axis(const rl_frame& f, double w1, double w2, double p1, double p2, Eigen::Vector3d& k,
                    Eigen::Vector3d& n0, Eigen::Vector3d& P) noexcept {
  const Eigen::Matrix3d Q = rotation_from_vector(w1 * f.e1 + w2 * f.e2);
  k = Q * f.k0;
  n0 = Q * f.e1;
  P = f.p0 + Q * (p1 * f.e1 + p2 * f.e2);
}

inline Eigen::Vector3d rl_normal(const Eigen::Vector3d& k, const Eigen::Vector3d& n0, double angle) noexcept {
  return std::cos(angle) * n0 + std::sin(angle) * k.cross(n0);  // k . n0 = 0
}

struct rl_uniform_problem {
  const laser_board_point* pts = nullptr;
  std::size_t n = 0;
  const std::uint8_t* use = nullptr;  // per frame
  rl_frame f{};
  std::size_t observation_count() const noexcept { return n; }
  int residual_dim(std::size_t) const noexcept { return 1; }
  int active_parameters(std::size_t, int* idx) const noexcept {
    for (int j = 0; j < 6; ++j) idx[j] = j;
    return 6;
  }
  bool residual(std::size_t i, const Eigen::Matrix<double, 6, 1>& t, Eigen::Matrix<double, 1, 1>& e) const noexcept {
    Eigen::Vector3d k, n0, P;
    rl_axis(f, t(0), t(1), t(2), t(3), k, n0, P);
    const laser_board_point& p = pts[i];
    if (!use[p.frame]) { e(0) = 0.0; return true; }
    const Eigen::Vector3d nn = rl_normal(k, n0, t(4) + p.frame * t(5));
    e(0) = nn.dot(Eigen::Vector3d(p.x_mm[0], p.x_mm[1], p.x_mm[2]) - P);
    return std::isfinite(e(0));
  }
  Eigen::Matrix<double, 1, 1> weight(std::size_t) const noexcept { return Eigen::Matrix<double, 1, 1>::Identity(); }
  double parameter_scale(int j) const noexcept { return j == 2 || j == 3 ? 100.0 : (j == 5 ? 0.01 : 1.0); }
};

}  // namespace detail

/// Calibrates a rotating laser from `count` board points (any order; frames 0 .. MaxFrames - 1,
/// poses >= 0). On ok, `out` holds the model (axis_dir unit, normal_at_zero unit and
/// perpendicular to it, axis_point_mm the axis point nearest the camera centre), and with
/// per_frame angles report.angle_rad holds each fitted frame's own angle (out.angle0_rad and
/// step_rad are then the line through them, for frames without a fit). Failures, with
/// report.issue: invalid_argument (bad_input, too_few_poses, too_few_frames, parallel_planes,
/// not_a_pencil), numeric_failure (refinement_failed); `out` unchanged.
template <std::size_t MaxFrames = 256>
inline status rotating_laser_calibrate(const laser_board_point* pts, std::size_t count, sweep::rotating_laser& out,
                                       rotating_laser_report<MaxFrames>& rep,
                                       const rotating_laser_options& opt = rotating_laser_options{}) noexcept {
  static_assert(MaxFrames >= 3 && MaxFrames <= 65536, "rotating_laser_calibrate needs 3 to 65536 frames.");
  rep = rotating_laser_report<MaxFrames>{};
  const auto fail = [&](rotating_laser_issue i, status s) { rep.issue = i; return s; };
  if (pts == nullptr) return fail(rotating_laser_issue::bad_input, status::invalid_argument);
  // Poses seen per frame: the first pose and whether a second one appears.
  std::int32_t first_pose[MaxFrames];
  std::uint8_t multi[MaxFrames] = {};
  for (std::size_t f = 0; f < MaxFrames; ++f) first_pose[f] = -1;
  // Distinct poses (up to 64 told apart; more count as "many").
  std::uint64_t pose_bits = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const laser_board_point& p = pts[i];
    if (p.frame < 0 || static_cast<std::size_t>(p.frame) >= MaxFrames || p.pose < 0 ||
        !std::isfinite(p.x_mm[0] + p.x_mm[1] + p.x_mm[2]))
      return fail(rotating_laser_issue::bad_input, status::invalid_argument);
    pose_bits |= std::uint64_t{1} << (p.pose & 63);
    std::int32_t& fp = first_pose[p.frame];
    if (fp < 0) fp = p.pose;
    else if (fp != p.pose) multi[p.frame] = 1;
  }
  for (std::uint64_t b = pose_bits; b != 0; b &= b - 1) ++rep.poses;
  if (rep.poses < 2) return fail(rotating_laser_issue::too_few_poses, status::invalid_argument);

  // 1. Per-frame planes.
  plane_accumulator acc[MaxFrames];
  for (std::size_t i = 0; i < count; ++i)
    if (multi[pts[i].frame]) acc[pts[i].frame].add(Eigen::Vector3d(pts[i].x_mm[0], pts[i].x_mm[1], pts[i].x_mm[2]));
  plane planes[MaxFrames];
  std::uint8_t use[MaxFrames] = {};
  double ss_fit = 0.0;
  std::size_t n_fit = 0;
  std::int32_t ref = -1;
  for (std::size_t f = 0; f < MaxFrames; ++f) {
    if (!multi[f] || acc[f].count() < opt.min_points_per_frame) continue;
    double rms = 0.0;
    const result<plane> pl = acc[f].fit(&rms);
    if (!pl) continue;
    planes[f] = *pl;
    use[f] = 1;
    ss_fit += rms * rms * static_cast<double>(acc[f].count());
    n_fit += acc[f].count();
    if (ref < 0) ref = static_cast<std::int32_t>(f);
    rep.last_frame = static_cast<std::int32_t>(f);
    ++rep.frames;
  }
  rep.first_frame = ref;
  rep.frame_fit_rms_mm = n_fit ? std::sqrt(ss_fit / static_cast<double>(n_fit)) : 0.0;
  const std::size_t min_frames = opt.min_frames < 3 ? 3 : opt.min_frames;
  if (rep.frames < min_frames) return fail(rotating_laser_issue::too_few_frames, status::invalid_argument);
  for (std::size_t f = 0; f < MaxFrames; ++f) rep.fitted[f] = use[f] != 0;

  // Orient every normal like the reference's (a sweep turns by less than 180 degrees).
  const Eigen::Vector3d nref = planes[ref].n;
  for (std::size_t f = 0; f < MaxFrames; ++f)
    if (use[f] && planes[f].n.dot(nref) < 0.0) { planes[f].n = -planes[f].n; planes[f].d_mm = -planes[f].d_mm; }

  // 2. The axis: perpendicular to every normal; its point from n_f . P = d_f.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (std::size_t f = 0; f < MaxFrames; ++f)
    if (use[f]) M.noalias() += planes[f].n * planes[f].n.transpose();
  const symmetric_eigen<3> es(M);
  if (es.info() != Eigen::Success) return fail(rotating_laser_issue::parallel_planes, status::invalid_argument);
  const Eigen::Vector3d ev = es.eigenvalues();
  // The middle eigenvalue is about sum_f sin^2 of each normal's angle from their mean: below
  // frames x (0.05 degrees)^2 the laser does not turn measurably (plane noise is ~0.01 degree).
  const double spread = 0.05 * 3.14159265358979323846 / 180.0;
  if (!(ev(1) > spread * spread * static_cast<double>(rep.frames)))
    return fail(rotating_laser_issue::parallel_planes, status::invalid_argument);
  if (ev(0) > opt.max_normal_spread * ev(1)) return fail(rotating_laser_issue::not_a_pencil, status::invalid_argument);
  Eigen::Vector3d k = es.eigenvectors().col(0).normalized();
  // P: least squares of n_f . P = d_f plus the constraint k . P = k . c (c the points'
  // centroid: any point of the line will do; this one is near the data).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < count; ++i) centroid += Eigen::Vector3d(pts[i].x_mm[0], pts[i].x_mm[1], pts[i].x_mm[2]);
  centroid /= static_cast<double>(count);
  Eigen::Matrix3d A = M + k * k.transpose();
  Eigen::Vector3d b = k * k.dot(centroid);
  for (std::size_t f = 0; f < MaxFrames; ++f)
    if (use[f]) b += planes[f].n * planes[f].d_mm;
  const symmetric_solver<3> sol(A);
  Eigen::Vector3d P = sol.solve(b);
  if (sol.info() != Eigen::Success || !P.allFinite()) return fail(rotating_laser_issue::not_a_pencil, status::invalid_argument);
  double ss_p = 0.0;
  for (std::size_t f = 0; f < MaxFrames; ++f)
    if (use[f]) { const double e = planes[f].n.dot(P) - planes[f].d_mm; ss_p += e * e; }
  rep.pencil_rms_mm = std::sqrt(ss_p / static_cast<double>(rep.frames));
  if (!(rep.pencil_rms_mm <= opt.max_pencil_rms_mm)) return fail(rotating_laser_issue::not_a_pencil, status::invalid_argument);

  // The axis point nearest the camera centre (the origin).
  P -= k * k.dot(P);
  // 3. Angles from the reference normal, made perpendicular to k.
  detail::rl_frame fr;
  fr.k0 = k;
  fr.e1 = (nref - k * k.dot(nref)).normalized();
  fr.e2 = k.cross(fr.e1);
  fr.p0 = P;
  double ang[MaxFrames] = {};
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, sn = 0.0;
  for (std::size_t f = 0; f < MaxFrames; ++f) {
    if (!use[f]) continue;
    ang[f] = std::atan2(planes[f].n.dot(fr.e2), planes[f].n.dot(fr.e1));
    const double x = static_cast<double>(f);
    sx += x; sy += ang[f]; sxx += x * x; sxy += x * ang[f]; sn += 1.0;
  }
  const double den = sn * sxx - sx * sx;
  double step = den > 0.0 ? (sn * sxy - sx * sy) / den : 0.0;
  double angle0 = (sy - step * sx) / sn;

  auto model_rms = [&](const Eigen::Vector3d& kk, const Eigen::Vector3d& n0, const Eigen::Vector3d& PP,
                       const double* per_frame) noexcept {
    double ss = 0.0, mx = 0.0;
    std::size_t m = 0;
    double fss[MaxFrames] = {};
    for (std::size_t i = 0; i < count; ++i) {
      const laser_board_point& p = pts[i];
      if (!use[p.frame]) continue;
      const double a = per_frame ? per_frame[p.frame] : angle0 + p.frame * step;
      const double e = detail::rl_normal(kk, n0, a).dot(Eigen::Vector3d(p.x_mm[0], p.x_mm[1], p.x_mm[2]) - PP);
      ss += e * e;
      fss[p.frame] += e * e;
      mx = std::fabs(e) > mx ? std::fabs(e) : mx;
      ++m;
    }
    for (std::size_t f = 0; f < MaxFrames; ++f) {
      rep.frame_points[f] = 0;
    }
    for (std::size_t i = 0; i < count; ++i)
      if (use[pts[i].frame]) ++rep.frame_points[pts[i].frame];
    for (std::size_t f = 0; f < MaxFrames; ++f)
      rep.frame_rms_mm[f] = rep.frame_points[f] ? std::sqrt(fss[f] / static_cast<double>(rep.frame_points[f])) : 0.0;
    rep.points = m;
    rep.max_abs_mm = mx;
    return m ? std::sqrt(ss / static_cast<double>(m)) : 0.0;
  };
  rep.initial_rms_mm = opt.angles == laser_angles::uniform ? model_rms(fr.k0, fr.e1, fr.p0, nullptr)
                                                           : model_rms(fr.k0, fr.e1, fr.p0, ang);

  Eigen::Vector3d kf, n0f, Pf;
  if (opt.angles == laser_angles::uniform) {
    // 4. Joint LM of the uniform model.
    detail::rl_uniform_problem prob;
    prob.pts = pts;
    prob.n = count;
    prob.use = use;
    prob.f = fr;
    Eigen::Matrix<double, 6, 1> theta;
    theta << 0.0, 0.0, 0.0, 0.0, angle0, step;
    lm_report<6> lr;
    const status s = lm_minimize<6, 1>(prob, theta, lr, opt.lm);
    rep.stop = lr.reason;
    rep.iterations = lr.iterations;
    if (s != status::ok) return fail(rotating_laser_issue::refinement_failed, status::numeric_failure);
    detail::rl_axis(fr, theta(0), theta(1), theta(2), theta(3), kf, n0f, Pf);
    angle0 = theta(4);
    step = theta(5);
    rep.rms_mm = model_rms(kf, n0f, Pf, nullptr);
    for (std::size_t f = 0; f < MaxFrames; ++f) rep.angle_rad[f] = angle0 + static_cast<double>(f) * step;
  } else {
    // 4'. Per-frame angles: LM over 4 axis parameters + one angle per frame, the normal
    // equations reduced by the Schur complement of the (diagonal) angle block.
    double g4[4] = {};
    double th[4] = {0.0, 0.0, 0.0, 0.0};
    double lambda = opt.lm.lambda_initial;
    auto cost_of = [&](const double* t4, const double* a) noexcept {
      Eigen::Vector3d kk, n0, PP;
      detail::rl_axis(fr, t4[0], t4[1], t4[2], t4[3], kk, n0, PP);
      double ss = 0.0;
      for (std::size_t i = 0; i < count; ++i) {
        const laser_board_point& p = pts[i];
        if (!use[p.frame]) continue;
        const double e = detail::rl_normal(kk, n0, a[p.frame]).dot(Eigen::Vector3d(p.x_mm[0], p.x_mm[1], p.x_mm[2]) - PP);
        ss += e * e;
      }
      return ss;
    };
    double cost = cost_of(th, ang);
    const double scale4[4] = {1.0, 1.0, 100.0, 100.0};
    rep.stop = lm_stop::max_iterations;
    double Bf[MaxFrames][4];
    double Cf[MaxFrames];
    double gf[MaxFrames];
    double trial_ang[MaxFrames];
    while (rep.iterations < opt.lm.max_iterations) {
      if (cost <= 1e-300) { rep.stop = lm_stop::zero_cost; break; }
      // Normal equations by central differences (h relative to the scales).
      Eigen::Matrix4d A4 = Eigen::Matrix4d::Zero();
      for (int j = 0; j < 4; ++j) g4[j] = 0.0;
      for (std::size_t f = 0; f < MaxFrames; ++f) { Cf[f] = 0.0; gf[f] = 0.0; for (int j = 0; j < 4; ++j) Bf[f][j] = 0.0; }
      Eigen::Vector3d kp[4][2], np[4][2], Pp[4][2], k0v, n0v, P0v;
      detail::rl_axis(fr, th[0], th[1], th[2], th[3], k0v, n0v, P0v);
      const double h = 1e-6;
      for (int j = 0; j < 4; ++j)
        for (int sgn = 0; sgn < 2; ++sgn) {
          double t[4] = {th[0], th[1], th[2], th[3]};
          t[j] += (sgn ? -h : h) * scale4[j];
          detail::rl_axis(fr, t[0], t[1], t[2], t[3], kp[j][sgn], np[j][sgn], Pp[j][sgn]);
        }
      for (std::size_t i = 0; i < count; ++i) {
        const laser_board_point& p = pts[i];
        if (!use[p.frame]) continue;
        const Eigen::Vector3d X(p.x_mm[0], p.x_mm[1], p.x_mm[2]);
        const double a = ang[p.frame];
        const double e = detail::rl_normal(k0v, n0v, a).dot(X - P0v);
        double J[4];
        for (int j = 0; j < 4; ++j)
          J[j] = (detail::rl_normal(kp[j][0], np[j][0], a).dot(X - Pp[j][0]) -
                  detail::rl_normal(kp[j][1], np[j][1], a).dot(X - Pp[j][1])) / (2.0 * h);
        // d e / d angle: the normal's derivative k x n(angle).
        const double Ja = k0v.cross(detail::rl_normal(k0v, n0v, a)).dot(X - P0v);
        for (int r = 0; r < 4; ++r) {
          g4[r] += J[r] * e;
          for (int c = 0; c < 4; ++c) A4(r, c) += J[r] * J[c];
          Bf[p.frame][r] += J[r] * Ja;
        }
        Cf[p.frame] += Ja * Ja;
        gf[p.frame] += Ja * e;
      }
      ++rep.iterations;
      // Damped, Marquardt-scaled: A_jj (1 + lambda), C_f (1 + lambda).
      Eigen::Matrix4d S = A4;
      Eigen::Vector4d rhs(-g4[0], -g4[1], -g4[2], -g4[3]);
      for (int j = 0; j < 4; ++j) S(j, j) *= 1.0 + lambda;
      bool ok = true;
      for (std::size_t f = 0; f < MaxFrames; ++f) {
        if (!use[f]) continue;
        const double c = Cf[f] * (1.0 + lambda);
        if (!(c > 0.0)) { ok = false; break; }
        for (int r = 0; r < 4; ++r) {
          rhs(r) += Bf[f][r] * gf[f] / c;
          for (int q = 0; q < 4; ++q) S(r, q) -= Bf[f][r] * Bf[f][q] / c;
        }
      }
      const symmetric_solver<4> ls(S);
      const Eigen::Vector4d d4 = ok ? ls.solve(rhs) : Eigen::Vector4d::Zero();
      if (!ok || ls.info() != Eigen::Success || !d4.allFinite()) {
        lambda *= opt.lm.lambda_up;
        if (lambda > opt.lm.lambda_max) { rep.stop = lm_stop::singular; break; }
        continue;
      }
      double t4[4];
      // J above is d e / d (theta_j / scale_j): the step is in scaled units.
      for (int j = 0; j < 4; ++j) t4[j] = th[j] + d4(j) * scale4[j];
      double step_n = d4.squaredNorm();
      for (std::size_t f = 0; f < MaxFrames; ++f) {
        trial_ang[f] = ang[f];
        if (!use[f]) continue;
        const double c = Cf[f] * (1.0 + lambda);
        double bd = 0.0;
        for (int r = 0; r < 4; ++r) bd += Bf[f][r] * d4(r);
        const double da = (-gf[f] - bd) / c;
        trial_ang[f] = ang[f] + da;
        step_n += da * da;
      }
      const double tc = cost_of(t4, trial_ang);
      if (tc < cost) {
        const double rel_dec = (cost - tc) / cost;
        for (int j = 0; j < 4; ++j) th[j] = t4[j];
        for (std::size_t f = 0; f < MaxFrames; ++f) ang[f] = trial_ang[f];
        cost = tc;
        lambda = std::fmax(opt.lm.lambda_min, lambda * opt.lm.lambda_down);
        // The step test as lm.hpp's, relative, in scaled units (the axis point per 100 mm).
        double th_n = 0.0;
        for (int j = 0; j < 4; ++j) th_n += th[j] * th[j] / (scale4[j] * scale4[j]);
        for (std::size_t f = 0; f < MaxFrames; ++f)
          if (use[f]) th_n += ang[f] * ang[f];
        if (std::sqrt(step_n) < opt.lm.step_tolerance * (std::sqrt(th_n) + opt.lm.step_tolerance) &&
            rel_dec < opt.lm.cost_tolerance) {
          rep.stop = lm_stop::converged;
          break;
        }
      } else {
        lambda *= opt.lm.lambda_up;
        if (lambda > opt.lm.lambda_max) { rep.stop = lm_stop::damping_limit; break; }
      }
    }
    if (rep.stop == lm_stop::max_iterations || rep.stop == lm_stop::singular)
      return fail(rotating_laser_issue::refinement_failed, status::numeric_failure);
    detail::rl_axis(fr, th[0], th[1], th[2], th[3], kf, n0f, Pf);
    rep.rms_mm = model_rms(kf, n0f, Pf, ang);
    // The line through the fitted angles, for frames without a fit.
    sx = sy = sxx = sxy = sn = 0.0;
    for (std::size_t f = 0; f < MaxFrames; ++f) {
      if (!use[f]) continue;
      const double x = static_cast<double>(f);
      sx += x; sy += ang[f]; sxx += x * x; sxy += x * ang[f]; sn += 1.0;
    }
    step = (sn * sxy - sx * sy) / (sn * sxx - sx * sx);
    angle0 = (sy - step * sx) / sn;
    for (std::size_t f = 0; f < MaxFrames; ++f)
      rep.angle_rad[f] = use[f] ? ang[f] : angle0 + static_cast<double>(f) * step;
  }
  if (!kf.allFinite() || !Pf.allFinite()) return fail(rotating_laser_issue::refinement_failed, status::numeric_failure);
  kf.normalize();
  n0f = (n0f - kf * kf.dot(n0f)).normalized();
  Pf -= kf * kf.dot(Pf);
  for (int i = 0; i < 3; ++i) {
    out.axis_point_mm[i] = Pf(i);
    out.axis_dir[i] = kf(i);
    out.normal_at_zero[i] = n0f(i);
  }
  out.angle0_rad = angle0;
  out.step_rad = step;
  return status::ok;
}

/// The laser plane of frame `frame` after a calibration: the rotating model's, or with
/// per_frame angles the frame's own angle (report.angle_rad; frames without a fit, or beyond
/// MaxFrames, take angle0 + frame step).
template <std::size_t MaxFrames>
inline sweep::frame_plane calibrated_plane(const sweep::rotating_laser& l, const rotating_laser_report<MaxFrames>& rep,
                                           std::int32_t frame) noexcept {
  sweep::rotating_laser m = l;
  if (frame >= 0 && static_cast<std::size_t>(frame) < MaxFrames) {
    m.angle0_rad = rep.angle_rad[frame];
    m.step_rad = 0.0;
  }
  sweep::frame_plane p = sweep::plane_of_frame(m, frame);
  p.frame = frame;
  return p;
}

/// The angle (rad) between two planes' normals (orientation ignored) and the difference of their
/// distances from a point X (mm): the errors a test compares against the truth.
inline double plane_angle_rad(const sweep::frame_plane& a, const sweep::frame_plane& b) noexcept {
  const double c = std::fabs(a.n[0] * b.n[0] + a.n[1] * b.n[1] + a.n[2] * b.n[2]);
  return std::acos(c > 1.0 ? 1.0 : c);
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_ROTATING_LASER_HPP
