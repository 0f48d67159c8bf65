// ridgeline: board frames for the rotating-laser calibration (calib/rotating_laser.hpp): a dot
// board at a pose, lit (sim/calib_render.hpp's board image), and the laser line of frame n of
// a sweep::rotating_laser on it (render_laser_image's Gaussian sheet, light off), with the
// truth; and a random geometry (camera, laser, board poses) for tests and benchmarks.
//
// The laser line is drawn with render_laser_image, whose truth is per image column: the
// random geometry turns the laser about an axis near the camera's x axis, so every line runs
// across the columns (extract along stripe_axis::cols).
#ifndef RIDGELINE_SIM_SWEEP_BOARD_HPP
#define RIDGELINE_SIM_SWEEP_BOARD_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline::sim {

/// A frame_plane as the calibration's plane type.
inline calib::plane to_calib_plane(const sweep::frame_plane& p) noexcept {
  calib::plane q;
  q.n = Eigen::Vector3d(p.n[0], p.n[1], p.n[2]);
  q.d_mm = p.d_mm;
  return q;
}

/// Renders frame `frame` of the sweep `laser` on the board at `board_to_camera` (laser on,
/// light off: render_laser_image with the frame's plane), truth per image column as there.
/// Returns what render_laser_image returns (invalid_argument for a plane parallel to the board).
template <typename Pixel>
status render_sweep_board_frame(const calib_scene& s, const calib::pose& board_to_camera,
                                const sweep::rotating_laser& laser, std::int32_t frame, std::uint64_t seed,
                                mutable_image_view<Pixel> out, stripe_truth* truth, std::size_t truth_count) noexcept {
  return render_laser_image(s, board_to_camera, to_calib_plane(sweep::plane_of_frame(laser, frame)), seed, out, truth,
                            truth_count);
}

/// Capacity of sweep_board_setup's poses.
inline constexpr std::int32_t max_sweep_board_poses = 16;

/// A random calibration set-up: the scene (camera, board, looks), the laser and the poses.
struct sweep_board_setup {
  calib_scene scene{};
  sweep::rotating_laser laser{};
  std::int32_t frames = 0;  ///< frames 0 .. frames - 1 of the sweep
  std::int32_t pose_count = 0;
  std::array<calib::pose, max_sweep_board_poses> board_to_camera{};
};

