// Projection, undistortion (with its convergence bound), rays and ray-plane intersection.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "calib_fixture.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/sim/calib_scene.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_camera_model_test {

using namespace ridgeline;
using namespace ridgeline::calib;

TEST_CASE("camera_model: undistortion meets its bound over the whole image (default distortion)") {
  const camera_intrinsics c = calib_fixture::default_camera();
  int worst_iterations = 0;
  double worst_px = 0.0;
  for (int v = 0; v < 480; v += 4)
    for (int u = 0; u < 640; u += 4) {
      const Eigen::Vector2d xd((u - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px);
      Eigen::Vector2d x;
      int it = 0;
      REQUIRE(undistort_normalized(c, xd, x, &it) == status::ok);
      worst_iterations = it > worst_iterations ? it : worst_iterations;
      const Eigen::Vector2d back = normalized_to_pixel(c, x);
      worst_px = std::fmax(worst_px, (back - Eigen::Vector2d(u, v)).norm());
    }
  MESSAGE("undistortion: at most " << worst_iterations << " Newton steps, round trip error " << worst_px << " px");
  CHECK(worst_iterations <= 8);
  CHECK(worst_px < 1e-7);
}

TEST_CASE("camera_model: strong distortion beyond the fold is reported") {
  camera_intrinsics c;
  c.fx_px = c.fy_px = 500.0;
  c.k1 = -0.6;  // r (1 + k1 r^2) peaks at r_d = 0.497: the corners (r_d = 0.8) have no inverse
  CHECK(undistort_px(c, 0.0, 0.0).error() == status::numeric_failure);
  CHECK(undistort_px(c, 320.0, 240.0).has_value());
  CHECK(undistort_px(c, 330.0, 250.0).has_value());
}

TEST_CASE("camera_model: project, ray and plane agree") {
  const camera_intrinsics c = calib_fixture::default_camera();
  const Eigen::Vector3d X(12.0, -30.0, 210.0);
  const result<Eigen::Vector2d> p = project_px(c, X);
  REQUIRE(p.has_value());
  const result<Eigen::Vector3d> ray = pixel_to_ray(c, p->x(), p->y());
  REQUIRE(ray.has_value());
  plane pl;
  pl.n = Eigen::Vector3d(0.1, 0.9, 0.3).normalized();
  pl.d_mm = pl.n.dot(X);
  const result<Eigen::Vector3d> hit = intersect_ray_plane(Eigen::Vector3d::Zero(), *ray, pl);
  REQUIRE(hit.has_value());
  CHECK((*hit - X).norm() < 1e-9);
  CHECK(project_px(c, Eigen::Vector3d(0, 0, -1)).error() == status::invalid_argument);
  plane behind = pl;
  behind.d_mm = -pl.d_mm;
  CHECK(intersect_ray_plane(Eigen::Vector3d::Zero(), *ray, behind).error() == status::not_found);
  plane parallel;
  parallel.n = Eigen::Vector3d(1, 0, 0);
  parallel.d_mm = 5.0;
  CHECK(intersect_ray_plane(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1), parallel).error() == status::numeric_failure);
  const Eigen::Vector3d r(0.3, -0.2, 0.9);
  CHECK((vector_from_rotation(rotation_from_vector(r)) - r).norm() < 1e-12);
}

// The area centroid of the image of a circle, computed independently: 20000 points of its
// outline projected one by one (pinhole, no distortion), the polygon's centroid by the shoelace
// formula.
Eigen::Vector2d outline_centroid(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double x0, double y0, double r) {
  const int n = 20000;
  double a = 0.0, cx = 0.0, cy = 0.0;
  Eigen::Vector2d prev;
  for (int k = 0; k <= n; ++k) {
    const double th = 2.0 * 3.14159265358979323846 * k / n;
    const Eigen::Vector3d c = R * Eigen::Vector3d(x0 + r * std::cos(th), y0 + r * std::sin(th), 0.0) + t;
    const Eigen::Vector2d p(c.x() / c.z(), c.y() / c.z());
    if (k > 0) {
      const double cr = prev.x() * p.y() - p.x() * prev.y();
      a += cr;
      cx += (prev.x() + p.x()) * cr;
      cy += (prev.y() + p.y()) * cr;
    }
    prev = p;
  }
  return Eigen::Vector2d(cx / (3.0 * a), cy / (3.0 * a));
}

