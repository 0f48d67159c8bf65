// Tests of sweep/board_line.hpp (seed section 3.1's line on the board): random cameras with
// distortion, a 3-D line on a plane in front of them, its projection sampled per image column
// with Gaussian noise sigma = 0.05 px and 15 % gross outliers (1.5..20 px off the line).
// Expectations: the outliers are all found (>= 1.5 px = 30 sigma); of the inliers at most
// 1 % are lost (3 sigma rejection drops 0.27 % of Gaussian samples); the fitted line passes
// the noise-free undistorted points within 5 sigma / sqrt(n) * 3 (the end points' lever) and the
// RMS is sigma within 20 % (n >= 150 samples give a relative spread of ~6 %).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sweep/board_line.hpp"

namespace ridgeline_test_sweep_board_line_test {

namespace {

using namespace ridgeline;

struct line_data {
  calib::camera_intrinsics cam;
  std::vector<calib::image_point> clean;   // noise-free, distorted pixels
  std::vector<calib::image_point> noisy;   // with noise and outliers
  std::vector<std::uint8_t> is_outlier;
};

line_data make(std::uint64_t seed, double sigma_px, double outlier_fraction) {
  sim::rng g(seed);
  line_data d;
  d.cam.fx_px = g.uniform(600.0, 2000.0);
  d.cam.fy_px = d.cam.fx_px;
  d.cam.cx_px = 320.0 + g.uniform(-10.0, 10.0);
  d.cam.cy_px = 240.0 + g.uniform(-10.0, 10.0);
  d.cam.k1 = g.uniform(-0.25, 0.15);
  d.cam.k2 = g.uniform(0.0, 0.1);
  d.cam.p1 = g.uniform(-1e-3, 1e-3);
  d.cam.p2 = g.uniform(-1e-3, 1e-3);
  // A 3-D line across the view at 250..600 mm, tilted in depth.
  const double z = g.uniform(250.0, 600.0);
  const double half_w = 300.0 * z / d.cam.fx_px;
  const Eigen::Vector3d a(-half_w, g.uniform(-0.5, 0.5) * half_w * 0.6, z + g.uniform(-50.0, 50.0));
  const Eigen::Vector3d b(half_w, g.uniform(-0.5, 0.5) * half_w * 0.6, z + g.uniform(-50.0, 50.0));
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d X = a + (b - a) * (k / 299.0);
    const result<Eigen::Vector2d> p = calib::project_px(d.cam, X);
    REQUIRE(p.has_value());
    d.clean.push_back(calib::image_point{p->x(), p->y()});
    calib::image_point q{p->x(), p->y() + sigma_px * g.normal()};
    std::uint8_t out = 0;
    if (g.uniform01() < outlier_fraction) {
      q.v_px += (g.uniform01() < 0.5 ? -1.0 : 1.0) * g.uniform(1.5, 20.0);
      out = 1;
    }
    d.noisy.push_back(q);
    d.is_outlier.push_back(out);
  }
  return d;
}

double ideal_residual(const calib::camera_intrinsics& cam, const sweep::board_line_fit& f, const calib::image_point& p) {
  const result<Eigen::Vector2d> x = calib::undistort_px(cam, p.u_px, p.v_px);
  REQUIRE(x.has_value());
  return f.a * (cam.fx_px * x->x() + cam.cx_px) + f.b * (cam.fy_px * x->y() + cam.cy_px) - f.c;
}

}  // namespace

