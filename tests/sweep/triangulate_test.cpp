// Tests of sweep/triangulate.hpp: random cameras (f 600..2000 px, distortion) and laser planes,
// points drawn on the plane, projected with the camera model (project_px) and triangulated back;
// the expectation is the drawn point itself. Newton's undistortion stops at 1e-12 normalised
// units (calib/camera_model.hpp), i.e. ~1e-9 of the depth laterally; at depth z the plane
// intersection then moves by at most ~z * 1e-12 / sin(angle between ray and plane), so 1e-6 mm
// at 250..600 mm for rays at least 5 degrees from the plane.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include <Eigen/Geometry>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sweep/triangulate.hpp"

namespace ridgeline_test_sweep_triangulate_test {

namespace {

using namespace ridgeline;
using ridgeline::sweep::frame_plane;
using ridgeline::sweep::triangulation_status;

calib::camera_intrinsics random_camera(sim::rng& g) {
  calib::camera_intrinsics c;
  c.fx_px = g.uniform(600.0, 2000.0);
  c.fy_px = c.fx_px * g.uniform(0.99, 1.01);
  c.cx_px = 320.0 + g.uniform(-20.0, 20.0);
  c.cy_px = 240.0 + g.uniform(-20.0, 20.0);
  c.k1 = g.uniform(-0.2, 0.1);
  c.k2 = g.uniform(0.0, 0.05);
  c.p1 = g.uniform(-1e-3, 1e-3);
  c.p2 = g.uniform(-1e-3, 1e-3);
  return c;
}

frame_plane make_plane(const Eigen::Vector3d& n_in, const Eigen::Vector3d& point) {
  const Eigen::Vector3d n = n_in.normalized();
  frame_plane p;
  for (int i = 0; i < 3; ++i) p.n[i] = n(i);
  p.d_mm = n.dot(point);
  return p;
}

}  // namespace

TEST_CASE("sweep triangulate: points on random planes come back from their pixels") {
  sim::rng g(2024);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const calib::camera_intrinsics cam = random_camera(g);
    // A laser plane through a point 40..150 mm beside the camera, aimed at 250..600 mm.
    const double z = g.uniform(250.0, 600.0);
    const Eigen::Vector3d L(g.uniform(-150.0, 150.0), g.uniform(-30.0, 30.0), 0.0);
    const Eigen::Vector3d T(g.uniform(-30.0, 30.0), 0.0, z);
    const Eigen::Vector3d along(g.uniform(-0.2, 0.2), 1.0, g.uniform(-0.2, 0.2));
    const frame_plane pl = make_plane((T - L).cross(along), T);
    for (int k = 0; k < 20; ++k) {
      // A point of the plane near T.
      const Eigen::Vector3d n(pl.n[0], pl.n[1], pl.n[2]);
      Eigen::Vector3d X = T + along.normalized() * g.uniform(-60.0, 60.0) + (T - L).normalized() * g.uniform(-50.0, 50.0);
      X -= n * (n.dot(X) - pl.d_mm);
      const result<Eigen::Vector2d> px = calib::project_px(cam, X);
      REQUIRE(px.has_value());
      const Eigen::Vector3d ray = X / X.z();
      const double sin_angle = std::fabs(n.dot(ray.normalized()));
      if (sin_angle < std::sin(5.0 * 3.14159265358979323846 / 180.0)) continue;
      const sweep::triangulated_point t = sweep::triangulate_px(cam, pl, px->x(), px->y());
      REQUIRE(t.ok());
      CHECK(std::fabs(t.x_mm - X.x()) < 1e-6);
      CHECK(std::fabs(t.y_mm - X.y()) < 1e-6);
      CHECK(std::fabs(t.z_mm - X.z()) < 1e-6);
      ++checked;
    }
  }
  CHECK(checked > 400);
}

TEST_CASE("sweep triangulate: stripe points and profiles along rows and columns") {
  calib::camera_intrinsics cam;
  cam.k1 = -0.1;
  const frame_plane pl = make_plane(Eigen::Vector3d(1.0, 0.0, -0.3), Eigen::Vector3d(0.0, 0.0, 400.0));
  stripe_point pts[4];
  pts[0].x = subpixel::from_q8(300 * 256 + 64);  // 300.25
  pts[0].source = point_source::measured;
  pts[1] = pts[0];
  pts[1].source = point_source::interpolated;
  // pts[2] stays empty (source none)
  pts[3] = pts[0];
  sweep::triangulated_point out[4];
  CHECK(sweep::triangulate_profile(cam, pl, stripe_axis::rows, pts, 4, out, 100) == 3);
  CHECK(out[2].status == triangulation_status::no_point);
  // Line 101 along rows is pixel (300.25, 101); the same pixel along cols is line 300 ... no:
  // along cols, line 101 is column 101 and x the row.
  const sweep::triangulated_point a = sweep::triangulate_px(cam, pl, 300.25, 101.0);
  CHECK(out[1].x_mm == a.x_mm);
  CHECK(out[1].z_mm == a.z_mm);
  const sweep::triangulated_point b = sweep::triangulate(cam, pl, stripe_axis::cols, 101, pts[0]);
  const sweep::triangulated_point c = sweep::triangulate_px(cam, pl, 101.0, 300.25);
  REQUIRE(b.ok());
  CHECK(b.y_mm == c.y_mm);
  CHECK(sweep::triangulate_profile(cam, pl, stripe_axis::rows, nullptr, 4, out) == 0);
}

TEST_CASE("sweep triangulate: every failure is a status") {
  calib::camera_intrinsics cam;
  // Ray parallel to the plane: the plane y = 0 seen along the row v = cy (ray y = 0).
  const frame_plane horizontal = make_plane(Eigen::Vector3d(0.0, 1.0, 0.0), Eigen::Vector3d(0.0, 0.0, 0.0));
  CHECK(sweep::triangulate_px(cam, horizontal, 100.0, cam.cy_px).status == triangulation_status::parallel);
  // Behind the camera: the plane z = -100.
  const frame_plane behind = make_plane(Eigen::Vector3d(0.0, 0.0, 1.0), Eigen::Vector3d(0.0, 0.0, -100.0));
  CHECK(sweep::triangulate_px(cam, behind, 100.0, 100.0).status == triangulation_status::behind_camera);
  // A plane through the camera centre meets every ray at the centre (z = 0): behind_camera.
  const frame_plane through = make_plane(Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Vector3d(0.0, 0.0, 0.0));
  CHECK(sweep::triangulate_px(cam, through, 400.0, 100.0).status == triangulation_status::behind_camera);
  // Undistortion beyond the fold of a strong barrel distortion.
  calib::camera_intrinsics barrel = cam;
  barrel.k1 = -0.5;
  const frame_plane front = make_plane(Eigen::Vector3d(0.0, 0.0, 1.0), Eigen::Vector3d(0.0, 0.0, 400.0));
  CHECK(sweep::triangulate_px(barrel, front, 3000.0, 240.0).status == triangulation_status::undistort_failed);
  CHECK(sweep::triangulate_px(barrel, front, 330.0, 240.0).ok());
  // A plane whose normal is not unit.
  frame_plane bad = front;
  bad.n[2] = 2.0;
  CHECK(sweep::triangulate_px(cam, bad, 100.0, 100.0).status == triangulation_status::bad_plane);
  bad.n[2] = std::nan("");
  CHECK(sweep::triangulate_px(cam, bad, 100.0, 100.0).status == triangulation_status::bad_plane);
  CHECK(std::string(sweep::to_string(triangulation_status::parallel)).size() > 0);
}

}  // namespace ridgeline_test_sweep_triangulate_test
