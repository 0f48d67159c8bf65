// The lifting-platform calibration (auto_calib.hpp) on synthetic data with known truth.
#include <doctest/doctest.h>

#include <cmath>

#include "calib_fixture.hpp"
#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/mapping.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_auto_calib_test {

using namespace ridgeline;
using namespace ridgeline::calib;
using namespace calib_fixture;

namespace {
platform_data data;
stripe_sample workspace[max_steps * max_stripe];

Eigen::Matrix<double, auto_param::count, 1> truth_vector(const sensor_calibration& s) {
  Eigen::Matrix<double, auto_param::count, 1> t;
  const camera_intrinsics& c = s.camera;
  const Eigen::Vector3d r = vector_from_rotation(s.world_to_camera.R);
  const Eigen::Vector3d q = s.laser_in_camera.n / s.laser_in_camera.d_mm;
  t << c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.k1, c.k2, c.k3, c.p1, c.p2, r.x(), r.y(), r.z(), s.world_to_camera.t_mm.x(),
      s.world_to_camera.t_mm.y(), s.world_to_camera.t_mm.z(), q.x(), q.y(), q.z();
  return t;
}
}  // namespace

TEST_CASE("auto_calib: noise-free data gives the true parameters") {
  const sensor_calibration truth = default_sensor();
  make_platform(data, truth, 6, 4.0, 0.0, 0.0, 1);
  sensor_calibration cal;
  auto_calib_report rep;
  REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                         sizeof workspace / sizeof workspace[0], cal, rep) == status::ok);
  MESSAGE("noise-free: reprojection rms " << rep.reprojection_rms_px << " px, stripe world rms "
          << rep.stripe_world_rms_um << " um, iterations " << rep.iterations << ", stop " << static_cast<int>(rep.stop));
  // Without the model's second interpolation, the image-space windows: the local 4 x 4 one
  // absorbs most of the distortion, one global homography per step does not. With it (the
  // default), the stripe points are exact to rounding.
  auto_calib_options local, global;
  local.model_interpolation = global.model_interpolation = false;
  global.interpolation_window = 0;
  sensor_calibration cal_l, cal_g;
  auto_calib_report rep_l, rep_g;
  REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                         sizeof workspace / sizeof workspace[0], cal_l, rep_l, local) == status::ok);
  REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                         sizeof workspace / sizeof workspace[0], cal_g, rep_g, global) == status::ok);
  MESSAGE("stripe world rms, noise-free: through the model " << rep.stripe_world_rms_um << " um, local 4x4 homography "
          << rep_l.stripe_world_rms_um << " um, global homography " << rep_g.stripe_world_rms_um << " um");
  CHECK(rep_l.stripe_world_rms_um < rep_g.stripe_world_rms_um);
  CHECK(rep.stripe_world_rms_um < 1e-3);
  const auto t = truth_vector(truth);
  CHECK(rep.reprojection_rms_px < 1e-4);
  CHECK(std::fabs(cal.camera.fx_px - truth.camera.fx_px) < 0.05);
  CHECK(std::fabs(cal.camera.k1 - truth.camera.k1) < 1e-3);
  CHECK((cal.world_to_camera.t_mm - truth.world_to_camera.t_mm).norm() < 0.05);
  CHECK(std::acos(std::fmin(1.0, cal.laser_in_camera.n.dot(truth.laser_in_camera.n))) < 1e-3);
  CHECK(std::fabs(cal.laser_in_camera.d_mm - truth.laser_in_camera.d_mm) < 0.05);
  for (int j = 0; j < auto_param::count; ++j) MESSAGE("param " << j << " est " << rep.value(j) << " true " << t(j) << " sigma " << rep.sigma(j));
}

