// Undistortion with covariance, and optimal triangulation with covariance and reprojection error,
// on random rigs.
#include <doctest/doctest.h>

#include <cmath>

#include <Eigen/Cholesky>

#include "grid_pair_fixture.hpp"
#include "ridgeline/stereo/triangulate.hpp"
#include "ridgeline/stereo/undistort.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_stereo_triangulate_test {

using namespace ridgeline;
using namespace ridgeline::stereo;
namespace fx = grid_pair_fixture;

stereo_rig draw_rig(sim::rng& g) {
  return fx::random_rig(g, false, g.uniform(1500.0, 4000.0), g.uniform(40.0, 250.0));
}

Eigen::Vector3d draw_point(sim::rng& g) {
  const double z = g.uniform(400.0, 2500.0);
  return Eigen::Vector3d(g.uniform(-0.3, 0.3) * z, g.uniform(-0.3, 0.3) * z, z);
}

bool pixels_of(const stereo_rig& rig, const Eigen::Vector3d& X, Eigen::Vector2d& l, Eigen::Vector2d& r) {
  double u, v;
  if (!sim::project_camera_point(rig.left.camera, X, u, v)) return false;
  l = Eigen::Vector2d(u, v);
  if (!sim::project_camera_point(rig.right.camera, sim::apply(rig.right_from_left, X), u, v)) return false;
  r = Eigen::Vector2d(u, v);
  return true;
}

TEST_CASE("undistort: the covariance is the Jacobian's, checked against the simulator's inverse") {
  sim::rng g(0x0d15u);
  for (int trial = 0; trial < 200; ++trial) {
    const calib::camera_intrinsics c = fx::random_camera(g, g.uniform(1500.0, 4000.0));
    const double u = g.uniform(0.0, 2047.0), v = g.uniform(0.0, 2047.0);
    const double suu = g.uniform(0.01, 0.2), svv = g.uniform(0.01, 0.2);
    const double suv = g.uniform(-0.5, 0.5) * std::sqrt(suu * svv);
    normalized_point p;
    REQUIRE(undistort_point(c, u, v, suu, suv, svv, p) == status::ok);
    double x, y;
    REQUIRE(sim::undistort_normalised(c, (u - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px, x, y));
    CHECK(p.x == doctest::Approx(x).epsilon(1e-9));
    CHECK(p.y == doctest::Approx(y).epsilon(1e-9));
    // Numeric Jacobian of the simulator's inverse.
    const double h = 1e-3;
    Eigen::Matrix2d A;
    for (int k = 0; k < 2; ++k) {
      double xp, yp, xm, ym;
      const double du = k == 0 ? h : 0.0, dv = k == 1 ? h : 0.0;
      REQUIRE(sim::undistort_normalised(c, (u + du - c.cx_px) / c.fx_px, (v + dv - c.cy_px) / c.fy_px, xp, yp));
      REQUIRE(sim::undistort_normalised(c, (u - du - c.cx_px) / c.fx_px, (v - dv - c.cy_px) / c.fy_px, xm, ym));
      A(0, k) = (xp - xm) / (2 * h);
      A(1, k) = (yp - ym) / (2 * h);
    }
    Eigen::Matrix2d S;
    S << suu, suv, suv, svv;
    const Eigen::Matrix2d C = A * S * A.transpose();
    const double scale = C.trace();
    CHECK(std::fabs(p.cov_xx - C(0, 0)) < 1e-6 * scale);
    CHECK(std::fabs(p.cov_xy - C(0, 1)) < 1e-6 * scale);
    CHECK(std::fabs(p.cov_yy - C(1, 1)) < 1e-6 * scale);
  }
}

TEST_CASE("undistort: bad arguments and unrefined crossings") {
  calib::camera_intrinsics c;
  normalized_point p;
  c.fx_px = 0.0;
  CHECK(undistort_point(c, 1.0, 1.0, 0.1, 0.0, 0.1, p) == status::invalid_argument);
  grid::crossing_point cp[3];
  normalized_point out[3];
  CHECK(undistort_crossings(c, cp, 3, out) == status::invalid_argument);
  c = calib::camera_intrinsics{};
  CHECK(undistort_crossings(c, nullptr, 3, out) == status::invalid_argument);
  cp[1].outcome = grid::refine_outcome::parallel_strips;
  c.fx_px = c.fy_px = 500.0;
  c.k1 = -0.6;  // beyond the fold at r_d > 0.497
  cp[2].u_px = 0.0f;
  cp[2].v_px = 0.0f;
  cp[0].u_px = 320.0f;
  cp[0].v_px = 240.0f;
  std::size_t failed = 0;
  REQUIRE(undistort_crossings(c, cp, 3, out, &failed) == status::ok);
  CHECK(failed == 2);
  CHECK(out[0].valid);
  CHECK_FALSE(out[1].valid);
  CHECK_FALSE(out[2].valid);
}

TEST_CASE("triangulate: noise-free pairs on random rigs give the points back") {
  sim::rng g(0x7a1u);
  int done = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const stereo_rig rig = draw_rig(g);
    const Eigen::Vector3d X = draw_point(g);
    Eigen::Vector2d pl, pr;
    if (!pixels_of(rig, X, pl, pr) || (rig.right_from_left.R * X + rig.right_from_left.t_mm).z() < 100.0) continue;
    normalized_point l, r;
    REQUIRE(undistort_point(rig.left.camera, pl.x(), pl.y(), 0.01, 0.0, 0.01, l) == status::ok);
    REQUIRE(undistort_point(rig.right.camera, pr.x(), pr.y(), 0.01, 0.0, 0.01, r) == status::ok);
    triangulated_point t;
    REQUIRE(triangulate(rig, l, r, t) == status::ok);
    CHECK((t.X_mm - X).norm() < 1e-7 * X.z());
    CHECK(t.reprojection_left_px < 1e-6);
    CHECK(t.reprojection_right_px < 1e-6);
    // The covariance is symmetric positive definite.
    CHECK((t.cov_mm2 - t.cov_mm2.transpose()).norm() < 1e-9 * t.cov_mm2.norm());
    CHECK(t.cov_mm2.determinant() > 0.0);
    ++done;
  }
  CHECK(done > 250);
}

