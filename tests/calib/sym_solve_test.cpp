// symmetric_solver: solutions checked by their residual A x - b and A A^-1 - I (an independent
// test of the factorisation), and singular / indefinite / non-finite input reported.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "ridgeline/calib/sym_solve.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_sym_solve {

using namespace ridgeline::calib;

// A deterministic pseudo-random value in [-1, 1).
double next_unit(std::uint64_t& s) {
  s = s * 6364136223846793005ull + 1442695040888963407ull;
  return static_cast<double>(s >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

// M M^T + shift I: symmetric positive definite, condition number about (scale / shift).
template <int N>
Eigen::Matrix<double, N, N> spd(std::uint64_t seed, double shift) {
  Eigen::Matrix<double, N, N> m;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) m(i, j) = next_unit(seed);
  Eigen::Matrix<double, N, N> a = m * m.transpose();
  for (int i = 0; i < N; ++i) a(i, i) += shift;
  return a;
}

template <int N>
void check_solves(std::uint64_t seed, double shift) {
  const Eigen::Matrix<double, N, N> a = spd<N>(seed, shift);
  Eigen::Matrix<double, N, 1> b;
  for (int i = 0; i < N; ++i) b(i) = next_unit(seed);
  const symmetric_solver<N> s(a);
  REQUIRE(s.info() == Eigen::Success);
  const Eigen::Matrix<double, N, 1> x = s.solve(b);
  // Backward-stable LDL^T: |A x - b| ~ eps |A| |x|.
  const double tol = 1e-12 * (a.cwiseAbs().maxCoeff() * x.cwiseAbs().maxCoeff() + 1.0) * N;
  CHECK((a * x - b).cwiseAbs().maxCoeff() < tol);
  const Eigen::Matrix<double, N, N> inv = s.inverse();
  const double cond_tol = 1e-12 * N * a.cwiseAbs().maxCoeff() * inv.cwiseAbs().maxCoeff();
  CHECK((a * inv - Eigen::Matrix<double, N, N>::Identity()).cwiseAbs().maxCoeff() < cond_tol);
  CHECK((inv - inv.transpose()).cwiseAbs().maxCoeff() < cond_tol);
}

TEST_CASE("symmetric_solver: solutions and inverses of SPD matrices of the sizes calibration uses") {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    check_solves<1>(seed, 0.1);
    check_solves<5>(seed, 0.1);
    check_solves<6>(seed, 1e-3);
    check_solves<9>(seed, 1e-2);
    check_solves<18>(seed, 1e-4);
  }
}

TEST_CASE("symmetric_solver: a diagonal system is solved exactly") {
  Eigen::Matrix<double, 4, 4> a = Eigen::Matrix<double, 4, 4>::Zero();
  a.diagonal() << 2.0, 4.0, 8.0, 0.5;
  Eigen::Matrix<double, 4, 1> b(1.0, 1.0, 1.0, 1.0);
  const symmetric_solver<4> s(a);
  REQUIRE(s.info() == Eigen::Success);
  const Eigen::Matrix<double, 4, 1> x = s.solve(b);
  CHECK(x(0) == 0.5);
  CHECK(x(1) == 0.25);
  CHECK(x(2) == 0.125);
  CHECK(x(3) == 2.0);
}

TEST_CASE("symmetric_solver: singular, indefinite and non-finite matrices are reported, never solved") {
  SUBCASE("rank deficient (two equal rows)") {
    Eigen::Matrix3d a;
    a << 1, 2, 3, 2, 4, 6, 3, 6, 10;  // rows 1 and 2 are dependent: det 0
    const symmetric_solver<3> s(a);
    CHECK(s.info() == Eigen::NumericalIssue);
    CHECK_FALSE(s.solve(Eigen::Vector3d(1, 1, 1)).allFinite());
  }
  SUBCASE("indefinite") {
    Eigen::Matrix2d a;
    a << 1, 2, 2, 1;  // eigenvalues 3 and -1
    CHECK(symmetric_solver<2>(a).info() == Eigen::NumericalIssue);
  }
  SUBCASE("zero") { CHECK(symmetric_solver<3>(Eigen::Matrix3d::Zero()).info() == Eigen::NumericalIssue); }
  SUBCASE("NaN") {
    Eigen::Matrix2d a = Eigen::Matrix2d::Identity();
    a(1, 1) = std::nan("");
    CHECK(symmetric_solver<2>(a).info() == Eigen::NumericalIssue);
  }
  SUBCASE("a pivot below the relative floor") {
    Eigen::Matrix2d a;
    a << 1.0, 0.0, 0.0, 1e-15;
    CHECK(symmetric_solver<2>(a).info() == Eigen::NumericalIssue);
    a(1, 1) = 1e-13;
    CHECK(symmetric_solver<2>(a).info() == Eigen::Success);
  }
}

}  // namespace ridgeline_test_sym_solve
