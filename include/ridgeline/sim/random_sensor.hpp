// ridgeline: random laser line-scan sensors with ground truth, for sweeping the calibration
// solvers over the geometries users build (issue 11, item 5). Per seed: a camera (image size,
// field of view, principal point, Brown-Conrady lens), a stand-off, a triangulation angle and a
// camera roll, a dot board sized to the field, the noise levels, and from them the observations
// of both calibration methods and a held-out evaluation set.
//
// Frames are those of calib/types.hpp. The world frame of the truth is the board's frame at
// lifting step 0: dot (0, 0) at the origin, X along the columns, Y along the rows, Z up (towards
// the camera); the board lifts along Z. The two-step method's world board is that same board at
// Z = 0, so one truth and one evaluation set serve both methods.
//
// The geometry, drawn uniformly from random_sensor_ranges (defaults in brackets):
//  - Image size from a table of sensor formats (640 x 480 .. 2048 x 1536, aspect 4:3, 5:4,
//    16:10, 16:9, 1.9:1); horizontal field of view [20, 70] deg gives fx, fy = fx (1 +- 0.5 %),
//    principal point within +-3 % of the image size of the centre.
//  - Lens: k1 in [-0.3, 0.3], k2 in +-0.5 |k1|, k3 in +-0.2 |k1|, p1, p2 in +-2e-3. A lens whose
//    distortion folds over the image is redrawn: every pixel of a 17 x 17 grid over the image
//    must undistort (calib::undistort_px, the runtime's own inverse, since the true calibration
//    has to map every evaluation pixel), and out to 10 % beyond the undistorted radius of the
//    image corners the Jacobian determinant, the radial factor and the radial stretch
//    d(r radial)/dr must stay above min_fold_det (a tenfold local compression is a fold in all
//    but name, and undistortion near it is ill-conditioned).
//  - Stand-off [80, 600] mm, the camera centre's distance from the point T where the stripe
//    crosses the board at mid-lift. Triangulation angle alpha [15, 45] deg between the optical
//    axis and the laser plane, split at random between the camera's tilt from the vertical and
//    the laser's tilt to the other side (camera vertical with a slanted laser, a vertical laser
//    with a slanted camera, and all between); both tilts lie in the vertical plane across the
//    stripe, so the angle between the axis and the plane is exactly alpha. The stripe's
//    direction on the board is uniform over [0, 180) deg, the camera's roll about its axis over
//    [0, 360) deg, so the stripe runs along image rows, columns or obliquely.
//  - Board: rows [5, 25], cols [5, 25] within 1.5:1 of the rows (a board that covers an area of
//    the image, not a strip along it), pitch such that the board's diagonal (outer dot centres)
//    is coverage [0.5, 0.9] of the smaller field side at the stand-off, dot diameter [0.4, 0.5]
//    pitch. The dots are circles: a dot's centroid is the ellipse centre of
//    calib::circle_centre_normalized, then distorted as a point. That is the solvers' own dot
//    model, so the observations are model-consistent: the sweep tests the solvers, not the dot
//    model (bench_calibration measures that on rendered images).
//  - Lifting platform: steps [3, 12] evenly over a lift of [2, 30] mm. Every step must show at
//    least half of the dots and the stripe on the board; when it does not, the coverage is
//    reduced (dots) or the lift shortened (stripe: a small sensor's depth of field cannot take
//    30 mm), and after that the whole sensor is redrawn.
//  - Free poses for the two-step method: [12, 30], each tilted by 30..100 % of 40 deg about a
//    random axis, rotated in its plane by [-180, 180) deg, at 0.9..1.3 times the stand-off with
//    the laser crossing the board within its central half, every dot of the board wholly inside
//    the image; a pose that does not fit is redrawn with smaller tilt and offsets.
//  - Noise: dot centroids [0.01, 0.05] px, stripe centres [0.02, 0.05] px, Gaussian and
//    independent per coordinate (u and v); stripe centres every [2, 4] px of image length.
//
// Observations: a board image gives the dots wholly inside the image (margin 1 px; partly
// outside dots are dropped, as a detector drops them), a laser image gives points of the line
// where the laser plane meets the board plane, within the board's dot rectangle and the image,
// projected (at most random_sensor_max_stripe per image: a longer line is sampled sparser). The
// evaluation set: for eval_planes planes Z = const evenly over the lift range, points evenly
// along the same line on the plane within the board's rectangle and the image, their noisy
// pixels and their true world points.
//
// Projection goes through sim/camera_projection.hpp (written apart from calib/, so a mistake in
// one is caught by the other); the ellipse-centre formula and the undistortion check use calib/
// deliberately, as said above. Noise uses separate random streams per data set, so the
// calibration data of a seed does not change when the evaluation set changes size.
//
// No heap: every data set is a fixed-capacity struct the caller owns (the pose set is ~0.7 MB;
// give it static storage). Deterministic: the same seed and ranges give bit-identical data on
// one platform and build (normal deviates go through std::log, see rng.hpp).
#ifndef RIDGELINE_SIM_RANDOM_SENSOR_HPP
#define RIDGELINE_SIM_RANDOM_SENSOR_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// Capacities of the fixed storage (the ranges are checked against them).
inline constexpr std::int32_t random_sensor_max_board_side = 25;
inline constexpr std::size_t random_sensor_max_dots = 625;        ///< 25 x 25
inline constexpr std::size_t random_sensor_max_steps = 12;
inline constexpr std::size_t random_sensor_max_poses = 30;
/// Stripe centres per laser image: a longer line is sampled more sparsely than the drawn spacing.
inline constexpr std::size_t random_sensor_max_stripe = 512;
inline constexpr std::size_t random_sensor_max_eval_planes = 8;
inline constexpr std::size_t random_sensor_max_eval_points = 2048;