TEST_CASE("auto_calib: errors over noise realisations agree with the reported sigma") {
  const sensor_calibration truth = default_sensor();
  const auto t = truth_vector(truth);
  constexpr int runs = 8;
  const bool with_stripe_reprojection = false;
  Eigen::Matrix<double, auto_param::count, 1> sum_sq = Eigen::Matrix<double, auto_param::count, 1>::Zero();
  Eigen::Matrix<double, auto_param::count, 1> sum_sigma2 = Eigen::Matrix<double, auto_param::count, 1>::Zero();
  double world_rms = 0.0, reproj = 0.0;
  for (int k = 0; k < runs; ++k) {
    make_platform(data, truth, 6, 4.0, 0.05, 0.05, 100 + k);
    sensor_calibration cal;
    auto_calib_report rep;
    auto_calib_options opt;
    opt.stripe_reprojection = with_stripe_reprojection;
    // The sigmas are those of a fixed model: the automatic choice fixes weak terms at 0, which
    // then carry a bias of up to 3 sigma and a reported sigma of 0 (tested below).
    opt.distortion = distortion_model::full;
    REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                           sizeof workspace / sizeof workspace[0], cal, rep, opt) == status::ok);
    const auto e = rep.value - t;
    for (int j = 0; j < auto_param::count; ++j) {
      CHECK(std::fabs(e(j)) < 4.0 * rep.sigma(j) + 1e-12);
      sum_sq(j) += e(j) * e(j);
      sum_sigma2(j) += rep.sigma(j) * rep.sigma(j);
    }
    world_rms += rep.stripe_world_rms_um;
    reproj += rep.reprojection_rms_px;
  }
  MESSAGE("sigma_dot = 0.05 px: mean dot reprojection rms " << reproj / runs << " px (expected "
          << 0.05 * std::sqrt(2.0) << "), stripe world rms " << world_rms / runs << " um");
  for (int j = 0; j < auto_param::count; ++j) {
    const double spread = std::sqrt(sum_sq(j) / runs), sigma = std::sqrt(sum_sigma2(j) / runs);
    MESSAGE("param " << j << ": rms error " << spread << ", reported sigma " << sigma << ", ratio " << spread / sigma);
    // 8 runs: the rms of 8 N(0, sigma) samples lies within [0.5, 1.6] sigma with ~99% odds;
    // a factor 2 either way is the bound.
    CHECK(spread / sigma > 0.4);
    CHECK(spread / sigma < 2.0);
  }
}

TEST_CASE("auto_calib: the automatic distortion model keeps the terms the data determine") {
  // Truth k1 -0.08, k2 0.12, k3 0, p1 5e-4, p2 -3e-4 (default_camera), dots at 0.05 px: at the
  // field's edge (r ~ 0.33) p2's effect is 3e-4 * r^2 * 800 px ~ 0.03 px, below what 6 steps of
  // 0.05 px dots resolve; k1, k2 and p1 are well above it, k3 is 0.
  const sensor_calibration truth = default_sensor();
  double world_auto = 0.0, world_full = 0.0;
  constexpr int runs = 4;
  for (int k = 0; k < runs; ++k) {
    make_platform(data, truth, 6, 4.0, 0.05, 0.05, 300 + k);
    sensor_calibration cal_a, cal_f;
    auto_calib_report rep_a, rep_f;
    auto_calib_options full;
    full.distortion = distortion_model::full;
    REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                           sizeof workspace / sizeof workspace[0], cal_a, rep_a) == status::ok);
    REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                           sizeof workspace / sizeof workspace[0], cal_f, rep_f, full) == status::ok);
    const distortion_selection& d = rep_a.distortion;
    CHECK(d.model == distortion_model::automatic);
    CHECK(d.state[distortion_term::k1] == distortion_term_state::estimated);
    CHECK(d.state[distortion_term::k2] == distortion_term_state::estimated);
    CHECK(d.state[distortion_term::p1] == distortion_term_state::estimated);
    CHECK(d.state[distortion_term::k3] != distortion_term_state::estimated);
    CHECK(rep_a.value(auto_param::k3) == 0.0);
    CHECK(rep_a.sigma(auto_param::k3) == 0.0);
    CHECK(d.refits >= 1);
    // Each fixed term was below the threshold when it was fixed; each kept one is above it.
    for (int t = 0; t < distortion_term::count; ++t) {
      if (d.state[t] == distortion_term_state::insignificant) CHECK(d.significance[t] < d.min_significance);
      if (d.state[t] == distortion_term_state::estimated) CHECK(d.significance[t] >= d.min_significance);
    }
    // The kept terms agree with the truth within 4 sigma of the smaller model.
    CHECK(std::fabs(rep_a.value(auto_param::k2) - truth.camera.k2) < 4.0 * rep_a.sigma(auto_param::k2));
    CHECK(rep_f.distortion.refits == 0);
    CHECK(rep_a.passes[0].pass == calib_pass::camera);
    CHECK(rep_a.pass_count == static_cast<std::size_t>(3 + d.refits));
    CHECK(rep_a.warnings == 0);
    // Mapping of the true stripe over the calibrated volume: the smaller model is no worse.
    const auto world_err = [&](const sensor_calibration& cal) {
      double sum = 0.0;
      int n = 0;
      const plane lw = laser_in_world(truth);
      for (double z = 0.0; z <= 20.0; z += 4.0)
        for (double x = 2.0; x <= 110.0; x += 4.0) {
          const Eigen::Vector3d X(x, (lw.d_mm - lw.n.x() * x - lw.n.z() * z) / lw.n.y(), z);
          double u, v;
          if (!project_world(truth, X, u, v)) continue;
          const ridgeline::result<Eigen::Vector3d> w = map_to_world(cal, u, v);
          REQUIRE(w.has_value());
          sum += (*w - X).squaredNorm();
          ++n;
        }
      return 1000.0 * std::sqrt(sum / n);
    };
    world_auto += world_err(cal_a) / runs;
    world_full += world_err(cal_f) / runs;
  }
  MESSAGE("true stripe mapped, mean RMS over " << runs << " noise draws: automatic model " << world_auto
          << " um, full model " << world_full << " um");
  CHECK(world_auto < 1.2 * world_full);
}

