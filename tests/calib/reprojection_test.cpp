// The analytic derivatives of the calibration residuals against central differences of the
// model they differentiate (camera_model.hpp: circle_centre_normalized, normalized_to_pixel),
// on randomly drawn cameras, poses and dots; and the covariance analysis on constructed normal
// matrices whose answer is known.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "calib_fixture.hpp"
#include "ridgeline/calib/covariance.hpp"
#include "ridgeline/calib/distortion_model.hpp"
#include "ridgeline/calib/reprojection.hpp"
#include "ridgeline/calib/rotation.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_reprojection_test {

using namespace ridgeline::calib;

namespace {

// The model by the functions the solvers used before (no derivatives).
bool model(const Eigen::Matrix<double, 15, 1>& p, double x0, double y0, double z, double radius, Eigen::Vector2d& uv) {
  const camera_intrinsics cam{p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8)};
  const Eigen::Matrix3d R = rotation_from_vector(p.segment<3>(9));
  const Eigen::Vector3d t = p.segment<3>(12);
  Eigen::Vector2d xn;
  if (!circle_centre_normalized(R, R.col(2) * z + t, x0, y0, radius, xn)) return false;
  uv = normalized_to_pixel(cam, xn);
  return true;
}

}  // namespace

TEST_CASE("reprojection: dot_image's Jacobian agrees with central differences of the model") {
  calib_fixture::gauss g(17);
  double worst_rel = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix<double, 15, 1> p;
    const double f = 500.0 + 2500.0 * g.uniform();
    p << f, f * (1.0 + 0.01 * g()), 320.0 + 600.0 * g.uniform(), 240.0 + 400.0 * g.uniform(), 0.3 * (2.0 * g.uniform() - 1.0),
        0.2 * g(), 0.05 * g(), 2e-3 * g(), 2e-3 * g(),
        // Rotation vectors of any size (including near 0 and near pi), a board in front.
        (trial % 10 == 0 ? 1e-12 : 3.0) * (2.0 * g.uniform() - 1.0), 1.0 * (2.0 * g.uniform() - 1.0),
        1.0 * (2.0 * g.uniform() - 1.0), 20.0 * g(), 20.0 * g(), 0.0;
    // Put the board origin in front of the camera at 100..600 mm.
    const Eigen::Matrix3d R = rotation_from_vector(p.segment<3>(9));
    const double x0 = 30.0 * g(), y0 = 30.0 * g(), z = 10.0 * g.uniform();
    const double depth = 100.0 + 500.0 * g.uniform();
    const Eigen::Vector3d in_cam = R * Eigen::Vector3d(x0, y0, z);
    p(12) += -in_cam.x() * 0.9;
    p(13) += -in_cam.y() * 0.9;
    p(14) = depth - in_cam.z();
    const double radius = trial % 3 == 0 ? 0.0 : 0.5 + 2.0 * g.uniform();
    pose_with_derivatives pd;
    pd.set(p.segment<3>(9), p.segment<3>(12));
    const camera_intrinsics cam{p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8)};
    Eigen::Vector2d uv, ref;
    Eigen::Matrix<double, 2, 15> J;
    const bool ok = dot_image(cam, pd, x0, y0, z, radius, uv, J);
    REQUIRE(ok == model(p, x0, y0, z, radius, ref));
    if (!ok) continue;
    CHECK((uv - ref).norm() < 1e-9);
    for (int j = 0; j < 15; ++j) {
      // Steps large enough that rounding (1e-13 of ~1000 px) stays below the tolerance.
      const double h = 1e-4 * (j < 4 ? f : (j < 9 ? 0.1 : (j < 12 ? 1.0 : 100.0)));
      Eigen::Matrix<double, 15, 1> a = p, b = p;
      a(j) += h;
      b(j) -= h;
      Eigen::Vector2d ua, ub;
      REQUIRE(model(a, x0, y0, z, radius, ua));
      REQUIRE(model(b, x0, y0, z, radius, ub));
      const Eigen::Vector2d fd = (ua - ub) / (2.0 * h);
      const double rel = (fd - J.col(j)).norm() / (fd.norm() + J.col(j).norm() * 1e-3 + 1e-6 * f);
      worst_rel = std::fmax(worst_rel, rel);
      CHECK(rel < 1e-5);
    }
  }
  MESSAGE("dot_image Jacobian: worst relative difference from central differences " << worst_rel);
}