/// The image sizes drawn from (columns x rows), the formats line-scan cameras come in.
inline constexpr std::size_t random_sensor_image_formats = 12;
inline constexpr std::int32_t random_sensor_format_px[random_sensor_image_formats][2] = {
    {640, 480},   {752, 480},   {800, 600},   {1024, 768},  {1280, 720},  {1280, 960},
    {1280, 1024}, {1440, 1080}, {1920, 1080}, {1920, 1200}, {2048, 1088}, {2048, 1536}};

/// What draw_random_sensor draws from; every pair is [min, max], uniform. Narrow a range to
/// study one effect (e.g. k1_max = 0 for lenses without radial distortion).
struct random_sensor_ranges {
  double hfov_min_deg = 20.0, hfov_max_deg = 70.0;          ///< horizontal field of view
  double fy_rel_max = 0.005;                                ///< |fy / fx - 1|
  double principal_rel_max = 0.03;                          ///< principal point offset / image size
  double standoff_min_mm = 80.0, standoff_max_mm = 600.0;
  double triangulation_min_deg = 15.0, triangulation_max_deg = 45.0;
  double k1_max = 0.3;                                      ///< |k1|
  double k2_rel_max = 0.5;                                  ///< |k2| / |k1|
  double k3_rel_max = 0.2;                                  ///< |k3| / |k1|
  double p_max = 2e-3;                                      ///< |p1|, |p2|
  double min_fold_det = 0.1;                                ///< see the header comment
  std::int32_t board_side_min = 5, board_side_max = 25;     ///< rows and cols, each
  double board_aspect_max = 1.5;                            ///< larger / smaller side (a board, not a strip)
  double coverage_min = 0.5, coverage_max = 0.9;            ///< board diagonal / smaller field side
  double dot_rel_min = 0.4, dot_rel_max = 0.5;              ///< dot diameter / pitch
  std::int32_t steps_min = 3, steps_max = 12;
  double lift_min_mm = 2.0, lift_max_mm = 30.0;
  std::int32_t poses_min = 12, poses_max = 30;
  double pose_tilt_max_deg = 40.0;
  double sigma_dot_min_px = 0.01, sigma_dot_max_px = 0.05;
  double sigma_stripe_min_px = 0.02, sigma_stripe_max_px = 0.05;
  double stripe_spacing_min_px = 2.0, stripe_spacing_max_px = 4.0;
  std::int32_t eval_planes = 5;                             ///< 1..random_sensor_max_eval_planes
  std::int32_t eval_points_per_plane = 200;                 ///< planes x points <= max_eval_points
};

/// Checks that every range is ordered, finite and within the capacities.
/// status::ok or status::invalid_argument.
inline status validate(const random_sensor_ranges& r) noexcept {
  const double pairs[][2] = {{r.hfov_min_deg, r.hfov_max_deg},
                             {r.standoff_min_mm, r.standoff_max_mm},
                             {r.triangulation_min_deg, r.triangulation_max_deg},
                             {r.coverage_min, r.coverage_max},
                             {r.dot_rel_min, r.dot_rel_max},
                             {r.lift_min_mm, r.lift_max_mm},
                             {r.sigma_dot_min_px, r.sigma_dot_max_px},
                             {r.sigma_stripe_min_px, r.sigma_stripe_max_px},
                             {r.stripe_spacing_min_px, r.stripe_spacing_max_px}};
  for (const auto& p : pairs)
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !(p[0] <= p[1]) || !(p[0] >= 0.0))
      return status::invalid_argument;
  const double singles[] = {r.fy_rel_max, r.principal_rel_max, r.k1_max, r.k2_rel_max, r.k3_rel_max, r.p_max,
                            r.min_fold_det, r.pose_tilt_max_deg, r.board_aspect_max};
  for (double v : singles)
    if (!std::isfinite(v) || !(v >= 0.0)) return status::invalid_argument;
  if (!(r.hfov_min_deg > 1.0) || !(r.hfov_max_deg < 150.0) || !(r.standoff_min_mm > 0.0) ||
      !(r.triangulation_min_deg > 1.0) || !(r.triangulation_max_deg < 80.0) || !(r.coverage_min > 0.0) ||
      !(r.dot_rel_max < 0.9) || !(r.stripe_spacing_min_px >= 0.5) || !(r.pose_tilt_max_deg < 80.0))
    return status::invalid_argument;
  if (r.board_side_min < 2 || r.board_side_max > random_sensor_max_board_side || r.board_side_min > r.board_side_max ||
      !(r.board_aspect_max >= 1.0))
    return status::invalid_argument;
  if (r.steps_min < 3 || r.steps_max > static_cast<std::int32_t>(random_sensor_max_steps) || r.steps_min > r.steps_max)
    return status::invalid_argument;
  if (r.poses_min < 3 || r.poses_max > static_cast<std::int32_t>(random_sensor_max_poses) || r.poses_min > r.poses_max)
    return status::invalid_argument;
  if (r.eval_planes < 1 || r.eval_planes > static_cast<std::int32_t>(random_sensor_max_eval_planes) ||
      r.eval_points_per_plane < 1 ||
      static_cast<std::size_t>(r.eval_planes) * static_cast<std::size_t>(r.eval_points_per_plane) >
          random_sensor_max_eval_points)
    return status::invalid_argument;
  return status::ok;
}