/// Draws a set-up at random: a width x height camera with f 600..2000 px (scaled by
/// width / 640), the principal point within 3 % of the centre, k1 in -0.15..0.1, k2 0..0.05,
/// p1, p2 within 1e-3; a board working distance of 250..600 mm; a dot board sized to
/// fill about 50 % of the view width there; the laser's axis 40..150 mm above or below the
/// camera (offset along y, -20..20 mm along x and z) and turned from the camera's x axis by up
/// to 12 degrees; `frames` frames whose lines sweep over the middle 60 % of the view height at
/// the working distance (a board_rows x board_cols board, 7 x 9 by default); `poses` board poses tilted by 10..30 degrees, at 0.85..1.15 times the
/// distance, every dot inside the image with a 4 px margin. Returns invalid_argument for
/// poses outside 2..max_sweep_board_poses or frames < 2, not_found when a pose could not be
/// placed in 200 draws.
inline status make_sweep_board_setup(std::uint64_t seed, std::int32_t width_px, std::int32_t height_px,
                                     std::int32_t frames, std::int32_t poses, sweep_board_setup& out,
                                     std::int32_t board_rows = 7, std::int32_t board_cols = 9) noexcept {
  if (poses < 2 || poses > max_sweep_board_poses || frames < 2 || width_px < 64 || height_px < 48 || board_rows < 3 ||
      board_cols < 3 || board_rows * board_cols > max_scene_dots)
    return status::invalid_argument;
  rng r(seed);
  const double deg = 3.14159265358979323846 / 180.0;
  sweep_board_setup su;
  calib_scene& s = su.scene;
  s = default_calib_scene(width_px, height_px);
  const double f = r.uniform(600.0, 2000.0) * width_px / 640.0;
  s.camera.fx_px = f;
  s.camera.fy_px = f * r.uniform(0.995, 1.005);
  s.camera.cx_px = 0.5 * (width_px - 1) + r.uniform(-0.03, 0.03) * width_px;
  s.camera.cy_px = 0.5 * (height_px - 1) + r.uniform(-0.03, 0.03) * height_px;
  s.camera.k1 = r.uniform(-0.15, 0.1);
  s.camera.k2 = r.uniform(0.0, 0.05);
  s.camera.k3 = 0.0;
  s.camera.p1 = r.uniform(-1e-3, 1e-3);
  s.camera.p2 = r.uniform(-1e-3, 1e-3);
  const double dist = r.uniform(250.0, 600.0);
  const double view_w_mm = width_px * dist / f;
  const double view_h_mm = height_px * dist / f;
  s.board.rows = board_rows;
  s.board.cols = board_cols;
  s.board.pitch_mm = 0.6 * view_w_mm / (s.board.cols - 1) * 0.85;
  s.board.dot_diameter_mm = 0.5 * s.board.pitch_mm;

  // The laser: axis near the camera's x axis, offset along y.
  const double side = r.uniform01() < 0.5 ? -1.0 : 1.0;
  const Eigen::Vector3d L(r.uniform(-20.0, 20.0), side * r.uniform(40.0, 150.0), r.uniform(-20.0, 20.0));
  const double tilt = r.uniform(0.0, 12.0) * deg;
  const double az = r.uniform(0.0, 360.0) * deg;
  const Eigen::Vector3d perp(0.0, std::cos(az), std::sin(az));
  const Eigen::Vector3d k = (std::cos(tilt) * Eigen::Vector3d::UnitX() + std::sin(tilt) * perp).normalized();
  // Frame 0's line through (0, -0.3 H, dist), the last frame's through (0, +0.3 H, dist).
  const Eigen::Vector3d t0(0.0, -0.3 * view_h_mm, dist), t1(0.0, 0.3 * view_h_mm, dist);
  const Eigen::Vector3d n0 = k.cross(t0 - L).normalized();
  const Eigen::Vector3d n1 = k.cross(t1 - L).normalized();
  const double sweep_rad = std::atan2(k.cross(n0).dot(n1), n0.dot(n1));
  for (int i = 0; i < 3; ++i) {
    su.laser.axis_point_mm[i] = L(i);
    su.laser.axis_dir[i] = k(i);
    su.laser.normal_at_zero[i] = n0(i);
  }
  const double a0 = r.uniform(-0.3, 0.3);  // a reference normal away from frame 0's
  {
    const Eigen::Vector3d nz = std::cos(-a0) * n0 + std::sin(-a0) * k.cross(n0);
    for (int i = 0; i < 3; ++i) su.laser.normal_at_zero[i] = nz(i);
  }
  su.laser.angle0_rad = a0;
  su.laser.step_rad = sweep_rad / (frames - 1);
  su.frames = frames;

  // The board poses.
  const Eigen::Vector3d centre_b(0.5 * (s.board.cols - 1) * s.board.pitch_mm, 0.5 * (s.board.rows - 1) * s.board.pitch_mm,
                                 0.0);
  Eigen::Matrix3d facing = Eigen::Matrix3d::Identity();
  facing(1, 1) = -1.0;
  facing(2, 2) = -1.0;
  const double margin = 4.0 + 3.0 * s.board_look.blur_sigma_px;
  su.pose_count = poses;
  for (std::int32_t p = 0; p < poses; ++p) {
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      const double tl = r.uniform(10.0, 30.0) * deg;
      const double axis_angle_rad = 137.5 * deg * p + r.uniform(-20.0, 20.0) * deg;
      const Eigen::Vector3d axis(std::cos(axis_angle_rad), std::sin(axis_angle_rad), 0.0);
      const double spin = r.uniform(-10.0, 10.0) * deg;
      const double d = dist * r.uniform(0.85, 1.15);
      const double shrink = attempt < 100 ? 1.0 : 0.4;
      calib::pose q;
      q.R = axis_angle(Eigen::Vector3d::UnitZ(), spin) * axis_angle(axis, tl) * facing;
      q.t_mm = d * Eigen::Vector3d(r.uniform(-0.05, 0.05) * shrink, r.uniform(-0.04, 0.04) * shrink, 1.0).normalized() -
               q.R * centre_b;
      if (all_dots_inside(s, q, margin)) {
        su.board_to_camera[static_cast<std::size_t>(p)] = q;
        placed = true;
      }
    }
    if (!placed) return status::not_found;
  }
  out = su;
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SWEEP_BOARD_HPP
