// The calibration sweep (issue 11, item 5): both calibration methods over seeded random sensors.
//
// Truth. Per seed, sim/random_sensor.hpp draws a camera (image size, field of view, principal
// point, lens), a stand-off, a triangulation angle, a camera roll, a board sized to the field,
// a lift, free poses and noise levels (the ranges are listed there). The true calibration is
// that camera, its pose in the world frame of calib/types.hpp (the board at lifting step 0,
// which is also the two-step method's world pose: dot (0, 0) at the origin, X along the
// columns, Y along the rows, Z up) and the laser plane. The observations are model-consistent
// (the dots' ellipse centres and the laser line on the board, through the true lens), so what
// the sweep finds is the solvers' doing, not a mismatch of models.
// Noise. Gaussian, independent per coordinate (u and v), drawn per sensor: dot centroids
// 0.01..0.05 px, stripe centres 0.02..0.05 px.
// Evaluation. Held out from both calibrations: stripe pixels on 5 flat planes evenly over the
// lift range, 200 each, along the laser line within the board's extent, with the stripe noise,
// and their true world points.
// Ratio. The calibrated result maps the noisy evaluation pixels (map_to_world), and so does
// the TRUE calibration; each gives an RMS 3-D error against the true points, and
//   ratio = calibrated RMS / true RMS.
// The true calibration's error is the pixel noise carried through the sensor's geometry: the
// floor no calibration can beat on these pixels. Dividing by it removes both the noise and the
// sensor's scale (an 80 mm sensor with 4 um of error and a 600 mm one with 70 um compare), so
// the ratio measures the calibration's own error alone: 1 is perfect; if its error is
// independent of the pixel noise, ratio 2 means it adds sqrt(3) times the floor in quadrature.
// Classes: converged-and-good (status ok, every evaluation pixel maps, ratio <= 2),
// flagged (status ok with calib_warning::imprecise or ill_determined: the self-check says the
// data do not support the result), converged-but-bad (the rest of status ok: a silent wrong
// result), failed (status != ok, report.issue says why).
//
// Assertions. Always: the generator gives valid data for every seed, every failure states a
// calib_issue (and no success does), and the same seed gives bit-identical data and results.
// The issue's goals (every sensor converges with ratio <= 2, or is flagged with a warning that
// says why, or fails for a cause in its input, not init_failed / refinement_failed; median ratio
// <= 1.2 and worst <= 2 over the results returned without a warning) are compiled in with
// RIDGELINE_SWEEP_GOALS=1 (tests/sweep_mode.hpp; CMake option RIDGELINE_CALIB_SWEEP_GOALS, on by
// default, sets it for the full sweep).
//
// Size. With RIDGELINE_SWEEP_FULL=1 (the CTest test ridgeline_calib_sweep_tests, Release only,
// runs the calibration suite's binary so) the sweep
// takes 200 sensors over the full ranges. Without it (the three calib suites, one of them at
// -O1 under the sanitizers, where one calibration of a large sensor takes 5-8 s) it takes 3
// small sensors (boards of 5..7 dots a side, 3..4 steps, 12..13 poses): the same code paths,
// kept building and clean under the sanitizers, at a small cost. The generator's own test
// always draws over the full ranges (20 sensors, or the sweep's count). At run time the
// environment variables RIDGELINE_CALIB_SWEEP_CASES and RIDGELINE_CALIB_SWEEP_FIRST_SEED
// override the count and the first seed (case i is seed first + i), e.g. to reproduce one
// failing seed alone: RIDGELINE_CALIB_SWEEP_FIRST_SEED=17 RIDGELINE_CALIB_SWEEP_CASES=1.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "../sweep_mode.hpp"
#include "calib_sweep.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/sim/random_sensor.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_calib_sweep_test {