TEST_CASE("rotation_with_derivatives: dR/dr_i against central differences, including tiny vectors") {
  calib_fixture::gauss g(5);
  for (int trial = 0; trial < 100; ++trial) {
    const double size = trial < 10 ? 1e-11 : 3.0 * g.uniform();
    const Eigen::Vector3d r = size * Eigen::Vector3d(g(), g(), g()).normalized();
    Eigen::Matrix3d R, dR[3];
    rotation_with_derivatives(r, R, dR);
    CHECK((R - rotation_from_vector(r)).norm() < 1e-15);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-6;
      const Eigen::Matrix3d fd = (rotation_from_vector(r + h * Eigen::Vector3d::Unit(i)) -
                                  rotation_from_vector(r - h * Eigen::Vector3d::Unit(i))) / (2.0 * h);
      CHECK((fd - dR[i]).norm() < 1e-8);
    }
  }
}

TEST_CASE("analyse_normal: the scale of a parameter does not decide whether it is determined") {
  // Two determined parameters, one of them scaled by 1e-12 (a k3 at r ~ 0.01): equilibration
  // sees the same well-conditioned problem; the raw matrix's diagonal spans 24 orders.
  Eigen::Matrix3d A;
  A << 4.0, 1.0e-6, 0.0, 1.0e-6, 1.0e-12, 0.0, 0.0, 0.0, 9.0;
  const covariance_summary<3> c = analyse_normal<3>(A, 0x7, 1.0);
  REQUIRE(c.ok);
  CHECK(c.ill_determined_mask == 0);
  // The exact inverse: [[4, 1e-6], [1e-6, 1e-12]] has det 4e-12 - 1e-12 = 3e-12.
  CHECK(c.sigma(0) == doctest::Approx(std::sqrt(1.0e-12 / 3.0e-12)));
  CHECK(c.sigma(1) == doctest::Approx(std::sqrt(4.0 / 3.0e-12)));
  CHECK(c.sigma(2) == doctest::Approx(1.0 / 3.0));
  CHECK(c.correlated_i == 0);
  CHECK(c.correlated_j == 1);
  CHECK(c.correlation == doctest::Approx(-0.5));
}

TEST_CASE("analyse_normal: linearly dependent parameters are named, the rest keep their sigma") {
  // Parameters 0 and 1 enter only as their sum: a null direction (1, -1, 0) / sqrt 2.
  Eigen::Matrix3d A;
  A << 2.0, 2.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.0, 4.0;
  const covariance_summary<3> c = analyse_normal<3>(A, 0x7, 0.25);
  REQUIRE(c.ok);
  CHECK(c.ill_determined_mask == 0x3);
  CHECK(std::isnan(c.sigma(0)));
  CHECK(std::isnan(c.sigma(1)));
  CHECK(c.sigma(2) == doctest::Approx(0.25));
  CHECK(c.min_relative_eigenvalue < 1e-12);
  // A fixed parameter (bit clear) gets sigma 0 and is not part of the analysis.
  const covariance_summary<3> f = analyse_normal<3>(A, 0x5, 0.25);
  CHECK(f.ill_determined_mask == 0);
  CHECK(f.sigma(1) == 0.0);
  CHECK(f.sigma(0) == doctest::Approx(std::sqrt(0.25 / 2.0)));
}

TEST_CASE("distortion_model: names, terms and the significance rule") {
  distortion_model m = distortion_model::none;
  for (const char* name : {"auto", "none", "k1", "k1k2", "k1k2k3", "k1k2p1p2", "full"}) {
    REQUIRE(distortion_model_from_string(name, m));
    CHECK(std::string(to_string(m)) == name);
  }
  CHECK_FALSE(distortion_model_from_string("k2", m));
  CHECK(distortion_terms(distortion_model::k1k2p1p2) == 0x1b);
  const double value[5] = {-0.1, 0.001, 0.3, 1e-4, 2e-3};
  const double sigma[5] = {1e-3, 1e-3, 0.2, std::nan(""), 1e-4};
  double t = 0.0;
  // p1 has no sigma: it goes first; then k3 at 1.5 sigma, although k2 is less significant (1
  // sigma): only the highest radial term is a candidate; then k2; then none (k1, p2 significant).
  CHECK(least_significant_term(0x1f, value, sigma, 3.0, t) == distortion_term::p1);
  CHECK(least_significant_term(0x17, value, sigma, 3.0, t) == distortion_term::k3);
  CHECK(t == doctest::Approx(1.5));
  CHECK(least_significant_term(0x13, value, sigma, 3.0, t) == distortion_term::k2);
  CHECK(least_significant_term(0x11, value, sigma, 3.0, t) == -1);
}

}  // namespace ridgeline_test_reprojection_test