/// One drawn sensor: the truth the solvers should recover, and the drawn values behind it (for
/// reports and for reproducing a case by its seed).
struct random_sensor {
  std::uint64_t seed = 0;
  calib::sensor_calibration truth{};      ///< camera, world -> camera, laser plane (camera frame)
  calib::dot_grid_board board{};
  calib::plane laser_in_world{};
  double hfov_deg = 0.0;
  double standoff_mm = 0.0;
  double triangulation_deg = 0.0;
  double camera_tilt_deg = 0.0;           ///< optical axis from the vertical (-Z)
  double camera_roll_deg = 0.0;           ///< about the optical axis; 0: stripe along image rows
  double stripe_angle_deg = 0.0;          ///< stripe direction on the board, from +X towards +Y
  double coverage = 0.0;                  ///< board diagonal / smaller field side at the stand-off
  double lift_mm = 0.0;                   ///< step i at Z = lift_mm * i / (lift_steps - 1)
  std::int32_t lift_steps = 0;
  std::int32_t pose_count = 0;
  std::array<calib::pose, random_sensor_max_poses> board_to_camera{};  ///< free poses
  double sigma_dot_px = 0.0;              ///< per coordinate
  double sigma_stripe_px = 0.0;           ///< per coordinate
  double stripe_spacing_px = 0.0;
  std::int32_t eval_planes = 0;
  std::int32_t eval_points_per_plane = 0;
  std::int32_t lens_redraws = 0;          ///< lenses rejected as folding
  std::int32_t geometry_redraws = 0;      ///< boards shrunk, lifts shortened, sensors redrawn

  /// World Z of lifting step i, mm.
  double lift_z_mm(std::int32_t i) const noexcept {
    return lift_steps > 1 ? lift_mm * static_cast<double>(i) / static_cast<double>(lift_steps - 1) : 0.0;
  }
  /// The board-to-camera pose of lifting step i (the world frame shifted by its Z).
  calib::pose lift_board_to_camera(std::int32_t i) const noexcept {
    calib::pose p = truth.world_to_camera;
    p.t_mm += truth.world_to_camera.R.col(2) * lift_z_mm(i);
    return p;
  }
};

/// One board image and its laser image: what a detector and a stripe extractor would report.
struct random_sensor_image {
  std::size_t dot_count = 0;
  std::size_t stripe_count = 0;
  calib::board_dot dots[random_sensor_max_dots];
  calib::image_point stripe[random_sensor_max_stripe];
};

/// The lifting-platform data set (auto_calibrate): one image pair per step.
struct random_sensor_lift {
  std::int32_t step_count = 0;
  double z_mm[random_sensor_max_steps] = {};
  random_sensor_image steps[random_sensor_max_steps];
};

/// The two-step data set (two_step_calibrate): one image pair per free pose, and the board
/// image of the world pose (the board on the platform at Z = 0).
struct random_sensor_poses {
  std::int32_t pose_count = 0;
  random_sensor_image poses[random_sensor_max_poses];
  std::size_t world_dot_count = 0;
  calib::board_dot world_dots[random_sensor_max_dots];
};

/// A held-out stripe centre: its noisy pixel and the true world point it images.
struct random_sensor_eval_point {
  double u_px = 0.0, v_px = 0.0;
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
};

/// The evaluation set: points on eval_planes flat planes Z = plane_z_mm[k] across the lift.
struct random_sensor_eval {
  std::int32_t planes = 0;
  double plane_z_mm[random_sensor_max_eval_planes] = {};
  std::size_t count = 0;
  random_sensor_eval_point points[random_sensor_max_eval_points];
};