TEST_CASE("circle_centre_normalized: the ellipse centre of a tilted circle, not its projected centre") {
  const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(0.55, -0.2, 0.1));  // ~33 degrees of tilt
  const Eigen::Vector3d t(-20.0, 15.0, 160.0);
  for (double r : {0.5, 1.75, 4.0}) {
    Eigen::Vector2d c;
    REQUIRE(circle_centre_normalized(R, t, 12.0, -7.0, r, c));
    const Eigen::Vector2d expect = outline_centroid(R, t, 12.0, -7.0, r);
    const Eigen::Vector3d pc = R * Eigen::Vector3d(12.0, -7.0, 0.0) + t;
    const Eigen::Vector2d point(pc.x() / pc.z(), pc.y() / pc.z());
    // At f = 1200 px: agreement to 1e-6 px, while the projected centre is off by a visible amount.
    CHECK((c - expect).norm() * 1200.0 < 1e-6);
    MESSAGE("r " << r << " mm: ellipse centre - projected centre = " << (c - point).norm() * 1200.0 << " px at f 1200");
    CHECK((c - point).norm() * 1200.0 > 1e-3 * r * r);
  }
  Eigen::Vector2d c0;
  REQUIRE(circle_centre_normalized(R, t, 12.0, -7.0, 0.0, c0));
  const Eigen::Vector3d pc = R * Eigen::Vector3d(12.0, -7.0, 0.0) + t;
  CHECK((c0 - Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z())).norm() < 1e-15);
  // A circle crossing the plane through the camera centre has no ellipse image.
  CHECK_FALSE(circle_centre_normalized(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 0.0), 0.0, 0.0, 1.0, c0));
}

TEST_CASE("circle_centre_normalized + distortion: the simulator's dot centroids over the lift sequence") {
  // The simulator's truth is the area centroid of a 256-gon of the DISTORTED outline; the model
  // distorts the ellipse centre as a point. Their difference is the model's error.
  const ridgeline::sim::calib_scene s = ridgeline::sim::default_calib_scene();
  std::vector<ridgeline::sim::dot_truth> t(static_cast<std::size_t>(s.board.rows * s.board.cols));
  double worst_model = 0.0, worst_point = 0.0;
  for (std::int32_t step = 0; step < s.lift_steps; ++step) {
    const pose p = ridgeline::sim::lift_board_to_camera(s, step);
    REQUIRE(ridgeline::sim::board_ground_truth(s, p, t.data(), t.size()) == ridgeline::status::ok);
    for (const ridgeline::sim::dot_truth& d : t) {
      Eigen::Vector2d xn = Eigen::Vector2d::Zero();
      REQUIRE(circle_centre_normalized(p.R, p.t_mm, d.col * s.board.pitch_mm, d.row * s.board.pitch_mm,
                                       0.5 * s.board.dot_diameter_mm, xn));
      const Eigen::Vector2d uv = normalized_to_pixel(s.camera, xn);
      worst_model = std::fmax(worst_model, std::hypot(uv.x() - d.area_u_px, uv.y() - d.area_v_px));
      worst_point = std::fmax(worst_point, std::hypot(d.u_px - d.area_u_px, d.v_px - d.area_v_px));
    }
  }
  MESSAGE("dot centroid model error max " << worst_model << " px; point model " << worst_point << " px");
  // Measured 0.0101 px against 0.0723 px: what is left is the distortion of the outline itself
  // (the centroid of a distorted ellipse is not the distorted ellipse centre; second order in
  // the dot size), half the dots' detection noise at the default scene.
  CHECK(worst_model < 0.015);
  CHECK(worst_model < worst_point / 5.0);
}

}  // namespace ridgeline_test_camera_model_test
