// ridgeline: simulated stereo calibration data (issue 14 item 4): a random pair of cameras
// (stereo::stereo_rig) and board poses that both cameras see, rendered per camera by the
// calibration simulator (sim/calib_render.hpp: render_board_image), so that
// calib/stereo_calibrate.hpp and `ridgeline stereo-calibrate` can be checked against a known
// rig on scenes drawn at random.
//
// The rig: two cameras on a baseline of 60..200 mm, both turned in (toe-in) towards a point on
// the bisector at the working distance (400..1200 mm, at least 3.5 baselines) by 0.5..1.2 times
// the converging angle, rolled by up to +-3 degrees and pitched by up to +-1 degree each, the
// right camera's centre off the baseline by up to +-3 mm; focal lengths 900..1700 px per 640 px
// of image width (fy within 1 % of fx), principal point within 3 % of the width of the centre,
// k1 in -0.25..0.1, k2 in -0.1..0.1, p1, p2 within +-1e-3, k3 = 0. The world frame is the left
// camera's. The board (calib::dot_grid_board): 5..8 rows, 6..10 columns, its width 30..45 % of
// the view's width at the working distance, dots 40..55 % of the pitch.
#ifndef RIDGELINE_SIM_STEREO_BOARD_HPP
#define RIDGELINE_SIM_STEREO_BOARD_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"

namespace ridgeline::sim {

/// How make_stereo_board_poses draws the board poses. The defaults keep the board near the
/// middle of the common view; a calibration that must hold over the whole image (the grid
/// stereo benchmark's, issue 14) spreads the poses across the view and tilts them further: the
/// principal points and the relative rotation are told apart only by dots far from the centre
/// seen at steep angles, and their error moves every triangulated point alike.
struct board_pose_draw {
  double max_tilt_deg = 35.0;  ///< tilt 10..max_tilt_deg degrees about a random in-plane axis
  /// The board centre's shift across the view, up to this fraction of its distance in x and
  /// 0.8 of it in y.
  double max_shift = 0.10;
};

/// A stereo rig and the board it is calibrated with.
struct stereo_board_scene {
  stereo::stereo_rig rig{};
  calib::dot_grid_board board{};
  board_appearance look{};
  double distance_mm = 800.0;  ///< working distance: the board poses are drawn around it
  /// The rig frame (cameras on its X axis, symmetric about its origin, Z along the bisector)
  /// to the left camera: where the board poses are drawn.
  calib::pose rig_to_left{};
  board_pose_draw draw{};  ///< how make_stereo_board_poses draws the poses
};

/// The calibration simulator's scene of one camera of `s` (0 left, 1 right): its intrinsics,
/// image size, the board and its look (the lifting platform and laser are not used).
inline calib_scene camera_scene(const stereo_board_scene& s, int side) noexcept {
  calib_scene c = default_calib_scene(side == 0 ? s.rig.left.width_px : s.rig.right.width_px,
                                      side == 0 ? s.rig.left.height_px : s.rig.right.height_px);
  c.camera = side == 0 ? s.rig.left.camera : s.rig.right.camera;
  c.board = s.board;
  c.board_look = s.look;
  return c;
}

/// The board -> camera pose of `side` for a board -> left pose.
inline calib::pose board_to_camera(const stereo_board_scene& s, const calib::pose& board_to_left, int side) noexcept {
  return side == 0 ? board_to_left : compose(board_to_left, s.rig.right_from_left);
}

/// A random rig (see the header comment) for images of width_px x height_px (both cameras).
inline stereo_board_scene random_stereo_board_scene(std::uint64_t seed, std::int32_t width_px = 640,
                                                    std::int32_t height_px = 480) noexcept {
  rng r(seed);
  const double deg = 3.14159265358979323846 / 180.0;
  stereo_board_scene s;
  const double baseline = r.uniform(60.0, 200.0);
  s.distance_mm = std::fmax(3.5 * baseline, r.uniform(400.0, 1200.0));
  const double f_per_640 = r.uniform(900.0, 1700.0);
  const double scale = width_px / 640.0;
  for (int side = 0; side < 2; ++side) {
    stereo::camera_view& v = side == 0 ? s.rig.left : s.rig.right;
    v.width_px = width_px;
    v.height_px = height_px;
    v.camera.fx_px = f_per_640 * scale * r.uniform(0.97, 1.03);
    v.camera.fy_px = v.camera.fx_px * r.uniform(0.99, 1.01);
    v.camera.cx_px = 0.5 * (width_px - 1) + r.uniform(-0.03, 0.03) * width_px;
    v.camera.cy_px = 0.5 * (height_px - 1) + r.uniform(-0.03, 0.03) * width_px;
    v.camera.k1 = r.uniform(-0.25, 0.1);
    v.camera.k2 = r.uniform(-0.1, 0.1);
    v.camera.k3 = 0.0;
    v.camera.p1 = r.uniform(-1e-3, 1e-3);
    v.camera.p2 = r.uniform(-1e-3, 1e-3);
  }
  // Rig frame -> camera: centre at (-+B/2, 0, 0) (+ an offset for the right one), turned in.
  const double converge = std::atan2(0.5 * baseline, s.distance_mm);
  const double toe = converge * r.uniform(0.5, 1.2);
  calib::pose cam[2];
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;  // the left camera turns to +X, the right to -X
    Eigen::Vector3d centre(-sign * 0.5 * baseline, 0.0, 0.0);
    if (side == 1) centre += Eigen::Vector3d(r.uniform(-3.0, 3.0), r.uniform(-3.0, 3.0), r.uniform(-3.0, 3.0));
    // Camera -> rig rotation: yaw about Y (toe-in), pitch about X, roll about the axis.
    const Eigen::Matrix3d cam_to_rig = axis_angle(Eigen::Vector3d::UnitY(), sign * toe * r.uniform(0.9, 1.1)) *
                                       axis_angle(Eigen::Vector3d::UnitX(), r.uniform(-1.0, 1.0) * deg) *
                                       axis_angle(Eigen::Vector3d::UnitZ(), r.uniform(-3.0, 3.0) * deg);
    cam[side].R = cam_to_rig.transpose();
    cam[side].t_mm = -(cam[side].R * centre);
  }
  s.rig_to_left = cam[0];
  // right_from_left = rig -> right after left -> rig.
  calib::pose left_to_rig;
  left_to_rig.R = cam[0].R.transpose();
  left_to_rig.t_mm = -(left_to_rig.R * cam[0].t_mm);
  s.rig.right_from_left = compose(left_to_rig, cam[1]);
  // The board.
  s.board.rows = r.uniform_int(5, 8);
  s.board.cols = r.uniform_int(6, 10);
  const double view_width_mm = s.distance_mm * width_px / s.rig.left.camera.fx_px;
  s.board.pitch_mm = r.uniform(0.30, 0.45) * view_width_mm / (s.board.cols - 1);
  s.board.dot_diameter_mm = r.uniform(0.40, 0.55) * s.board.pitch_mm;
  return s;
}