namespace detail {

inline constexpr double rs_pi = 3.14159265358979323846;
inline constexpr double rs_deg = rs_pi / 180.0;
/// Dots must lie this far inside the image border (px): a detector drops blobs that touch it.
inline constexpr double rs_dot_margin_px = 1.0;
/// Fewer visible stripe centres than this on a step or pose is "the laser misses the board".
inline constexpr std::size_t rs_min_stripe_points = 10;

/// An independent random stream per data set of a seed.
inline std::uint64_t rs_sub_seed(std::uint64_t seed, std::uint64_t stream) noexcept {
  std::uint64_t s = seed ^ (stream * 0xD1B54A32D192ED03ull);
  return splitmix64_next(s);
}

inline bool rs_in_image(double u, double v, std::int32_t w, std::int32_t h, double margin) noexcept {
  return u >= margin && v >= margin && u <= w - 1.0 - margin && v <= h - 1.0 - margin;
}

/// Whether the lens is invertible over the image with a margin (header comment).
inline bool rs_lens_invertible(const calib::camera_intrinsics& c, std::int32_t w, std::int32_t h,
                               double min_det) noexcept {
  double r_max = 0.0;
  constexpr int grid = 16;
  for (int i = 0; i <= grid; ++i)
    for (int j = 0; j <= grid; ++j) {
      const result<Eigen::Vector2d> x = calib::undistort_px(c, (w - 1.0) * i / grid, (h - 1.0) * j / grid);
      if (!x) return false;
      r_max = std::fmax(r_max, x->norm());
    }
  for (int i = 1; i <= 40; ++i) {
    const double rho = 1.1 * r_max * i / 40.0, r2 = rho * rho;
    const double radial = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    const double stretch = 1.0 + r2 * (3.0 * c.k1 + r2 * (5.0 * c.k2 + 7.0 * r2 * c.k3));  // d(r radial)/dr
    if (!(radial > min_det) || !(stretch > min_det)) return false;
    for (int a = 0; a < 64; ++a) {
      const double t = 2.0 * rs_pi * a / 64.0;
      if (!(calib::distortion_jacobian(c, Eigen::Vector2d(rho * std::cos(t), rho * std::sin(t))).determinant() > min_det))
        return false;
    }
  }
  return true;
}

/// The centroid pixel of dot (row, col) of a board in pose p: the ellipse centre, distorted.
/// False when the dot is not wholly in front of the camera or any of 16 outline points lies
/// outside the image by rs_dot_margin_px.
inline bool rs_dot_pixel(const calib::camera_intrinsics& cam, std::int32_t w, std::int32_t h,
                         const calib::dot_grid_board& b, const calib::pose& p, std::int32_t row, std::int32_t col,
                         double& u, double& v) noexcept {
  const double x0 = col * b.pitch_mm, y0 = row * b.pitch_mm, rad = 0.5 * b.dot_diameter_mm;
  for (int k = 0; k < 16; ++k) {
    const double t = 2.0 * rs_pi * k / 16.0;
    double uo = 0.0, vo = 0.0;
    if (!project_camera_point(cam, apply(p, Eigen::Vector3d(x0 + rad * std::cos(t), y0 + rad * std::sin(t), 0.0)), uo, vo) ||
        !rs_in_image(uo, vo, w, h, rs_dot_margin_px))
      return false;
  }
  Eigen::Vector2d xn;
  if (!calib::circle_centre_normalized(p.R, p.t_mm, x0, y0, rad, xn)) return false;
  double xd = 0.0, yd = 0.0;
  distort_normalised(cam, xn.x(), xn.y(), xd, yd);
  u = cam.fx_px * xd + cam.cx_px;
  v = cam.fy_px * yd + cam.cy_px;
  return true;
}

/// The laser line on the board plane (board frame, z = 0) of pose p, clipped to the dot
/// rectangle [0, (cols-1) pitch] x [0, (rows-1) pitch]: points p0 + s dir, s in [s0, s1].
/// False when the laser misses the rectangle or is parallel to the board.
inline bool rs_laser_on_board(const calib::plane& laser_in_camera, const calib::pose& p, const calib::dot_grid_board& b,
                              Eigen::Vector2d& p0, Eigen::Vector2d& dir, double& s0, double& s1) noexcept {
  const Eigen::Vector3d nb = p.R.transpose() * laser_in_camera.n;  // the plane in the board frame
  const double db = laser_in_camera.d_mm - laser_in_camera.n.dot(p.t_mm);
  const Eigen::Vector2d nn(nb.x(), nb.y());
  const double nn2 = nn.squaredNorm();
  if (!(nn2 > 1e-12)) return false;
  p0 = nn * (db / nn2);
  dir = Eigen::Vector2d(-nn.y(), nn.x()) / std::sqrt(nn2);
  const double hi[2] = {(b.cols - 1) * b.pitch_mm, (b.rows - 1) * b.pitch_mm};
  s0 = -1e300;
  s1 = 1e300;
  for (int k = 0; k < 2; ++k) {  // Liang-Barsky against each slab
    if (std::fabs(dir(k)) < 1e-12) {
      if (p0(k) < 0.0 || p0(k) > hi[k]) return false;
      continue;
    }
    double a = (0.0 - p0(k)) / dir(k), c = (hi[k] - p0(k)) / dir(k);
    if (a > c) { const double t = a; a = c; c = t; }
    s0 = std::fmax(s0, a);
    s1 = std::fmin(s1, c);
  }
  return s1 > s0;
}

/// Samples the visible part of the segment p0 + s dir (board frame of pose p, s in [s0, s1]):
/// `count` points evenly, or, with count 0, one per `spacing_px` of image length, at most
/// `cap`. Calls fn(x_board, y_board, u, v) for each sample inside the image; returns how many.
template <typename Fn>
inline std::size_t rs_sample_segment(const calib::camera_intrinsics& cam, std::int32_t w, std::int32_t h,
                                     const calib::pose& p, const Eigen::Vector2d& p0, const Eigen::Vector2d& dir,
                                     double s0, double s1, std::size_t count, double spacing_px, std::size_t cap,
                                     Fn&& fn) noexcept {
  // The visible sub-interval and its image length from a fine scan (a line through a lens that
  // does not fold enters and leaves the image once).
  constexpr int scan = 256;
  double lo = 0.0, hi = -1.0, length_px = 0.0, pu = 0.0, pv = 0.0;
  bool prev = false;
  for (int i = 0; i <= scan; ++i) {
    const double s = s0 + (s1 - s0) * i / scan;
    const Eigen::Vector2d q = p0 + s * dir;
    double u = 0.0, v = 0.0;
    const bool in = project_camera_point(cam, apply(p, Eigen::Vector3d(q.x(), q.y(), 0.0)), u, v) &&
                    rs_in_image(u, v, w, h, 0.5);
    if (in) {
      if (hi < lo) lo = s;
      hi = s;
      if (prev) length_px += std::hypot(u - pu, v - pv);
      pu = u;
      pv = v;
    }
    prev = in;
  }
  if (hi <= lo) return 0;
  std::size_t n = count;
  if (n == 0) n = static_cast<std::size_t>(length_px / spacing_px) + 1;
  if (n > cap) n = cap;
  if (n < 2) n = 2;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(n - 1);
    const Eigen::Vector2d q = p0 + s * dir;
    double u = 0.0, v = 0.0;
    if (!project_camera_point(cam, apply(p, Eigen::Vector3d(q.x(), q.y(), 0.0)), u, v) || !rs_in_image(u, v, w, h, 0.5))
      continue;
    fn(q.x(), q.y(), u, v);
    ++kept;
  }
  return kept;
}

