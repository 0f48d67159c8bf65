// The profiler frame (output_frame.hpp) of known calibrations: the laser line along +X, the
// laser plane Y = 0 (vertical) or Y = Z tan(a) (tilted), Z unchanged, every pixel mapping to
// the same physical point in both frames, and the same frame whatever way the board lay.
#include <doctest/doctest.h>

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "calib_fixture.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/laser_plane.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/output_frame.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_output_frame_test {

using namespace ridgeline;
using namespace ridgeline::calib;

namespace {

constexpr bool names_round_trip() {
  output_frame f = output_frame::board;
  if (!output_frame_from_string("profiler", f) || f != output_frame::profiler) return false;
  if (!output_frame_from_string(to_string(output_frame::board), f) || f != output_frame::board) return false;
  return !output_frame_from_string("Board", f) && !output_frame_from_string("", f) &&
         !output_frame_from_string("profile", f) && !output_frame_from_string(nullptr, f) && f == output_frame::board;
}
static_assert(names_round_trip(), "output_frame names read back as to_string writes them, and nothing else");

// The fixture's sensor with a vertical laser plane (normal (0.02, 1, 0): nearly Y = 40).
sensor_calibration vertical_laser_sensor() {
  sensor_calibration s = calib_fixture::default_sensor();
  plane w;
  w.n = Eigen::Vector3d(0.02, 1.0, 0.0).normalized();
  w.d_mm = w.n.dot(Eigen::Vector3d(56.0, 40.0, 0.0));
  s.laser_in_camera = transform_plane(w, s.world_to_camera.R, s.world_to_camera.t_mm);
  return s;
}

// The same sensor with the world frame turned by `deg` about Z and shifted by `shift` (a board
// that lay otherwise on the platform): X' = Rz X + shift.
sensor_calibration turned(const sensor_calibration& s, double deg, const Eigen::Vector3d& shift) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(deg * 3.141592653589793 / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  sensor_calibration r = s;
  // X_cam = R X + t = R Rz^T (X' - shift) + t.
  r.world_to_camera.R = s.world_to_camera.R * Rz.transpose();
  r.world_to_camera.t_mm = s.world_to_camera.t_mm - r.world_to_camera.R * shift;
  return r;
}

// The laser line on Z = 0 in the world frame: its direction (unit, sign as given by
// n x Z) and one point.
void laser_line(const sensor_calibration& s, Eigen::Vector3d& dir, Eigen::Vector3d& point) {
  const plane lw = calib_fixture::laser_in_world(s);
  dir = lw.n.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector2d h(lw.n.x(), lw.n.y());
  point = Eigen::Vector3d(h.x(), h.y(), 0.0) * (lw.d_mm / h.squaredNorm());
}

// Checks every property of the profiler frame of `s`, whose laser plane is Y = tilt_tan Z
// there.
void check_profiler_frame(const sensor_calibration& s, double tilt_tan) {
  const result<pose> c = world_to_profiler(s);
  REQUIRE(c.has_value());
  // A rotation about Z: Z row and column untouched, right-handed.
  CHECK((c->R.transpose() * c->R - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  CHECK(c->R.determinant() == doctest::Approx(1.0).epsilon(1e-12));
  CHECK((c->R.row(2) - Eigen::RowVector3d(0.0, 0.0, 1.0)).norm() < 1e-15);
  CHECK((c->R.col(2) - Eigen::Vector3d(0.0, 0.0, 1.0)).norm() < 1e-15);
  CHECK(c->t_mm.z() == 0.0);

  sensor_calibration p;
  REQUIRE(express_in_frame(s, output_frame::profiler, p) == status::ok);
  CHECK(p.camera.fx_px == s.camera.fx_px);
  CHECK(p.laser_in_camera.n == s.laser_in_camera.n);
  CHECK(p.laser_in_camera.d_mm == s.laser_in_camera.d_mm);

  // The laser line's direction is +-X, the side of the camera -Y.
  Eigen::Vector3d dir, point;
  laser_line(s, dir, point);
  const Eigen::Vector3d dir_p = c->R * dir;
  CHECK(std::fabs(std::fabs(dir_p.x()) - 1.0) < 1e-12);
  CHECK(std::fabs(dir_p.y()) < 1e-12);
  const Eigen::Vector3d camera_w = -s.world_to_camera.R.transpose() * s.world_to_camera.t_mm;
  const Eigen::Vector3d camera_p = c->R * camera_w + c->t_mm;
  CHECK(camera_p.z() == doctest::Approx(camera_w.z()).epsilon(1e-12));
  // The laser plane in the profiler frame: Y = Z tan(a), so Y = 0 on the line at Z = 0.
  const plane lp = calib_fixture::laser_in_world(p);
  CHECK(std::fabs(lp.n.x()) < 1e-12);
  CHECK(std::fabs(lp.d_mm) < 1e-9);
  CHECK(-lp.n.z() / lp.n.y() == doctest::Approx(tilt_tan).epsilon(1e-9));
  // The camera on the plane's negative side, with Y pointing away from it: for a vertical or
  // nearly vertical plane that is the camera at Y < 0.
  CHECK(lp.n.y() * (lp.n.dot(camera_p) - lp.d_mm) < 0.0);

  // Every pixel maps to the same point: X_p = R X_w + t, Z unchanged.
  int mapped = 0;
  for (double u = 0.0; u < s.image_width_px; u += 53.0)
    for (double v = 0.0; v < s.image_height_px; v += 41.0) {
      const result<Eigen::Vector3d> wb = map_to_world(s, u, v);
      const result<Eigen::Vector3d> wp = map_to_world(p, u, v);
      REQUIRE(wb.has_value() == wp.has_value());
      if (!wb) continue;
      ++mapped;
      CHECK((*wp - (c->R * *wb + c->t_mm)).norm() < 1e-9);
      CHECK(wp->z() == doctest::Approx(wb->z()).epsilon(1e-12).scale(1.0));
      CHECK(std::fabs(wp->y() - tilt_tan * wp->z()) < 1e-9);  // on the laser plane
    }
  CHECK(mapped > 100);
  // X = 0 at the optical axis: the principal point maps to X = 0 (it is not distorted).
  const result<Eigen::Vector3d> axis = map_to_world(p, s.camera.cx_px, s.camera.cy_px);
  REQUIRE(axis.has_value());
  CHECK(std::fabs(axis->x()) < 1e-9);

  // Idempotent: the profiler frame of a calibration in the profiler frame is itself.
  const result<pose> again = world_to_profiler(p);
  REQUIRE(again.has_value());
  CHECK((again->R - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  CHECK(again->t_mm.norm() < 1e-9);
}

}  // namespace

TEST_CASE("output frame: the profiler frame of a vertical laser plane") {
  const sensor_calibration s = vertical_laser_sensor();
  check_profiler_frame(s, 0.0);
  // Here the camera is at world Y < 40 and the plane nearly Y = 40, so X is nearly the board's
  // +X (turned by atan(0.02) about Z) and Y the board's +Y.
  const result<pose> c = world_to_profiler(s);
  REQUIRE(c.has_value());
  const Eigen::Vector3d camera_w = -s.world_to_camera.R.transpose() * s.world_to_camera.t_mm;
  CHECK((c->R * camera_w + c->t_mm).y() < 0.0);
  const double a = std::atan(0.02);
  CHECK(c->R(0, 0) == doctest::Approx(std::cos(a)).epsilon(1e-12));
  CHECK(c->R(0, 1) == doctest::Approx(-std::sin(a)).epsilon(1e-12));
  CHECK(c->R(1, 1) == doctest::Approx(std::cos(a)).epsilon(1e-12));
}

TEST_CASE("output frame: the profiler frame of a tilted laser plane") {
  // The fixture's plane: normal (0.02, 1, 0.1), tilted from the vertical.
  const sensor_calibration s = calib_fixture::default_sensor();
  const plane lw = calib_fixture::laser_in_world(s);
  check_profiler_frame(s, -lw.n.z() / std::hypot(lw.n.x(), lw.n.y()));
}

TEST_CASE("output frame: the profiler frame does not depend on how the board lay") {
  // A board turned by 90 degrees (the laser line along its rows, as on geometry B) and by
  // -150 degrees, each also shifted: the same profiler calibration, to rounding.
  const sensor_calibration s = vertical_laser_sensor();
  sensor_calibration ref;
  REQUIRE(express_in_frame(s, output_frame::profiler, ref) == status::ok);
  for (const double deg : {90.0, -150.0}) {
    CAPTURE(deg);
    const sensor_calibration b = turned(s, deg, Eigen::Vector3d(-12.5, 30.0, 0.0));
    check_profiler_frame(b, 0.0);
    sensor_calibration p;
    REQUIRE(express_in_frame(b, output_frame::profiler, p) == status::ok);
    CHECK((p.world_to_camera.R - ref.world_to_camera.R).norm() < 1e-12);
    CHECK((p.world_to_camera.t_mm - ref.world_to_camera.t_mm).norm() < 1e-9);
  }
  // With the board turned by 90 degrees its X runs across the line: the board frame's mapped
  // X hardly changes along the line, the profiler X does.
  const sensor_calibration b = turned(s, 90.0, Eigen::Vector3d::Zero());
  sensor_calibration p;
  REQUIRE(express_in_frame(b, output_frame::profiler, p) == status::ok);
  Eigen::Vector3d dir, point;
  laser_line(s, dir, point);
  double u0 = 0.0, v0 = 0.0, u1 = 0.0, v1 = 0.0;
  REQUIRE(calib_fixture::project_world(s, point - 20.0 * dir, u0, v0));
  REQUIRE(calib_fixture::project_world(s, point + 20.0 * dir, u1, v1));
  const result<Eigen::Vector3d> b0 = map_to_world(b, u0, v0), b1 = map_to_world(b, u1, v1);
  const result<Eigen::Vector3d> p0 = map_to_world(p, u0, v0), p1 = map_to_world(p, u1, v1);
  REQUIRE((b0 && b1 && p0 && p1));
  CHECK(std::fabs(b1->x() - b0->x()) < 1.0);
  CHECK(std::fabs(std::fabs(p1->x() - p0->x()) - 40.0) < 1e-6);
  CHECK(std::fabs(p1->y() - p0->y()) < 1e-6);
}

TEST_CASE("output frame: board copies, degenerate calibrations are refused") {
  const sensor_calibration s = vertical_laser_sensor();
  sensor_calibration out = calib_fixture::default_sensor();
  REQUIRE(express_in_frame(s, output_frame::board, out) == status::ok);
  CHECK(out.world_to_camera.R == s.world_to_camera.R);
  CHECK(out.world_to_camera.t_mm == s.world_to_camera.t_mm);
  CHECK(express_in_frame(s, static_cast<output_frame>(7), out) == status::invalid_argument);

  const sensor_calibration untouched = out;
  const auto refused = [&](const sensor_calibration& bad, status expected) {
    CHECK(world_to_profiler(bad).error() == expected);
    CHECK(express_in_frame(bad, output_frame::profiler, out) == expected);
    CHECK(out.world_to_camera.t_mm == untouched.world_to_camera.t_mm);
  };
  const Eigen::Matrix3d& R = s.world_to_camera.R;
  const Eigen::Vector3d& t = s.world_to_camera.t_mm;
  // A laser plane parallel to the platform (Z = 5 in the world), and one 0.01 degrees off it.
  sensor_calibration flat = s;
  flat.laser_in_camera = transform_plane(plane{Eigen::Vector3d::UnitZ(), 5.0}, R, t);
  refused(flat, status::numeric_failure);
  flat.laser_in_camera =
      transform_plane(plane{Eigen::Vector3d(1.7e-4, 0.0, 1.0).normalized(), 5.0}, R, t);
  refused(flat, status::numeric_failure);
  // A plane through the camera centre.
  sensor_calibration edge_on = s;
  edge_on.laser_in_camera.d_mm = 0.0;
  refused(edge_on, status::numeric_failure);
  // The optical axis parallel to the laser plane: n_cam . (0, 0, 1) = 0.
  sensor_calibration parallel_axis = s;
  parallel_axis.laser_in_camera.n = Eigen::Vector3d(1.0, 0.0, 0.0);
  parallel_axis.laser_in_camera.d_mm = 50.0;
  refused(parallel_axis, status::not_found);
  // Not a unit normal, or not finite.
  sensor_calibration bad = s;
  bad.laser_in_camera.n *= 1.01;
  refused(bad, status::invalid_argument);
  bad = s;
  bad.world_to_camera.t_mm.x() = std::nan("");
  refused(bad, status::invalid_argument);

  // The sign of the stored plane does not matter: (-n, -d) is the same plane.
  sensor_calibration flipped = s;
  flipped.laser_in_camera.n = -s.laser_in_camera.n;
  flipped.laser_in_camera.d_mm = -s.laser_in_camera.d_mm;
  const result<pose> a = world_to_profiler(s), b = world_to_profiler(flipped);
  REQUIRE((a && b));
  CHECK((a->R - b->R).norm() == 0.0);
  CHECK((a->t_mm - b->t_mm).norm() == 0.0);
}

}  // namespace ridgeline_test_output_frame_test