TEST_CASE("triangulate: the covariance agrees with the scatter under noise (NEES), and the point is optimal") {
  sim::rng g(0xc0fau);
  for (int trial = 0; trial < 8; ++trial) {
    const stereo_rig rig = draw_rig(g);
    Eigen::Vector3d X;
    Eigen::Vector2d pl, pr;
    do X = draw_point(g);
    while (!pixels_of(rig, X, pl, pr));
    // Anisotropic, correlated noise, different in each image.
    Eigen::Matrix2d Sl, Sr;
    const double a = g.uniform(0.05, 0.4), b = g.uniform(0.05, 0.4), rho = g.uniform(-0.6, 0.6);
    Sl << a * a, rho * a * b, rho * a * b, b * b;
    const double c = g.uniform(0.05, 0.4);
    Sr << c * c, 0.0, 0.0, c * c;
    const Eigen::Matrix2d Ll = Sl.llt().matrixL(), Lr = Sr.llt().matrixL();
    constexpr int n = 1500;
    double nees = 0.0, worse = 0.0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d ql = pl + Ll * Eigen::Vector2d(g.normal(), g.normal());
      const Eigen::Vector2d qr = pr + Lr * Eigen::Vector2d(g.normal(), g.normal());
      normalized_point l, r;
      REQUIRE(undistort_point(rig.left.camera, ql.x(), ql.y(), Sl(0, 0), Sl(0, 1), Sl(1, 1), l) == status::ok);
      REQUIRE(undistort_point(rig.right.camera, qr.x(), qr.y(), Sr(0, 0), Sr(0, 1), Sr(1, 1), r) == status::ok);
      triangulated_point t;
      REQUIRE(triangulate(rig, l, r, t) == status::ok);
      const Eigen::Vector3d e = t.X_mm - X;
      nees += e.dot(t.cov_mm2.inverse() * e);
      mean += e;
      // Optimality (Hartley-Sturm: least squares in normalised coordinates): no worse than the
      // midpoint of the two rays, computed here independently.
      const Eigen::Vector3d rl(l.x, l.y, 1.0), rr(r.x, r.y, 1.0);
      const Eigen::Vector3d cr = -rig.right_from_left.R.transpose() * rig.right_from_left.t_mm;  // right centre
      const Eigen::Vector3d dr = rig.right_from_left.R.transpose() * rr;
      Eigen::Matrix2d M;
      M << rl.dot(rl), -rl.dot(dr), rl.dot(dr), -dr.dot(dr);
      const Eigen::Vector2d st = M.inverse() * Eigen::Vector2d(rl.dot(cr), dr.dot(cr));
      const Eigen::Vector3d mid = 0.5 * (st[0] * rl + cr + st[1] * dr);
      auto cost = [&](const Eigen::Vector3d& P) {
        const Eigen::Vector3d Pr = rig.right_from_left.R * P + rig.right_from_left.t_mm;
        return (P.head<2>() / P.z() - Eigen::Vector2d(l.x, l.y)).squaredNorm() +
               (Pr.head<2>() / Pr.z() - Eigen::Vector2d(r.x, r.y)).squaredNorm();
      };
      CHECK(cost(t.X_mm) <= cost(mid) * (1.0 + 1e-6) + 1e-24);
      worse += cost(mid) > cost(t.X_mm) ? 1.0 : 0.0;
    }
    nees /= n;
    mean /= n;
    CAPTURE(trial);
    MESSAGE("trial " << trial << ": NEES " << nees << " (3 expected), bias " << mean.transpose());
    CHECK(nees > 2.7);
    CHECK(nees < 3.3);
    CHECK(worse > 0.0);
  }
}

TEST_CASE("triangulate: invalid points, parallel rays and points behind the cameras give a status") {
  stereo_rig rig;
  rig.right_from_left.t_mm = Eigen::Vector3d(-100.0, 0.0, 0.0);  // rectified, right camera at +100 mm
  normalized_point l, r;
  triangulated_point t;
  CHECK(triangulate(rig, l, r, t) == status::invalid_argument);  // not valid
  l.valid = r.valid = true;
  l.x = r.x = 0.1;  // parallel rays: the point at infinity
  CHECK(triangulate(rig, l, r, t) == status::numeric_failure);
  r.x = 0.2;  // the rays meet behind the cameras
  CHECK(triangulate(rig, l, r, t) == status::numeric_failure);
  r.x = 0.0;  // disparity 0.1: Z = 1000 mm
  REQUIRE(triangulate(rig, l, r, t) == status::ok);
  CHECK(t.X_mm.z() == doctest::Approx(1000.0));
  CHECK(t.X_mm.x() == doctest::Approx(100.0));
}

}  // namespace ridgeline_test_stereo_triangulate_test