namespace {

namespace calib = ridgeline::calib;
namespace sim = ridgeline::sim;
namespace sweep = calib_sweep;
using ridgeline::status;

sweep::workspace ws;  // ~1.4 MB: static storage, not the stack
sweep::summary sums[2];

std::uint64_t env_or(const char* name, std::uint64_t fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  char* end = nullptr;
  const unsigned long long x = std::strtoull(v, &end, 10);
  return (end && *end == '\0') ? static_cast<std::uint64_t>(x) : fallback;
}

// The issue: at least 200 sensors per method in the full sweep.
std::size_t default_cases() { return ridgeline_test_sweep::full() ? 200 : 3; }

std::size_t case_count() {
  const std::uint64_t n = env_or("RIDGELINE_CALIB_SWEEP_CASES", default_cases());
  return n > sweep::max_cases ? sweep::max_cases : static_cast<std::size_t>(n);
}
std::uint64_t first_seed() { return env_or("RIDGELINE_CALIB_SWEEP_FIRST_SEED", 1); }

// The ranges the sweep's sensors are drawn from (see "Size" above).
sim::random_sensor_ranges sweep_ranges() {
  sim::random_sensor_ranges r;
  if (ridgeline_test_sweep::full()) return r;
  r.board_side_min = 5;
  r.board_side_max = 7;
  r.steps_min = 3;
  r.steps_max = 4;
  r.poses_min = 12;
  r.poses_max = 13;
  r.stripe_spacing_min_px = r.stripe_spacing_max_px = 4.0;
  r.eval_planes = 3;
  r.eval_points_per_plane = 50;
  return r;
}

// The noise-free pixel of a world point through the true camera (the simulator's projection).
bool true_pixel(const sim::random_sensor& s, const Eigen::Vector3d& X, double& u, double& v) {
  return sim::project_camera_point(s.truth.camera, calib::to_camera(s.truth.world_to_camera, X), u, v);
}

// The deviations of detected dots from their noise-free centroids (the solvers' dot model),
// per coordinate; `undefined` counts dots whose model centroid does not exist.
struct noise_sum {
  double sq = 0.0;
  std::size_t n = 0, undefined = 0;
  void add(const Eigen::Vector2d& e) { sq += e.squaredNorm(); n += 2; }
  void add_dot(const sim::random_sensor& s, const calib::pose& p, const calib::board_dot& d) {
    Eigen::Vector2d xn = Eigen::Vector2d::Zero();
    if (!calib::circle_centre_normalized(p.R, p.t_mm, d.col * s.board.pitch_mm, d.row * s.board.pitch_mm,
                                         0.5 * s.board.dot_diameter_mm, xn)) {
      ++undefined;
      return;
    }
    add(Eigen::Vector2d(d.u_px, d.v_px) - calib::normalized_to_pixel(s.truth.camera, xn));
  }
  double rms() const { return n ? std::sqrt(sq / static_cast<double>(n)) : 0.0; }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("calib sweep: the random sensors are valid, within their ranges and repeatable") {
  const sim::random_sensor_ranges r{};
  const std::size_t n = case_count() < 20 ? 20 : case_count();
  std::size_t lens_redraws = 0, geometry_redraws = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t seed = sweep::case_seed(first_seed(), i);
    CAPTURE(seed);
    REQUIRE(sweep::prepare(ws, seed) == status::ok);
    const sim::random_sensor& s = ws.sensor;
    lens_redraws += static_cast<std::size_t>(s.lens_redraws);
    geometry_redraws += static_cast<std::size_t>(s.geometry_redraws);
    // The drawn values lie in their ranges (the coverage may have been reduced to fit the lift).
    CHECK(s.hfov_deg >= r.hfov_min_deg);
    CHECK(s.hfov_deg <= r.hfov_max_deg);
    CHECK(s.standoff_mm >= r.standoff_min_mm);
    CHECK(s.standoff_mm <= r.standoff_max_mm);
    CHECK(std::fabs(s.truth.camera.k1) <= r.k1_max);
    CHECK(s.board.rows >= r.board_side_min);
    CHECK(s.board.rows <= r.board_side_max);
    CHECK(s.board.cols >= r.board_side_min);
    CHECK(s.board.cols <= r.board_side_max);
    CHECK(std::max(s.board.rows, s.board.cols) <= r.board_aspect_max * std::min(s.board.rows, s.board.cols));
    CHECK(s.lift_steps >= r.steps_min);
    CHECK(s.lift_steps <= r.steps_max);
    CHECK(s.pose_count >= r.poses_min);
    CHECK(s.pose_count <= r.poses_max);
    CHECK(s.lift_mm >= r.lift_min_mm);
    CHECK(s.lift_mm <= r.lift_max_mm);
    // The triangulation angle is the angle between the optical axis and the laser plane.
    CHECK(std::asin(std::fabs(s.truth.laser_in_camera.n.z())) * 180.0 / 3.14159265358979323846 ==
          doctest::Approx(s.triangulation_deg).epsilon(1e-9));
    // Z is up: the camera centre lies above the board.
    CHECK(calib::to_world(s.truth.world_to_camera, Eigen::Vector3d::Zero()).z() > 0.0);

    // Lifting steps: at least half the dots, the stripe on the board, the stated dot noise.
    noise_sum dot_noise, stripe_noise;
    for (std::int32_t k = 0; k < ws.lift.step_count; ++k) {
      const sim::random_sensor_image& im = ws.lift.steps[k];
      CHECK(2 * im.dot_count >= static_cast<std::size_t>(s.board.rows * s.board.cols));
      CHECK(im.stripe_count >= 10);
      const calib::pose p = s.lift_board_to_camera(k);
      for (std::size_t j = 0; j < im.dot_count; ++j) dot_noise.add_dot(s, p, im.dots[j]);
    }
    // Free poses: every dot inside the image, the laser on the board.
    for (std::int32_t k = 0; k < ws.poses.pose_count; ++k) {
      const sim::random_sensor_image& im = ws.poses.poses[k];
      CHECK(im.dot_count == static_cast<std::size_t>(s.board.rows * s.board.cols));
      CHECK(im.stripe_count >= 10);
      for (std::size_t j = 0; j < im.dot_count; ++j)
        dot_noise.add_dot(s, s.board_to_camera[static_cast<std::size_t>(k)], im.dots[j]);
    }
    CHECK(2 * ws.poses.world_dot_count >= static_cast<std::size_t>(s.board.rows * s.board.cols));
    // Evaluation set: nearly all points kept; the truth maps the noise-free pixel of every
    // point back onto it (the world frame, the laser plane and the mapping agree), and the
    // noisy pixels carry the stated stripe noise.
    CHECK(ws.eval.count * 10 >= static_cast<std::size_t>(9 * s.eval_planes * s.eval_points_per_plane));
    double worst_mm = 0.0;
    std::size_t unmapped = 0;
    for (std::size_t j = 0; j < ws.eval.count; ++j) {
      const sim::random_sensor_eval_point& q = ws.eval.points[j];
      const Eigen::Vector3d X(q.x_mm, q.y_mm, q.z_mm);
      double u = 0.0, v = 0.0;
      if (!true_pixel(s, X, u, v)) { ++unmapped; continue; }
      stripe_noise.add(Eigen::Vector2d(q.u_px - u, q.v_px - v));
      const ridgeline::result<Eigen::Vector3d> w = calib::map_to_world(s.truth, u, v);
      if (!w || !calib::map_to_world(s.truth, q.u_px, q.v_px)) { ++unmapped; continue; }
      worst_mm = std::fmax(worst_mm, (*w - X).norm());
    }
    CHECK(unmapped == 0);
    CHECK(dot_noise.undefined == 0);
    CHECK(worst_mm < 1e-6);
    // Thousands of deviates: their RMS is within a few per cent of sigma.
    CHECK(dot_noise.rms() == doctest::Approx(s.sigma_dot_px).epsilon(0.1));
    CHECK(stripe_noise.rms() == doctest::Approx(s.sigma_stripe_px).epsilon(0.1));

    // The same seed gives the same data, bit for bit.
    const std::uint64_t fp = sweep::data_fingerprint(ws);
    REQUIRE(sweep::prepare(ws, seed) == status::ok);
    CHECK(sweep::data_fingerprint(ws) == fp);
  }
  MESSAGE(n << " random sensors valid; redraws: " << lens_redraws << " folding lenses, " << geometry_redraws
            << " boards shrunk, lifts shortened or sensors redrawn");
}

TEST_CASE("calib sweep: both methods over seeded random sensors") {
  const std::size_t n = case_count();
  const std::uint64_t first = first_seed();
  const sim::random_sensor_ranges ranges = sweep_ranges();
  // Every case is re-drawn and its data compared; every stride-th is also calibrated again
  // (that doubles its cost, so not all of a long sweep).
  const std::size_t stride = n <= 10 ? 1 : 25;
  sums[0] = sweep::summary{};
  sums[1] = sweep::summary{};
  sums[0].m = sweep::method::auto_lift;
  sums[1].m = sweep::method::two_step;
  std::size_t shown[2] = {0, 0};
  char line[1024];
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t seed = sweep::case_seed(first, i);
    CAPTURE(seed);
    REQUIRE(sweep::prepare(ws, seed, ranges) == status::ok);
    const std::uint64_t data_fp = sweep::data_fingerprint(ws);
    sweep::case_result res[2];
    for (int m = 0; m < 2; ++m) {
      res[m] = sweep::run(ws, m ? sweep::method::two_step : sweep::method::auto_lift);
      const sweep::case_result& r = res[m];
      sums[m].add(r);
      // Failure as a value: a failure states its cause, a success none.
      CHECK((r.st == status::ok) == (r.issue == calib::calib_issue::none));
      // The true calibration maps every evaluation pixel (the generator guarantees it).
      CHECK(r.eval_points == ws.eval.count);
      if (r.cls != sweep::outcome::good && shown[m] < 4) {
        ++shown[m];
        char geometry[768];
        sweep::describe(ws.sensor, geometry, sizeof geometry);
        std::snprintf(line, sizeof line, "%s %s (%s, LM stop: %s, ratio %.3f): %s", sweep::to_string(r.m),
                      r.cls == sweep::outcome::bad       ? "converged but bad"
                      : r.cls == sweep::outcome::flagged ? "flagged"
                                                         : "failed",
                      sweep::issue_name(r.issue),
                      calib::to_string(r.stop), r.ratio, geometry);
        MESSAGE(line);
      }
    }
    REQUIRE(sweep::prepare(ws, seed, ranges) == status::ok);
    CHECK(sweep::data_fingerprint(ws) == data_fp);
    if (i % stride == 0) {
      for (int m = 0; m < 2; ++m) {
        const sweep::case_result again = sweep::run(ws, res[m].m);
        CHECK(sweep::result_fingerprint(again) == sweep::result_fingerprint(res[m]));
        CHECK(same_bits(again.ratio, res[m].ratio));
      }
    }
  }