/// How many stripe centres a laser image of pose p would give (no noise).
inline std::size_t rs_stripe_points(const random_sensor& s, const calib::pose& p) noexcept {
  Eigen::Vector2d p0, dir;
  double s0 = 0.0, s1 = 0.0;
  if (!rs_laser_on_board(s.truth.laser_in_camera, p, s.board, p0, dir, s0, s1)) return 0;
  return rs_sample_segment(s.truth.camera, s.truth.image_width_px, s.truth.image_height_px, p, p0, dir, s0, s1, 0,
                           s.stripe_spacing_px, random_sensor_max_stripe, [](double, double, double, double) noexcept {});
}

/// Fills `img` with the board image and laser image of pose p, noise from g.
inline void rs_image(const random_sensor& s, const calib::pose& p, rng& g, random_sensor_image& img,
                     bool with_stripe) noexcept {
  const calib::camera_intrinsics& cam = s.truth.camera;
  const std::int32_t w = s.truth.image_width_px, h = s.truth.image_height_px;
  img.dot_count = 0;
  for (std::int32_t r = 0; r < s.board.rows; ++r)
    for (std::int32_t c = 0; c < s.board.cols; ++c) {
      double u = 0.0, v = 0.0;
      if (!rs_dot_pixel(cam, w, h, s.board, p, r, c, u, v)) continue;
      const double nu = g.normal(0.0, s.sigma_dot_px), nv = g.normal(0.0, s.sigma_dot_px);
      img.dots[img.dot_count++] =
          calib::board_dot{static_cast<std::int16_t>(r), static_cast<std::int16_t>(c), u + nu, v + nv};
    }
  img.stripe_count = 0;
  Eigen::Vector2d p0, dir;
  double s0 = 0.0, s1 = 0.0;
  if (!with_stripe || !rs_laser_on_board(s.truth.laser_in_camera, p, s.board, p0, dir, s0, s1)) return;
  rs_sample_segment(cam, w, h, p, p0, dir, s0, s1, 0, s.stripe_spacing_px, random_sensor_max_stripe,
                    [&](double, double, double u, double v) noexcept {
                      const double nu = g.normal(0.0, s.sigma_stripe_px), nv = g.normal(0.0, s.sigma_stripe_px);
                      img.stripe[img.stripe_count++] = calib::image_point{u + nu, v + nv};
                    });
}

/// 0 when every lifting step shows at least half of the dots and the stripe on the board;
/// 1 when a step shows too few dots, 2 when the laser misses the board at a step.
inline int rs_check_lift(const random_sensor& s) noexcept {
  const std::int32_t total = s.board.rows * s.board.cols;
  for (std::int32_t i = 0; i < s.lift_steps; ++i) {
    const calib::pose p = s.lift_board_to_camera(i);
    std::int32_t inside = 0;
    for (std::int32_t r = 0; r < s.board.rows; ++r)
      for (std::int32_t c = 0; c < s.board.cols; ++c) {
        double u = 0.0, v = 0.0;
        if (rs_dot_pixel(s.truth.camera, s.truth.image_width_px, s.truth.image_height_px, s.board, p, r, c, u, v))
          ++inside;
      }
    if (2 * inside < total || inside < 8) return 1;
    if (rs_stripe_points(s, p) < rs_min_stripe_points) return 2;
  }
  return 0;
}

