// Synthetic calibration data for the calib tests: a known camera, pose and laser plane, board
// dots and stripe centres projected from them, with Gaussian pixel noise. No heap.
#ifndef RIDGELINE_TESTS_CALIB_CALIB_FIXTURE_HPP
#define RIDGELINE_TESTS_CALIB_CALIB_FIXTURE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/types.hpp"

namespace calib_fixture {

using namespace ridgeline::calib;

/// A small, allocation-free Gaussian generator (xorshift64* and Box-Muller).
struct gauss {
  std::uint64_t s;
  explicit gauss(std::uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
  double uniform() {
    s ^= s >> 12; s ^= s << 25; s ^= s >> 27;
    return (static_cast<double>((s * 2685821657736338717ull) >> 11) + 0.5) / 9007199254740992.0;
  }
  double operator()() {
    const double a = uniform(), b = uniform();
    return std::sqrt(-2.0 * std::log(a)) * std::cos(6.283185307179586 * b);
  }
};

inline camera_intrinsics default_camera() {
  camera_intrinsics c;
  c.fx_px = 800.0; c.fy_px = 796.0; c.cx_px = 322.5; c.cy_px = 237.0;
  c.k1 = -0.08; c.k2 = 0.12; c.k3 = 0.0; c.p1 = 5e-4; c.p2 = -3e-4;
  return c;
}

/// Point targets (diameter 0): the synthetic "detected" dots are projected centres, so the
/// solvers' dot model must be the projected centre too. The ellipse-centre model of circular
/// dots is tested on its own (camera_model_test.cpp) and on rendered images (bench_calibration).
inline dot_grid_board default_board() { return dot_grid_board{11, 15, 8.0, 0.0}; }

/// Camera at `distance` mm from the board centre, tilted by `tilt_deg` about the world X axis.
inline pose look_at(const Eigen::Vector3d& target, double distance, double tilt_deg) {
  const double a = tilt_deg * 3.141592653589793 / 180.0;
  const Eigen::Vector3d C = target + distance * Eigen::Vector3d(0.0, -std::sin(a), std::cos(a));
  // The camera looks down at the platform: optical axis towards the target.
  const Eigen::Vector3d z = (target - C).normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(z) * z;
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  pose p;
  p.R.row(0) = x.transpose();
  p.R.row(1) = y.transpose();
  p.R.row(2) = z.transpose();
  p.t_mm = -p.R * C;
  return p;
}

inline sensor_calibration default_sensor() {
  sensor_calibration s;
  s.camera = default_camera();
  s.world_to_camera = look_at(Eigen::Vector3d(56.0, 40.0, 10.0), 220.0, 30.0);
  // Laser plane in the world: nearly Y = 40, slightly tilted.
  plane w;
  w.n = Eigen::Vector3d(0.02, 1.0, 0.1).normalized();
  w.d_mm = w.n.dot(Eigen::Vector3d(56.0, 40.0, 0.0));
  s.laser_in_camera = transform_plane(w, s.world_to_camera.R, s.world_to_camera.t_mm);
  s.image_width_px = 640;
  s.image_height_px = 480;
  return s;
}

/// The world-frame laser plane of a sensor.
inline plane laser_in_world(const sensor_calibration& s) {
  return transform_plane(s.laser_in_camera, s.world_to_camera.R.transpose(),
                         -s.world_to_camera.R.transpose() * s.world_to_camera.t_mm);
}

inline bool project_world(const sensor_calibration& s, const Eigen::Vector3d& X, double& u, double& v) {
  const ridgeline::result<Eigen::Vector2d> p = project_px(s.camera, to_camera(s.world_to_camera, X));
  if (!p) return false;
  u = p->x();
  v = p->y();
  return u >= 0.0 && v >= 0.0 && u <= s.image_width_px - 1.0 && v <= s.image_height_px - 1.0;
}

constexpr std::size_t max_steps = 8;
constexpr std::size_t max_dots = 11 * 15;
constexpr std::size_t max_stripe = 128;

/// A lifting-platform data set (fixed storage).
struct platform_data {
  board_dot dots[max_steps][max_dots];
  image_point stripe[max_steps][max_stripe];
  platform_step steps[max_steps];
  std::size_t step_count = 0;
};

/// Fills `d` with `n_steps` steps at Z = 0, dz, 2 dz, ...; dots with noise sigma_dot_px on u and
/// v, stripe centres every `stripe_dx_mm` with noise sigma_stripe_px on v (the stripe is found
/// per column, so u is exact in a real image; here u is the projected one).
inline void make_platform(platform_data& d, const sensor_calibration& s, std::size_t n_steps, double dz_mm,
                          double sigma_dot_px, double sigma_stripe_px, std::uint64_t seed, double stripe_dx_mm = 2.0) {
  gauss g(seed);
  const dot_grid_board b = default_board();
  const plane lw = laser_in_world(s);
  d.step_count = n_steps;
  for (std::size_t k = 0; k < n_steps; ++k) {
    const double z = dz_mm * static_cast<double>(k);
    std::size_t nd = 0;
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c < b.cols; ++c) {
        double u, v;
        if (!project_world(s, Eigen::Vector3d(c * b.pitch_mm, r * b.pitch_mm, z), u, v)) continue;
        d.dots[k][nd++] = board_dot{static_cast<std::int16_t>(r), static_cast<std::int16_t>(c),
                                    u + sigma_dot_px * g(), v + sigma_dot_px * g()};
      }
    std::size_t ns = 0;
    for (double x = 2.0; x <= (b.cols - 1) * b.pitch_mm - 2.0 && ns < max_stripe; x += stripe_dx_mm) {
      const double y = (lw.d_mm - lw.n.x() * x - lw.n.z() * z) / lw.n.y();
      double u, v;
      if (!project_world(s, Eigen::Vector3d(x, y, z), u, v)) continue;
      d.stripe[k][ns++] = image_point{u, v + sigma_stripe_px * g()};
    }
    d.steps[k] = platform_step{z, d.dots[k], nd, d.stripe[k], ns};
  }
}

}  // namespace calib_fixture

#endif  // RIDGELINE_TESTS_CALIB_CALIB_FIXTURE_HPP
