// ridgeline: board poses in front of the calibration scene's camera (sim/calib_scene.hpp) for
// the classic two-step calibration.
#ifndef RIDGELINE_SIM_CALIB_POSES_HPP
#define RIDGELINE_SIM_CALIB_POSES_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// Capacity of free_pose_sequence.
inline constexpr std::int32_t max_free_poses = 64;

/// Board poses for the classic two-step calibration: board -> camera poses, and the laser
/// plane in the CAMERA frame (the scene's laser, fixed to the camera). The world frame of that
/// method is defined by the board lying on the platform at Z = 0: lift_board_to_camera(s, 0)
/// and its image render_lift_board(s, 0, ...).
struct free_pose_sequence {
  std::int32_t count = 0;
  std::array<calib::pose, max_free_poses> board_to_camera{};
  calib::plane laser_in_camera{};
};

/// Makes `count` (1..max_free_poses; >= 15 for a two-step calibration) board poses: the board
/// faces the camera, tilted by up to 30 degrees (pose k: 12 + 18 * (k mod 3) / 2 degrees, about
/// an axis turning by 137.5 degrees per pose), rotated in its plane by up to +-15 degrees,
/// at 0.85..1.15 times the scene's camera-to-board distance, shifted across the view; a pose is
/// redrawn until every dot is inside the image with a margin of 4 px + 3 blur sigma. Returns
/// invalid_argument (out unchanged) for a bad count or scene, not_found when some pose could not
/// be placed in 200 draws (a board too large for the view).
inline status make_free_poses(const calib_scene& s, std::int32_t count, std::uint64_t seed,
                              free_pose_sequence& out) noexcept {
  if (validate(s) != status::ok || count < 1 || count > max_free_poses) return status::invalid_argument;
  free_pose_sequence seq;
  seq.count = count;
  seq.laser_in_camera = laser_in_camera(s);
  rng r(seed);
  const double deg = 3.14159265358979323846 / 180.0;
  const Eigen::Vector3d centre_b(0.5 * (s.board.cols - 1) * s.board.pitch_mm,
                                 0.5 * (s.board.rows - 1) * s.board.pitch_mm, 0.0);
  const calib::pose nominal = lift_board_to_camera(s, 0);
  const double dist0 = apply(nominal, centre_b).norm();
  Eigen::Matrix3d facing = Eigen::Matrix3d::Identity();  // board X -> x, Y -> -y, Z -> -z
  facing(1, 1) = -1.0;
  facing(2, 2) = -1.0;
  const double margin = 4.0 + 3.0 * s.board_look.blur_sigma_px;
  for (std::int32_t k = 0; k < count; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      const double shrink = attempt < 100 ? 1.0 : 0.5;  // later draws stay nearer the centre
      const double tilt = (12.0 + 9.0 * (k % 3)) * deg * (attempt < 150 ? 1.0 : 0.7);
      const double axis_angle_rad = 137.5 * deg * k + r.uniform(-10.0, 10.0) * deg;
      const Eigen::Vector3d axis(std::cos(axis_angle_rad), std::sin(axis_angle_rad), 0.0);
      const double spin = r.uniform(-15.0, 15.0) * deg;
      const double dist = dist0 * r.uniform(0.85, 1.15);
      const double ox = r.uniform(-0.12, 0.12) * shrink;
      const double oy = r.uniform(-0.09, 0.09) * shrink;
      calib::pose p;
      p.R = axis_angle(Eigen::Vector3d::UnitZ(), spin) * axis_angle(axis, tilt) * facing;
      p.t_mm = dist * Eigen::Vector3d(ox, oy, 1.0).normalized() - p.R * centre_b;
      if (all_dots_inside(s, p, margin)) {
        seq.board_to_camera[static_cast<std::size_t>(k)] = p;
        placed = true;
      }
    }
    if (!placed) return status::not_found;
  }
  out = seq;
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CALIB_POSES_HPP
