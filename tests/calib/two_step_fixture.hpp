// Synthetic data for the two-step calibration (two_step.hpp): a known camera and laser plane,
// the board in random free poses, and one board on the platform at Z = 0. No heap.
#ifndef RIDGELINE_TESTS_CALIB_TWO_STEP_FIXTURE_HPP
#define RIDGELINE_TESTS_CALIB_TWO_STEP_FIXTURE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "calib_fixture.hpp"
#include "ridgeline/calib/two_step.hpp"

namespace two_step_fixture {

using namespace ridgeline::calib;

constexpr std::size_t max_poses = 20;
constexpr std::size_t max_dots = 11 * 15;
constexpr std::size_t max_stripe = 80;

struct truth {
  camera_intrinsics camera = calib_fixture::default_camera();
  plane laser{};                   // camera frame
  pose world_to_camera{};
  pose board_to_camera[max_poses];
};

struct data_set {
  board_dot dots[max_poses][max_dots];
  image_point stripe[max_poses][max_stripe];
  board_pose_view views[max_poses];
  board_dot world[max_dots];
  std::size_t world_count = 0;
  std::size_t pose_count = 0;
  truth t{};
};

inline plane default_laser() {
  plane p;
  p.n = Eigen::Vector3d(-0.94, 0.03, 0.34).normalized();
  p.d_mm = p.n.dot(Eigen::Vector3d(0.0, 0.0, 300.0));
  return p;
}

inline bool project(const camera_intrinsics& c, const pose& P, const Eigen::Vector3d& X, double& u, double& v) {
  const ridgeline::result<Eigen::Vector2d> q = project_px(c, to_camera(P, X));
  if (!q) return false;
  u = q->x();
  v = q->y();
  return u >= 0.0 && v >= 0.0 && u <= 639.0 && v <= 479.0;
}

/// `n` random board poses (tilt 15..40 degrees about a random axis, 260..340 mm away), dots
/// with noise sigma_px on u and v, stripe centres every 2 mm along the laser line on the
/// board with noise sigma_px on u (the stripe runs down the image: found per row).
inline void make(data_set& d, std::size_t n, double sigma_px, std::uint64_t seed) {
  calib_fixture::gauss g(seed);
  const dot_grid_board b = calib_fixture::default_board();
  d.t.laser = default_laser();
  d.pose_count = n;
  const Eigen::Vector3d centre(0.5 * (b.cols - 1) * b.pitch_mm, 0.5 * (b.rows - 1) * b.pitch_mm, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double ang = (15.0 + 25.0 * g.uniform()) * 3.141592653589793 / 180.0;
    const double phi = 6.283185307179586 * g.uniform();
    pose P;
    P.R = rotation_from_vector(ang * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0)) *
          rotation_from_vector(Eigen::Vector3d(0.0, 0.0, 0.3 * (g.uniform() - 0.5)));
    const Eigen::Vector3d target(15.0 * (g.uniform() - 0.5), 10.0 * (g.uniform() - 0.5), 260.0 + 80.0 * g.uniform());
    P.t_mm = target - P.R * centre;
    d.t.board_to_camera[k] = P;
    std::size_t nd = 0;
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c < b.cols; ++c) {
        double u, v;
        if (!project(d.t.camera, P, Eigen::Vector3d(c * b.pitch_mm, r * b.pitch_mm, 0.0), u, v)) continue;
        d.dots[k][nd++] = board_dot{static_cast<std::int16_t>(r), static_cast<std::int16_t>(c), u + sigma_px * g(),
                                    v + sigma_px * g()};
      }
    // The laser line on the board: the plane in the board frame, cut with Z = 0.
    const plane lb = transform_plane(d.t.laser, P.R.transpose(), -P.R.transpose() * P.t_mm);
    const Eigen::Vector2d nn(lb.n.x(), lb.n.y());
    const Eigen::Vector2d p0 = nn * (lb.d_mm / nn.squaredNorm());
    const Eigen::Vector2d dir = Eigen::Vector2d(-nn.y(), nn.x()).normalized();
    std::size_t ns = 0;
    for (double s = -200.0; s <= 200.0 && ns < max_stripe; s += 2.0) {
      const Eigen::Vector2d q = p0 + s * dir;
      if (q.x() < 0.0 || q.y() < 0.0 || q.x() > (b.cols - 1) * b.pitch_mm || q.y() > (b.rows - 1) * b.pitch_mm) continue;
      double u, v;
      if (!project(d.t.camera, P, Eigen::Vector3d(q.x(), q.y(), 0.0), u, v)) continue;
      d.stripe[k][ns++] = image_point{u + sigma_px * g(), v};
    }
    d.views[k] = board_pose_view{d.dots[k], nd, d.stripe[k], ns};
  }
  d.t.world_to_camera = calib_fixture::look_at(Eigen::Vector3d(56.0, 40.0, 0.0), 300.0, 20.0);
  d.world_count = 0;
  for (int r = 0; r < b.rows; ++r)
    for (int c = 0; c < b.cols; ++c) {
      double u, v;
      if (!project(d.t.camera, d.t.world_to_camera, Eigen::Vector3d(c * b.pitch_mm, r * b.pitch_mm, 0.0), u, v)) continue;
      d.world[d.world_count++] = board_dot{static_cast<std::int16_t>(r), static_cast<std::int16_t>(c), u + sigma_px * g(),
                                           v + sigma_px * g()};
    }
}

}  // namespace two_step_fixture

#endif  // RIDGELINE_TESTS_CALIB_TWO_STEP_FIXTURE_HPP