TEST_CASE("board line: the robust fit finds the outliers and the line on random cameras") {
  const double sigma = 0.05;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    CAPTURE(seed);
    line_data d = make(seed, sigma, 0.15);
    const std::size_t n = d.noisy.size();
    std::vector<double> res(n);
    std::vector<std::uint8_t> flag(n);
    std::vector<calib::image_point> work = d.noisy;
    const sweep::board_line_fit f = sweep::fit_board_line(d.cam, work.data(), n, nullptr, res.data(), flag.data());
    REQUIRE(f.ok());
    std::size_t truth_out = 0, lost = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (d.is_outlier[i]) { ++truth_out; CHECK(flag[i] == 1); }
      else if (flag[i]) ++lost;
    }
    CHECK(f.outliers >= truth_out);
    CHECK(lost <= (n - truth_out) / 100 + 1);
    CHECK(f.outliers == truth_out + lost);
    CHECK(f.inliers + f.outliers == n);
    CHECK(f.rms_px == doctest::Approx(sigma).epsilon(0.2));
    const double tol = 3.0 * 5.0 * sigma / std::sqrt(static_cast<double>(n - truth_out));
    for (std::size_t i = 0; i < n; i += 10) CHECK(std::fabs(ideal_residual(d.cam, f, d.clean[i])) < tol);
    // The reported residuals are those of the noisy centres.
    CHECK(res[5] == doctest::Approx(ideal_residual(d.cam, f, d.noisy[5])).epsilon(1e-6));
  }
}

TEST_CASE("board line: projection moves the centres onto the line, in image pixels") {
  line_data d = make(99, 0.1, 0.0);
  std::vector<calib::image_point> work = d.noisy;
  sweep::board_line_options opt;
  opt.project = true;
  const sweep::board_line_fit f = sweep::fit_board_line(d.cam, work.data(), work.size(), nullptr, nullptr, nullptr, opt);
  REQUIRE(f.ok());
  double before = 0.0, after = 0.0;
  for (std::size_t i = 0; i < work.size(); ++i) {
    CHECK(std::fabs(ideal_residual(d.cam, f, work[i])) < 1e-6);
    before += std::pow(d.noisy[i].v_px - d.clean[i].v_px, 2) + std::pow(d.noisy[i].u_px - d.clean[i].u_px, 2);
    after += std::pow(work[i].v_px - d.clean[i].v_px, 2) + std::pow(work[i].u_px - d.clean[i].u_px, 2);
  }
  // Projection removes the noise across the line (nearly all of it here) but adds the small
  // shift along it: the centres end nearer the truth.
  CHECK(after < 0.25 * before);
}

TEST_CASE("board line: weights, a fixed threshold and every failure") {
  line_data d = make(7, 0.05, 0.1);
  std::vector<calib::image_point> work = d.noisy;
  std::vector<double> w(work.size(), 1.0);
  w[3] = 0.0;  // a zero weight makes the centre unusable
  sweep::board_line_options opt;
  opt.fixed_outlier_px = 1.0;
  const sweep::board_line_fit f = sweep::fit_board_line(d.cam, work.data(), work.size(), w.data(), nullptr, nullptr, opt);
  REQUIRE(f.ok());
  CHECK(f.threshold_px == 1.0);
  CHECK(f.inliers + f.outliers == work.size() - 1);
  // Null centres, too few, more than the capacity, all at one point, undistortion failures.
  CHECK(sweep::fit_board_line(d.cam, nullptr, 10).status == status::invalid_argument);
  CHECK(sweep::fit_board_line(d.cam, work.data(), 4).status == status::invalid_argument);
  CHECK(sweep::fit_board_line<16>(d.cam, work.data(), 17).status == status::invalid_argument);
  std::vector<calib::image_point> same(20, calib::image_point{100.0, 100.0});
  CHECK(sweep::fit_board_line(d.cam, same.data(), same.size()).status == status::numeric_failure);
  calib::camera_intrinsics barrel = d.cam;
  barrel.k1 = -0.5;
  barrel.k2 = 0.0;
  std::vector<calib::image_point> far(20);
  for (std::size_t i = 0; i < far.size(); ++i) far[i] = calib::image_point{5000.0 + i, 240.0};
  const sweep::board_line_fit g = sweep::fit_board_line(barrel, far.data(), far.size());
  CHECK(g.status == status::invalid_argument);
  CHECK(g.undistort_failed == 20);
}

}  // namespace ridgeline_test_sweep_board_line_test