TEST_CASE("auto_calib: the self-check predicts the mapping error, and flags a calibration the data hardly fix") {
  // Dots at 1 px beside stripe centres at 0.01 px: the calibration's own error dominates what
  // the true calibration would make of the same stripe pixels, by a factor the self-check
  // predicts from the covariance and the stripe noise it measures on the laser images.
  const sensor_calibration truth = default_sensor();
  for (const double sigma_dot : {0.02, 1.0}) {
    make_platform(data, truth, 6, 4.0, sigma_dot, 0.01, 77);
    sensor_calibration cal;
    auto_calib_report rep;
    REQUIRE(auto_calibrate(default_board(), data.steps, data.step_count, 640, 480, workspace,
                           sizeof workspace / sizeof workspace[0], cal, rep) == status::ok);
    // The truth: held-out noisy stripe pixels (the fixture's stripe at other heights) mapped by
    // both calibrations.
    calib_fixture::gauss g(5);
    double sum_cal = 0.0, sum_true = 0.0;
    int n = 0;
    const plane lw = laser_in_world(truth);
    for (double z = 1.0; z <= 19.0; z += 3.0)
      for (double x = 4.0; x <= 108.0; x += 2.0) {
        const Eigen::Vector3d X(x, (lw.d_mm - lw.n.x() * x - lw.n.z() * z) / lw.n.y(), z);
        double u, v;
        if (!project_world(truth, X, u, v)) continue;
        v += 0.01 * g();
        const ridgeline::result<Eigen::Vector3d> a = map_to_world(cal, u, v), b = map_to_world(truth, u, v);
        REQUIRE(a.has_value());
        REQUIRE(b.has_value());
        sum_cal += (*a - X).squaredNorm();
        sum_true += (*b - X).squaredNorm();
        ++n;
      }
    const double ratio = std::sqrt(sum_cal / sum_true);
    MESSAGE("dots " << sigma_dot << " px, stripe 0.01 px: measured ratio " << ratio << ", predicted " << rep.predicted.ratio
            << " (calibration " << rep.predicted.calibration_um << " um, stripe noise " << rep.predicted.noise_um
            << " um, stripe sigma " << rep.predicted.stripe_sigma_px << " px)");
    CHECK(rep.predicted.stripe_sigma_px == doctest::Approx(0.01).epsilon(0.3));
    CHECK(rep.predicted.ratio == doctest::Approx(ratio).epsilon(0.5));
    CHECK(((rep.warnings & calib_warning::imprecise) != 0) == (sigma_dot > 0.1));
    CHECK((ratio > 2.0) == (sigma_dot > 0.1));
  }
}

TEST_CASE("auto_calib: degenerate input is rejected with a reason") {
  const sensor_calibration truth = default_sensor();
  make_platform(data, truth, 6, 4.0, 0.0, 0.0, 3);
  sensor_calibration cal;
  auto_calib_report rep;
  const std::size_t cap = sizeof workspace / sizeof workspace[0];
  CHECK(auto_calibrate(default_board(), data.steps, 2, 640, 480, workspace, cap, cal, rep) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_steps);
  platform_step s[3] = {data.steps[0], data.steps[1], data.steps[2]};
  s[2].z_mm = s[1].z_mm;
  CHECK(auto_calibrate(default_board(), s, 3, 640, 480, workspace, cap, cal, rep) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::equal_z);
  s[2] = data.steps[2];
  s[1].dot_count = 5;
  CHECK(auto_calibrate(default_board(), s, 3, 640, 480, workspace, cap, cal, rep) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_dots);
  // One board row only: collinear.
  board_dot row[15];
  std::size_t n = 0;
  for (std::size_t i = 0; i < data.steps[1].dot_count && n < 15; ++i)
    if (data.steps[1].dots[i].row == 5) row[n++] = data.steps[1].dots[i];
  s[1].dots = row;
  s[1].dot_count = n;
  CHECK(auto_calibrate(default_board(), s, 3, 640, 480, workspace, cap, cal, rep) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::collinear_dots);
  s[1] = data.steps[1];
  CHECK(auto_calibrate(default_board(), s, 3, 640, 480, workspace, 10, cal, rep) == status::too_large);
  CHECK(rep.issue == calib_issue::workspace_too_small);
  CHECK(auto_calibrate(default_board(), s, 3, 640, 480, workspace, cap, cal, rep) == status::ok);
}

}  // namespace ridgeline_test_auto_calib_test