/// Whether every dot of the board in pose p is wholly inside the image: the boundary ring
/// suffices (a lens without a fold maps the board's interior inside its boundary's image).
inline bool rs_all_dots_inside(const random_sensor& s, const calib::pose& p) noexcept {
  const calib::dot_grid_board& b = s.board;
  double u = 0.0, v = 0.0;
  const auto ok = [&](std::int32_t r, std::int32_t c) noexcept {
    return rs_dot_pixel(s.truth.camera, s.truth.image_width_px, s.truth.image_height_px, b, p, r, c, u, v);
  };
  // Corners first: most misplaced poses fail there.
  if (!ok(0, 0) || !ok(0, b.cols - 1) || !ok(b.rows - 1, 0) || !ok(b.rows - 1, b.cols - 1)) return false;
  for (std::int32_t c = 1; c + 1 < b.cols; ++c)
    if (!ok(0, c) || !ok(b.rows - 1, c)) return false;
  for (std::int32_t r = 1; r + 1 < b.rows; ++r)
    if (!ok(r, 0) || !ok(r, b.cols - 1)) return false;
  return true;
}

/// Places the free poses of s (header comment). False when one does not fit in 300 draws.
inline bool rs_place_poses(random_sensor& s, rng& g, const random_sensor_ranges& r) noexcept {
  const calib::plane& lc = s.truth.laser_in_camera;
  const Eigen::Vector2d nn(lc.n.x(), lc.n.y());  // |nn| = cos(alpha) >= cos(80 deg): never degenerate
  const Eigen::Vector2d along = Eigen::Vector2d(-nn.y(), nn.x()).normalized();
  const double half_field = std::fmin(0.5 * s.truth.image_width_px / s.truth.camera.fx_px,
                                      0.5 * s.truth.image_height_px / s.truth.camera.fy_px);
  const double wb = (s.board.cols - 1) * s.board.pitch_mm, hb = (s.board.rows - 1) * s.board.pitch_mm;
  const Eigen::Vector3d centre_b(0.5 * wb, 0.5 * hb, 0.0);
  Eigen::Matrix3d facing = Eigen::Matrix3d::Identity();  // board X -> x, Y -> -y, Z -> -z: faces the camera
  facing(1, 1) = -1.0;
  facing(2, 2) = -1.0;
  constexpr int attempts = 300;
  for (std::int32_t k = 0; k < s.pose_count; ++k) {
    bool placed = false;
    for (int a = 0; a < attempts && !placed; ++a) {
      // The first third at full range, then tilt and offsets shrink towards a facing board at
      // the stand-off, which fits by construction of the coverage.
      const double sh = a < attempts / 3 ? 1.0 : 1.0 - 0.8 * (a - attempts / 3) / (2.0 * attempts / 3);
      const double tilt = r.pose_tilt_max_deg * rs_deg * g.uniform(0.3, 1.0) * sh;
      const double axis_dir = g.uniform(0.0, 2.0 * rs_pi);
      const double spin = g.uniform(-rs_pi, rs_pi);
      const double depth = s.standoff_mm * (1.0 + g.uniform(-0.1, 0.3) * sh);
      const double offset = g.uniform(-0.25, 0.25) * sh * depth * half_field;
      const Eigen::Vector3d anchor = centre_b + Eigen::Vector3d(g.uniform(-0.25, 0.25) * wb, g.uniform(-0.25, 0.25) * hb, 0.0) * sh;
      calib::pose p;
      p.R = axis_angle(Eigen::Vector3d::UnitZ(), spin) *
            axis_angle(Eigen::Vector3d(std::cos(axis_dir), std::sin(axis_dir), 0.0), tilt) * facing;
      // The anchor goes onto the laser plane at this depth, offset along the stripe: the laser
      // then crosses the board through the anchor.
      const Eigen::Vector2d foot = nn * ((lc.d_mm - lc.n.z() * depth) / nn.squaredNorm()) + offset * along;
      p.t_mm = Eigen::Vector3d(foot.x(), foot.y(), depth) - p.R * anchor;
      placed = rs_all_dots_inside(s, p) && rs_stripe_points(s, p) >= rs_min_stripe_points;
      if (placed) s.board_to_camera[static_cast<std::size_t>(k)] = p;
    }
    if (!placed) return false;
  }
  return true;
}

}  // namespace detail