/// `count` board -> left poses that both cameras see whole: the board faces the rig, tilted by
/// 10..`s.draw.max_tilt_deg` degrees about a random axis, turned in its plane by up to +-20
/// degrees, its centre at 0.85..1.15 times the working distance and shifted across the view by
/// up to `s.draw.max_shift` (x) and 0.8 of that (y) times the distance; a pose is drawn again
/// until every dot is inside both images with a margin of 4 px + 3 blur sigma (later draws tilt
/// and shift less). Returns invalid_argument for a count < 1, a tilt outside 10..80 degrees, a
/// shift outside 0..1 or a scene the simulator rejects, not_found when a pose could not be
/// placed in 300 draws.
inline status make_stereo_board_poses(const stereo_board_scene& s, std::int32_t count, std::uint64_t seed,
                                      calib::pose* board_to_left) noexcept {
  const calib_scene cs[2] = {camera_scene(s, 0), camera_scene(s, 1)};
  if (count < 1 || board_to_left == nullptr || validate(cs[0]) != status::ok || validate(cs[1]) != status::ok ||
      !(s.draw.max_tilt_deg >= 10.0 && s.draw.max_tilt_deg <= 80.0) || !(s.draw.max_shift >= 0.0 && s.draw.max_shift <= 1.0))
    return status::invalid_argument;
  rng r(seed);
  const double deg = 3.14159265358979323846 / 180.0;
  const Eigen::Vector3d centre_b(0.5 * (s.board.cols - 1) * s.board.pitch_mm, 0.5 * (s.board.rows - 1) * s.board.pitch_mm, 0.0);
  Eigen::Matrix3d facing = Eigen::Matrix3d::Identity();  // board X -> x, Y -> -y, Z -> -z (towards the rig)
  facing(1, 1) = -1.0;
  facing(2, 2) = -1.0;
  const double margin = 4.0 + 3.0 * s.look.blur_sigma_px;
  for (std::int32_t k = 0; k < count; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < 300 && !placed; ++attempt) {
      const double shrink = attempt < 150 ? 1.0 : 0.4;
      const double tilt = r.uniform(10.0, s.draw.max_tilt_deg) * deg * (attempt < 200 ? 1.0 : 0.6);
      const double axis_angle_rad = r.uniform(0.0, 360.0) * deg;
      const Eigen::Vector3d axis(std::cos(axis_angle_rad), std::sin(axis_angle_rad), 0.0);
      const double spin = r.uniform(-20.0, 20.0) * deg;
      const double dist = s.distance_mm * r.uniform(0.85, 1.15);
      const double ox = r.uniform(-s.draw.max_shift, s.draw.max_shift) * shrink;
      const double oy = r.uniform(-0.8 * s.draw.max_shift, 0.8 * s.draw.max_shift) * shrink;
      calib::pose board_to_rig;
      board_to_rig.R = axis_angle(Eigen::Vector3d::UnitZ(), spin) * axis_angle(axis, tilt) * facing;
      board_to_rig.t_mm = dist * Eigen::Vector3d(ox, oy, 1.0) - board_to_rig.R * centre_b;
      const calib::pose p = compose(board_to_rig, s.rig_to_left);
      if (all_dots_inside(cs[0], p, margin) && all_dots_inside(cs[1], board_to_camera(s, p, 1), margin)) {
        board_to_left[k] = p;
        placed = true;
      }
    }
    if (!placed) return status::not_found;
  }
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_STEREO_BOARD_HPP
