// The classic two-step calibration (two_step.hpp) on synthetic data with known truth.
#include <doctest/doctest.h>

#include <cmath>

#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "two_step_fixture.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_two_step_test {

using namespace ridgeline;
using namespace ridgeline::calib;
using namespace two_step_fixture;

namespace {
data_set data;

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
double rotation_angle(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return vector_from_rotation(A.transpose() * B).norm();
}
Eigen::Matrix<double, 9, 1> intrinsics_vector(const camera_intrinsics& c) {
  Eigen::Matrix<double, 9, 1> v;
  v << c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.k1, c.k2, c.k3, c.p1, c.p2;
  return v;
}
}  // namespace

TEST_CASE("two_step: noise-free data gives the true camera, plane and world pose") {
  make(data, 16, 0.0, 1);
  sensor_calibration cal;
  two_step_report<16> rep;
  REQUIRE(two_step_calibrate<16>(calib_fixture::default_board(), data.views, 16, data.world, data.world_count, 640, 480,
                                 cal, rep) == status::ok);
  MESSAGE("noise-free: rms " << rep.reprojection_rms_px << " px, iterations " << rep.iterations << ", stop "
          << static_cast<int>(rep.stop) << ", Zhang fx " << rep.zhang_initial.fx_px);
  CHECK(rep.reprojection_rms_px < 1e-6);
  CHECK((intrinsics_vector(cal.camera) - intrinsics_vector(data.t.camera)).cwiseAbs().maxCoeff() < 1e-4);
  CHECK(angle_between(cal.laser_in_camera.n, data.t.laser.n) < 1e-7);
  CHECK(std::fabs(cal.laser_in_camera.d_mm - data.t.laser.d_mm) < 1e-5);
  CHECK(rotation_angle(cal.world_to_camera.R, data.t.world_to_camera.R) < 1e-7);
  CHECK((cal.world_to_camera.t_mm - data.t.world_to_camera.t_mm).norm() < 1e-5);
}

TEST_CASE("two_step: noisy data (0.05 px) within the reported uncertainty") {
  const double sigma = 0.05;
  const std::size_t n = 16;
  make(data, n, sigma, 7);
  sensor_calibration cal;
  two_step_report<16> rep;
  // The sigmas of a fixed model (the automatic choice fixes weak terms at 0, with sigma 0).
  two_step_options full;
  full.distortion = distortion_model::full;
  REQUIRE(two_step_calibrate<16>(calib_fixture::default_board(), data.views, n, data.world, data.world_count, 640, 480,
                                 cal, rep, full) == status::ok);
  CHECK(rep.distortion.refits == 0);
  CHECK(rep.passes[0].pass == calib_pass::camera);
  CHECK(rep.passes[rep.pass_count - 1].pass == calib_pass::world_pose);
  // Intrinsics within 4 reported sigma.
  const Eigen::Matrix<double, 9, 1> err = intrinsics_vector(cal.camera) - intrinsics_vector(data.t.camera);
  for (int j = 0; j < 9; ++j) {
    MESSAGE("intrinsic " << j << ": error " << err(j) << ", sigma " << rep.intrinsic_sigma(j));
    CHECK(std::fabs(err(j)) < 4.0 * rep.intrinsic_sigma(j));
  }
  // Reprojection RMS: for a consistent least-squares fit of p parameters to m residuals of
  // variance sigma^2, E[sum e^2] = sigma^2 (m - p); the Euclidean per-dot RMS (m = 2 dots) is
  // sigma sqrt(2) sqrt(1 - p / m). Its relative spread is ~ 1 / sqrt(2 (m - p)) (~1.5% here).
  const double m = 2.0 * static_cast<double>(rep.dots_used), p = rep.free_parameters;
  const double expected = sigma * std::sqrt(2.0) * std::sqrt(1.0 - p / m);
  MESSAGE("reprojection rms " << rep.reprojection_rms_px << " px, expected " << expected << " (m " << m << ", p " << p
          << "), max " << rep.reprojection_max_px << ", iterations " << rep.iterations);
  CHECK(std::fabs(rep.reprojection_rms_px / expected - 1.0) < 0.06);
  CHECK(std::fabs(std::sqrt(rep.s2) / sigma - 1.0) < 0.06);
  // Laser plane: the TLS sigma from the stripe scatter covers the stripe noise only; every
  // pose's board plane adds a tilt error about as large as a single board pose's rotation sigma
  // (the world board's, same noise and size), averaged over the stripe poses.
  const double a_err = angle_between(cal.laser_in_camera.n, data.t.laser.n);
  const double d_err = std::fabs(cal.laser_in_camera.d_mm - data.t.laser.d_mm);
  MESSAGE("laser plane: " << rep.stripe_points_used << " points on " << rep.stripe_poses << " poses, rms "
          << rep.plane_rms_um << " um; angle error " << a_err << " rad (sigma " << rep.plane_sigma_angle_rad
          << "), d error " << d_err << " mm (sigma " << rep.plane_sigma_d_mm << ")");
  const double board_tilt = rep.world_sigma.head<3>().norm();
  const double a_sigma = std::sqrt(rep.plane_sigma_angle_rad * rep.plane_sigma_angle_rad +
                                   board_tilt * board_tilt / static_cast<double>(rep.stripe_poses));
  CHECK(a_err < 4.0 * a_sigma);
  CHECK(d_err < 4.0 * rep.plane_sigma_d_mm);
  // Expected point-plane rms: a stripe u error sigma moves the ray by sigma z / f on the board.
  const double z = 300.0, mm_per_px = z / data.t.camera.fx_px;
  CHECK(rep.plane_rms_um < 1000.0 * 3.0 * sigma * mm_per_px);
  // World pose.
  const double r_err = rotation_angle(cal.world_to_camera.R, data.t.world_to_camera.R);
  const double t_err = (cal.world_to_camera.t_mm - data.t.world_to_camera.t_mm).norm();
  MESSAGE("world pose: rotation error " << r_err << " rad (sigma " << rep.world_sigma.head<3>().norm()
          << "), t error " << t_err << " mm (sigma " << rep.world_sigma.tail<3>().norm() << "), rms "
          << rep.world_rms_px << " px");
  // The pose sigma holds the camera fixed; a principal-point error dc turns the pose by dc / f.
  const double rc = std::hypot(rep.intrinsic_sigma(2) / cal.camera.fx_px, rep.intrinsic_sigma(3) / cal.camera.fy_px);
  CHECK(r_err < 4.0 * std::hypot(rep.world_sigma.head<3>().norm(), rc));
  CHECK(t_err < 4.0 * rep.world_sigma.tail<3>().norm() + 4.0 * rep.intrinsic_sigma(0) / data.t.camera.fx_px * 300.0);
  // Points on the true laser plane (camera frame) -> true pixels -> world with both calibrations.
  const sensor_calibration ts{data.t.camera, data.t.world_to_camera, data.t.laser, 640, 480};
  const plane& L = data.t.laser;
  double sum = 0.0;
  int cnt = 0;
  for (double z = 260.0; z <= 340.0; z += 10.0)
    for (double y = -60.0; y <= 60.0; y += 10.0) {
      const Eigen::Vector3d Xc((L.d_mm - L.n.y() * y - L.n.z() * z) / L.n.x(), y, z);
      const result<Eigen::Vector2d> uv = project_px(data.t.camera, Xc);
      if (!uv || uv->x() < 0.0 || uv->x() > 639.0 || uv->y() < 0.0 || uv->y() > 479.0) continue;
      const result<Eigen::Vector3d> a = map_to_world(cal, uv->x(), uv->y()), b = map_to_world(ts, uv->x(), uv->y());
      if (!a || !b) continue;
      sum += (*a - *b).squaredNorm();
      ++cnt;
    }
  REQUIRE(cnt > 20);
  const double world_rms_um = 1000.0 * std::sqrt(sum / cnt);
  MESSAGE("mapped laser points (" << cnt << "): world rms error " << world_rms_um << " um");
  CHECK(world_rms_um < 50.0);
}