/// Draws sensor `seed` from `ranges` (header comment) into `out`. Returns ok; invalid_argument
/// (out unchanged) when validate(ranges) fails; not_found (out unchanged) when no acceptable
/// sensor was found in 64 draws (ranges that cannot be met together, e.g. a board too large to
/// fit any free pose).
inline status draw_random_sensor(std::uint64_t seed, random_sensor& out,
                                 const random_sensor_ranges& ranges = random_sensor_ranges{}) noexcept {
  using namespace detail;
  if (validate(ranges) != status::ok) return status::invalid_argument;
  const random_sensor_ranges& r = ranges;
  rng g(seed);
  random_sensor s;
  s.seed = seed;
  s.eval_planes = r.eval_planes;
  s.eval_points_per_plane = r.eval_points_per_plane;
  for (int attempt = 0; attempt < 64; ++attempt) {
    if (attempt > 0) ++s.geometry_redraws;
    // Camera.
    const std::int32_t* fmt = random_sensor_format_px[g.uniform_below(static_cast<std::uint32_t>(random_sensor_image_formats))];
    const std::int32_t w = fmt[0], h = fmt[1];
    calib::camera_intrinsics cam;
    s.hfov_deg = g.uniform(r.hfov_min_deg, r.hfov_max_deg);
    cam.fx_px = 0.5 * w / std::tan(0.5 * s.hfov_deg * rs_deg);
    cam.fy_px = cam.fx_px * (1.0 + g.uniform(-r.fy_rel_max, r.fy_rel_max));
    cam.cx_px = 0.5 * (w - 1) + g.uniform(-r.principal_rel_max, r.principal_rel_max) * w;
    cam.cy_px = 0.5 * (h - 1) + g.uniform(-r.principal_rel_max, r.principal_rel_max) * h;
    bool lens_ok = false;
    for (int k = 0; k < 100 && !lens_ok; ++k) {
      cam.k1 = g.uniform(-r.k1_max, r.k1_max);
      const double a = std::fabs(cam.k1);
      cam.k2 = g.uniform(-r.k2_rel_max, r.k2_rel_max) * a;
      cam.k3 = g.uniform(-r.k3_rel_max, r.k3_rel_max) * a;
      cam.p1 = g.uniform(-r.p_max, r.p_max);
      cam.p2 = g.uniform(-r.p_max, r.p_max);
      lens_ok = rs_lens_invertible(cam, w, h, r.min_fold_det);
      if (!lens_ok) ++s.lens_redraws;
    }
    if (!lens_ok) continue;
    s.truth.camera = cam;
    s.truth.image_width_px = w;
    s.truth.image_height_px = h;

    // Sensor geometry, board, lift and noise.
    s.standoff_mm = g.uniform(r.standoff_min_mm, r.standoff_max_mm);
    s.triangulation_deg = g.uniform(r.triangulation_min_deg, r.triangulation_max_deg);
    s.camera_tilt_deg = g.uniform(0.0, 1.0) * s.triangulation_deg;
    s.camera_roll_deg = g.uniform(0.0, 360.0);
    s.stripe_angle_deg = g.uniform(0.0, 180.0);
    s.board.rows = g.uniform_int(r.board_side_min, r.board_side_max);
    {
      // cols within board_aspect_max of rows (the 1e-9 keeps an exact 1.5:1 inside).
      const auto lo = static_cast<std::int32_t>(std::ceil(s.board.rows / r.board_aspect_max - 1e-9));
      const auto hi = static_cast<std::int32_t>(std::floor(s.board.rows * r.board_aspect_max + 1e-9));
      s.board.cols = g.uniform_int(lo > r.board_side_min ? lo : r.board_side_min, hi < r.board_side_max ? hi : r.board_side_max);
    }
    s.coverage = g.uniform(r.coverage_min, r.coverage_max);
    const double dot_rel = g.uniform(r.dot_rel_min, r.dot_rel_max);
    s.lift_mm = g.uniform(r.lift_min_mm, r.lift_max_mm);
    s.lift_steps = g.uniform_int(r.steps_min, r.steps_max);
    s.pose_count = g.uniform_int(r.poses_min, r.poses_max);
    const double tx = g.uniform(-0.15, 0.15), ty = g.uniform(-0.15, 0.15);
    s.sigma_dot_px = g.uniform(r.sigma_dot_min_px, r.sigma_dot_max_px);
    s.sigma_stripe_px = g.uniform(r.sigma_stripe_min_px, r.sigma_stripe_max_px);
    s.stripe_spacing_px = g.uniform(r.stripe_spacing_min_px, r.stripe_spacing_max_px);
    const double min_field_mm = s.standoff_mm * std::fmin(w / cam.fx_px, h / cam.fy_px);
    const double diag_cells = std::hypot(s.board.cols - 1.0, s.board.rows - 1.0);

    bool fits = false;
    for (int k = 0; k < 24 && !fits; ++k) {
      if (k > 0) ++s.geometry_redraws;
      s.board.pitch_mm = s.coverage * min_field_mm / diag_cells;
      s.board.dot_diameter_mm = dot_rel * s.board.pitch_mm;
      const double wb = (s.board.cols - 1) * s.board.pitch_mm, hb = (s.board.rows - 1) * s.board.pitch_mm;
      // T: where the stripe crosses the board at mid-lift, near the board's centre.
      const Eigen::Vector3d T((0.5 + tx) * wb, (0.5 + ty) * hb, 0.5 * s.lift_mm);
      const double phi = s.stripe_angle_deg * rs_deg;
      const Eigen::Vector3d d(std::cos(phi), std::sin(phi), 0.0), m(-std::sin(phi), std::cos(phi), 0.0);
      const Eigen::Vector3d Z = Eigen::Vector3d::UnitZ();
      const double tc = s.camera_tilt_deg * rs_deg, tl = (s.triangulation_deg - s.camera_tilt_deg) * rs_deg;
      const Eigen::Vector3d axis = -std::cos(tc) * Z + std::sin(tc) * m;      // the camera looks down
      const Eigen::Vector3d laser_down = -std::cos(tl) * Z - std::sin(tl) * m;  // tilted the other way
      const Eigen::Vector3d eye = T - s.standoff_mm * axis;
      const double roll = s.camera_roll_deg * rs_deg;
      const Eigen::Vector3d xc = std::cos(roll) * d + std::sin(roll) * axis.cross(d);
      const Eigen::Vector3d yc = axis.cross(xc);
      calib::pose wc;
      wc.R.row(0) = xc.transpose();
      wc.R.row(1) = yc.transpose();
      wc.R.row(2) = axis.transpose();
      wc.t_mm = -(wc.R * eye);
      s.truth.world_to_camera = wc;
      s.laser_in_world.n = d.cross(laser_down).normalized();
      s.laser_in_world.d_mm = s.laser_in_world.n.dot(T);
      calib::plane lc = transform_plane(wc, s.laser_in_world);
      if (lc.d_mm < 0.0) { lc.n = -lc.n; lc.d_mm = -lc.d_mm; }  // laser_plane.hpp's orientation
      s.truth.laser_in_camera = lc;
      const int why = rs_check_lift(s);
      if (why == 0) {
        fits = true;
      } else if (why == 1) {
        s.coverage *= 0.9;
        if (s.coverage < 0.7 * r.coverage_min) break;
      } else {
        if (s.lift_mm <= r.lift_min_mm) break;
        s.lift_mm = std::fmax(r.lift_min_mm, 0.75 * s.lift_mm);
      }
    }
    if (!fits) continue;
    rng pose_rng(rs_sub_seed(seed, 1));
    if (!rs_place_poses(s, pose_rng, r)) continue;
    out = s;
    return status::ok;
  }
  return status::not_found;
}