  for (const sweep::summary& s : sums) {
    const sweep::figures f = sweep::figures_of(s);
    char causes[512];
    sweep::format_causes(s, causes, sizeof causes);
    std::snprintf(line, sizeof line,
                  "%s over %zu sensors (seeds %llu..%llu): good %zu, flagged %zu (of which beyond 2x %zu), "
                  "converged but bad (unflagged, beyond 2x) %zu, failed %zu (%s); unflagged ratio median %.3f, "
                  "p95 %.3f, worst %.3f; all converged: ratio median %.3f, p95 %.3f, worst %.3f; Z ratio median "
                  "%.3f, p95 %.3f, worst %.3f; CPU ms per calibration median %.1f, p95 %.1f, worst %.1f, total %.1f s",
                  sweep::to_string(s.m), s.cases, static_cast<unsigned long long>(first),
                  static_cast<unsigned long long>(first + n - 1), s.good, s.flagged, s.flagged_beyond, s.bad, s.failed,
                  causes, f.clean_median, f.clean_p95, f.clean_worst, f.ratio_median, f.ratio_p95, f.ratio_worst,
                  f.z_ratio_median, f.z_ratio_p95, f.z_ratio_worst, f.ms_median, f.ms_p95, f.ms_worst,
                  s.total_ms / 1000.0);
    MESSAGE(line);
    CHECK(s.cases == n);
    CHECK(s.failed_without_issue == 0);
    CHECK(s.ok_with_issue == 0);
    if (ridgeline_test_sweep::goals()) {
    // The issue's goals. A generated sensor is always a valid input, so the only acceptable
    // failures are those that blame the input; the solver's own (init_failed,
    // refinement_failed) count against it, as do converged results worse than 2x the floor.
    const bool is_auto = s.m == sweep::method::auto_lift;
    CAPTURE(is_auto);
    // A result beyond 2x must carry a warning that says why (calib_warning::imprecise from the
    // self-check, or ill_determined); the bounds hold for the results returned without one.
    CHECK(s.bad == 0);                 // converged without a warning, ratio > 2
    CHECK(s.numeric_failures() == 0);  // init_failed or refinement_failed
    CHECK(f.clean_median <= 1.2);
    CHECK(f.clean_worst <= 2.0);
    }
  }
}

}  // namespace ridgeline_test_calib_sweep_test
