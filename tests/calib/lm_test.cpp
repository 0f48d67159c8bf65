// The Levenberg-Marquardt engine on known problems.
#include <doctest/doctest.h>

#include <cmath>

#include "calib_fixture.hpp"
#include "ridgeline/calib/lm.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_lm_test {

using namespace ridgeline;
using namespace ridgeline::calib;

namespace {
struct rosenbrock {
  std::size_t observation_count() const { return 2; }
  int residual_dim(std::size_t) const { return 1; }
  int active_parameters(std::size_t, int* idx) const { idx[0] = 0; idx[1] = 1; return 2; }
  bool residual(std::size_t i, const Eigen::Vector2d& t, Eigen::Matrix<double, 1, 1>& e) const {
    e(0) = i == 0 ? 1.0 - t(0) : 10.0 * (t(1) - t(0) * t(0));
    return true;
  }
  Eigen::Matrix<double, 1, 1> weight(std::size_t) const { return Eigen::Matrix<double, 1, 1>::Identity(); }
  double parameter_scale(int) const { return 1.0; }
};

// Circle (cx, cy, r) through noisy points: residual = distance to the centre - r.
struct circle {
  const Eigen::Vector2d* pts;
  std::size_t n;
  double sigma;
  std::size_t observation_count() const { return n; }
  int residual_dim(std::size_t) const { return 1; }
  int active_parameters(std::size_t, int* idx) const { idx[0] = 0; idx[1] = 1; idx[2] = 2; return 3; }
  bool residual(std::size_t i, const Eigen::Vector3d& t, Eigen::Matrix<double, 1, 1>& e) const {
    e(0) = (pts[i] - t.head<2>()).norm() - t(2);
    return true;
  }
  Eigen::Matrix<double, 1, 1> weight(std::size_t) const { return Eigen::Matrix<double, 1, 1>::Constant(1.0 / (sigma * sigma)); }
  double parameter_scale(int) const { return 10.0; }
};
Eigen::Vector2d circle_pts[200];
}  // namespace

TEST_CASE("lm: Rosenbrock from the classic start converges to (1, 1)") {
  Eigen::Vector2d t(-1.2, 1.0);
  lm_report<2> rep;
  REQUIRE(lm_minimize<2, 1>(rosenbrock{}, t, rep) == status::ok);
  MESSAGE("rosenbrock: " << rep.iterations << " iterations, stop " << static_cast<int>(rep.reason));
  CHECK((t - Eigen::Vector2d(1, 1)).norm() < 1e-6);
  CHECK((rep.reason == lm_stop::converged || rep.reason == lm_stop::zero_cost || rep.reason == lm_stop::damping_limit));
  lm_options few;
  few.max_iterations = 3;
  t = Eigen::Vector2d(-1.2, 1.0);
  CHECK(lm_minimize<2, 1>(rosenbrock{}, t, rep, few) == status::numeric_failure);
  CHECK(rep.reason == lm_stop::max_iterations);
}

TEST_CASE("lm: circle fit, errors agree with the reported sigma over noise realisations") {
  const double sigma = 0.1;
  const Eigen::Vector3d truth(3.0, -2.0, 25.0);
  double sum_sq[3] = {}, sum_s2[3] = {};
  constexpr int runs = 40;
  for (int k = 0; k < runs; ++k) {
    calib_fixture::gauss g(7 + k);
    for (int i = 0; i < 200; ++i) {
      const double a = 0.02 * i;  // an arc of ~230 degrees
      circle_pts[i] = truth.head<2>() + (truth(2) + sigma * g()) * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    Eigen::Vector3d t(0.0, 0.0, 20.0);
    lm_report<3> rep;
    REQUIRE(lm_minimize<3, 1>(circle{circle_pts, 200, sigma}, t, rep) == status::ok);
    CHECK((rep.reason == lm_stop::converged || rep.reason == lm_stop::damping_limit));
    for (int j = 0; j < 3; ++j) {
      CHECK(std::fabs(t(j) - truth(j)) < 4.0 * rep.sigma(j));
      sum_sq[j] += (t(j) - truth(j)) * (t(j) - truth(j));
      sum_s2[j] += rep.sigma(j) * rep.sigma(j);
    }
  }
  for (int j = 0; j < 3; ++j) {
    const double ratio = std::sqrt(sum_sq[j] / sum_s2[j]);
    MESSAGE("circle param " << j << ": rms error / sigma = " << ratio);
    CHECK(ratio > 0.6);
    CHECK(ratio < 1.5);
  }
}

}  // namespace ridgeline_test_lm_test
