#include <doctest/doctest.h>

#include <random>

#include <Eigen/Eigenvalues>

#include "ridgeline/calib/sym_eigen.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_sym_eigen_test {

using ridgeline::calib::symmetric_eigen;

TEST_CASE("symmetric_eigen: agrees with Eigen's SelfAdjointEigenSolver") {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Matrix<double, 9, 9> m;
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) m(i, j) = n(rng);
    const Eigen::Matrix<double, 9, 9> a = m * m.transpose();  // symmetric positive semi-definite
    const symmetric_eigen<9> ours(a);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> ref(a);
    REQUIRE(ours.info() == Eigen::Success);
    for (int i = 0; i < 9; ++i) {
      CHECK(ours.eigenvalues()(i) == doctest::Approx(ref.eigenvalues()(i)).epsilon(1e-9).scale(ref.eigenvalues()(8)));
      // Eigenvectors agree up to sign; check A v = lambda v and unit length instead.
      const Eigen::Matrix<double, 9, 1> v = ours.eigenvectors().col(i);
      CHECK((a * v - ours.eigenvalues()(i) * v).norm() < 1e-9 * ref.eigenvalues()(8));
      CHECK(v.norm() == doctest::Approx(1.0).epsilon(1e-12));
    }
    CHECK((ours.eigenvectors().transpose() * ours.eigenvectors() - Eigen::Matrix<double, 9, 9>::Identity()).norm() < 1e-12);
  }
}

TEST_CASE("symmetric_eigen: a rank-deficient matrix has a zero eigenvalue and its null vector") {
  Eigen::Matrix3d a;
  a << 2, 1, 0, 1, 2, 0, 0, 0, 0;
  const symmetric_eigen<3> es(a);
  REQUIRE(es.info() == Eigen::Success);
  CHECK(std::abs(es.eigenvalues()(0)) < 1e-15);
  CHECK(std::abs(std::abs(es.eigenvectors()(2, 0)) - 1.0) < 1e-15);
  CHECK(es.eigenvalues()(1) == doctest::Approx(1.0));
  CHECK(es.eigenvalues()(2) == doctest::Approx(3.0));
}

TEST_CASE("symmetric_eigen: a non-finite input is reported, not returned as a result") {
  Eigen::Matrix2d a;
  a << 1, 0, 0, std::numeric_limits<double>::quiet_NaN();
  const symmetric_eigen<2> es(a);
  CHECK(es.info() == Eigen::NoConvergence);
}

}  // namespace ridgeline_test_sym_eigen_test