TEST_CASE("two_step: degenerate input is rejected with a reason") {
  make(data, 17, 0.02, 3);
  const dot_grid_board b = calib_fixture::default_board();
  sensor_calibration cal;
  two_step_report<16> rep;
  const auto run = [&](const board_pose_view* v, std::size_t n, const two_step_options& o = two_step_options{}) {
    return two_step_calibrate<16>(b, v, n, data.world, data.world_count, 640, 480, cal, rep, o);
  };
  CHECK(two_step_default_min_poses == 15);
  CHECK(run(data.views, 14) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_steps);
  CHECK(run(data.views, 17) == status::too_large);
  CHECK(rep.issue == calib_issue::too_many_steps);
  board_pose_view v[16];
  for (int i = 0; i < 16; ++i) v[i] = data.views[i];
  v[4].dot_count = 5;
  CHECK(run(v, 16) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_dots);
  CHECK(rep.bad_pose == 4);
  v[4] = data.views[4];
  board_dot row[15];
  std::size_t nr = 0;
  for (std::size_t i = 0; i < data.views[6].dot_count && nr < 15; ++i)
    if (data.views[6].dots[i].row == 5) row[nr++] = data.views[6].dots[i];
  REQUIRE(nr >= 8);
  v[6].dots = row;
  v[6].dot_count = nr;
  CHECK(run(v, 16) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::collinear_dots);
  CHECK(rep.bad_pose == 6);
  v[6] = data.views[6];
  // Stripes on one pose only: all points on one line.
  for (int i = 1; i < 16; ++i) v[i].stripe_count = 0;
  CHECK(run(v, 16) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::stripe_collinear);
  v[0].stripe_count = 0;
  CHECK(run(v, 16) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_stripe_points);
  for (int i = 0; i < 16; ++i) v[i] = data.views[i];
  CHECK(run(v, 16) == status::ok);
  CHECK(rep.issue == calib_issue::none);
  // Parallel boards (one pose, shifted): Zhang's constraints degenerate. A lower minimum for this.
  static board_dot shifted[4][max_dots];
  board_pose_view par[4];
  for (int k = 0; k < 4; ++k) {
    for (std::size_t i = 0; i < data.views[0].dot_count; ++i) {
      shifted[k][i] = data.views[0].dots[i];
      shifted[k][i].u_px += 7.0 * k;
      shifted[k][i].v_px -= 3.0 * k;
    }
    par[k] = board_pose_view{shifted[k], data.views[0].dot_count, nullptr, 0};
  }
  two_step_options few;
  few.min_poses = 3;
  CHECK(run(par, 4, few) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::parallel_poses);
}

}  // namespace ridgeline_test_two_step_test