/// The lifting-platform observations of s: per step the dots wholly inside the image and the
/// stripe centres on the board, with noise. Always ok (the sizes fit the capacities).
inline status make_lift_observations(const random_sensor& s, random_sensor_lift& out) noexcept {
  rng g(detail::rs_sub_seed(s.seed, 2));
  out.step_count = s.lift_steps;
  for (std::int32_t i = 0; i < s.lift_steps; ++i) {
    out.z_mm[i] = s.lift_z_mm(i);
    detail::rs_image(s, s.lift_board_to_camera(i), g, out.steps[i], true);
  }
  return status::ok;
}

/// The two-step observations of s: per free pose its dots and stripe centres, and the dots of
/// the world pose (the board at lifting step 0), with noise. Always ok.
inline status make_pose_observations(const random_sensor& s, random_sensor_poses& out) noexcept {
  rng g(detail::rs_sub_seed(s.seed, 3));
  out.pose_count = s.pose_count;
  for (std::int32_t k = 0; k < s.pose_count; ++k)
    detail::rs_image(s, s.board_to_camera[static_cast<std::size_t>(k)], g, out.poses[k], true);
  // The world board: dots only (its laser image is not used by the method).
  out.world_dot_count = 0;
  const calib::pose p = s.lift_board_to_camera(0);
  for (std::int32_t r = 0; r < s.board.rows; ++r)
    for (std::int32_t c = 0; c < s.board.cols; ++c) {
      double u = 0.0, v = 0.0;
      if (!detail::rs_dot_pixel(s.truth.camera, s.truth.image_width_px, s.truth.image_height_px, s.board, p, r, c, u, v))
        continue;
      const double nu = g.normal(0.0, s.sigma_dot_px), nv = g.normal(0.0, s.sigma_dot_px);
      out.world_dots[out.world_dot_count++] =
          calib::board_dot{static_cast<std::int16_t>(r), static_cast<std::int16_t>(c), u + nu, v + nv};
    }
  return status::ok;
}

/// The evaluation set of s: on eval_planes planes evenly over [0, lift] (one plane: mid-lift),
/// eval_points_per_plane points evenly along the visible part of the stripe within the board's
/// dot rectangle, each with its noisy pixel (sigma_stripe_px per coordinate) and its true world
/// point. Returns ok, or not_found when some plane has no visible stripe (not for a sensor that
/// draw_random_sensor accepted: its lifting steps span the same range).
inline status make_evaluation(const random_sensor& s, random_sensor_eval& out) noexcept {
  rng g(detail::rs_sub_seed(s.seed, 4));
  out.planes = s.eval_planes;
  out.count = 0;
  for (std::int32_t k = 0; k < s.eval_planes; ++k) {
    const double z = s.eval_planes > 1 ? s.lift_mm * k / (s.eval_planes - 1.0) : 0.5 * s.lift_mm;
    out.plane_z_mm[k] = z;
    calib::pose p = s.truth.world_to_camera;
    p.t_mm += p.R.col(2) * z;
    Eigen::Vector2d p0, dir;
    double s0 = 0.0, s1 = 0.0;
    if (!detail::rs_laser_on_board(s.truth.laser_in_camera, p, s.board, p0, dir, s0, s1)) return status::not_found;
    const std::size_t n = detail::rs_sample_segment(
        s.truth.camera, s.truth.image_width_px, s.truth.image_height_px, p, p0, dir, s0, s1,
        static_cast<std::size_t>(s.eval_points_per_plane), 0.0, static_cast<std::size_t>(s.eval_points_per_plane),
        [&](double x, double y, double u, double v) noexcept {
          const double nu = g.normal(0.0, s.sigma_stripe_px), nv = g.normal(0.0, s.sigma_stripe_px);
          out.points[out.count++] = random_sensor_eval_point{u + nu, v + nv, x, y, z};
        });
    if (n == 0) return status::not_found;
  }
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_RANDOM_SENSOR_HPP
