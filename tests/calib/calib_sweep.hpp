// The calibration sweep harness, shared by tests/calib/calib_sweep_test.cpp and
// bench_calibration: random sensors (sim/random_sensor.hpp) calibrated by both methods,
// evaluated against their truth, classified and summarised. No heap: the caller owns one
// workspace (about 1.4 MB; give it static storage) and the summaries.
//
// Definitions (the test file's note says why):
//   error      |map_to_world(calibration, noisy pixel) - true world point|, over the
//              evaluation set of the sensor (held out: stripe pixels on planes across the lift);
//   true RMS   the same with the TRUE calibration mapping the same noisy pixels;
//   ratio      calibrated RMS / true RMS (3-D); z_ratio the same for the Z component alone;
//   good       converged (status ok) without a warning that the result is uncertain, every
//              evaluation pixel maps, ratio <= good_ratio;
//   flagged    converged, and the report warns that the data do not support the result
//              (calib_warning::imprecise from the self-check, or ill_determined): a stated
//              cause, whatever the ratio turns out to be;
//   bad        converged without such a warning, but ratio > good_ratio or some evaluation pixel
//              does not map: a wrong calibration returned silently (the goals allow none);
//   failed     status != ok; report.issue says why.
#ifndef RIDGELINE_TESTS_CALIB_CALIB_SWEEP_HPP
#define RIDGELINE_TESTS_CALIB_CALIB_SWEEP_HPP

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>

#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/sim/random_sensor.hpp"

namespace calib_sweep {

namespace calib = ridgeline::calib;
namespace sim = ridgeline::sim;
using ridgeline::status;

/// MaxPoses of two_step_calibrate: room for every drawn pose set.
inline constexpr std::size_t max_poses = 32;
static_assert(max_poses >= sim::random_sensor_max_poses,
              "calib_sweep::max_poses must hold the largest pose set the generator draws.");
/// Capacity of a summary (cases per method).
inline constexpr std::size_t max_cases = 2048;
/// The issue's bound for a good calibration: at most twice the error of the true calibration.
inline constexpr double good_ratio = 2.0;
/// calib_issue values (refinement_failed is the last).
inline constexpr std::size_t issue_count = static_cast<std::size_t>(calib::calib_issue::refinement_failed) + 1;

enum class method : std::uint8_t { auto_lift, two_step };
constexpr const char* to_string(method m) noexcept { return m == method::auto_lift ? "auto" : "two-step"; }

enum class outcome : std::uint8_t { good, flagged, bad, failed };

/// The warnings that state why a converged result may be far from the truth.
inline constexpr std::uint32_t uncertain_warnings = calib::calib_warning::imprecise | calib::calib_warning::ill_determined;

// ---- the one place that builds the solver options ----------------------------------------
// The solvers are being reworked (scaling, distortion-model selection, diagnostics); their new
// options go here, and both the test and the benchmark pick them up.

/// Options of the lifting-platform method for sensor s: today the defaults.
inline calib::auto_calib_options auto_options(const sim::random_sensor& s) noexcept {
  (void)s;
  return calib::auto_calib_options{};
}

/// Options of the two-step method for sensor s: the defaults, except the minimum pose count.
inline calib::two_step_options two_step_options(const sim::random_sensor& s) noexcept {
  calib::two_step_options o;
  // The sweep draws 12..30 poses; the documented minimum of 15 would fail every sensor with
  // fewer as too_few_steps, which says nothing about the solver.
  o.min_poses = static_cast<std::size_t>(s.pose_count) < o.min_poses ? static_cast<std::size_t>(s.pose_count) : o.min_poses;
  return o;
}

// ---- one case ------------------------------------------------------------------------------

struct case_result {
  std::uint64_t seed = 0;
  method m = method::auto_lift;
  status st = status::ok;
  calib::calib_issue issue = calib::calib_issue::none;
  outcome cls = outcome::failed;
  double rms_um = 0.0, rms_true_um = 0.0;      ///< 3-D, calibrated and true calibration
  double z_rms_um = 0.0, z_rms_true_um = 0.0;  ///< Z alone
  double ratio = std::numeric_limits<double>::infinity();
  double z_ratio = std::numeric_limits<double>::infinity();
  std::size_t eval_points = 0;  ///< points the true calibration maps (all, for a valid sensor)
  std::size_t unmapped = 0;     ///< of those, points the calibrated result does not map
  /// CPU time of the calibration call alone (std::clock: the process's CPU time, and the
  /// harness is single-threaded). Not wall time: the machines that run it are shared.
  double time_ms = 0.0;
  calib::lm_stop stop = calib::lm_stop::bad_start;  ///< of the last LM pass the solver ran
  int iterations = 0;
  double reprojection_rms_px = 0.0;
  std::uint32_t warnings = 0;      ///< calib_warning bits of the report
  double predicted_ratio = 0.0;    ///< the self-check's prediction of `ratio`
  calib::sensor_calibration cal{};
};

/// Everything one case needs, in caller storage.
struct workspace {
  sim::random_sensor sensor;
  sim::random_sensor_lift lift;
  sim::random_sensor_poses poses;
  sim::random_sensor_eval eval;
  calib::stripe_sample stripe[sim::random_sensor_max_steps * sim::random_sensor_max_stripe];
  calib::platform_step steps[sim::random_sensor_max_steps];
  calib::board_pose_view views[max_poses];
  calib::auto_calib_report auto_report;
  calib::two_step_report<max_poses> two_step_report;
};

/// Draws sensor `seed` and all its data into ws. The generator's status (ok for any seed with
/// the default ranges; the sweep test checks that).
inline status prepare(workspace& ws, std::uint64_t seed,
                      const sim::random_sensor_ranges& ranges = sim::random_sensor_ranges{}) noexcept {
  status s = sim::draw_random_sensor(seed, ws.sensor, ranges);
  if (s != status::ok) return s;
  if ((s = sim::make_lift_observations(ws.sensor, ws.lift)) != status::ok) return s;
  if ((s = sim::make_pose_observations(ws.sensor, ws.poses)) != status::ok) return s;
  return sim::make_evaluation(ws.sensor, ws.eval);
}

/// Errors of `cal` and of the truth on the evaluation set, the ratio and the class.
inline void evaluate(const workspace& ws, case_result& r) noexcept {
  double sum = 0.0, sum_true = 0.0, zsum = 0.0, zsum_true = 0.0;
  r.eval_points = r.unmapped = 0;
  for (std::size_t i = 0; i < ws.eval.count; ++i) {
    const sim::random_sensor_eval_point& q = ws.eval.points[i];
    const Eigen::Vector3d truth(q.x_mm, q.y_mm, q.z_mm);
    const ridgeline::result<Eigen::Vector3d> t = calib::map_to_world(ws.sensor.truth, q.u_px, q.v_px);
    if (!t) continue;
    ++r.eval_points;
    sum_true += (*t - truth).squaredNorm();
    zsum_true += (t->z() - q.z_mm) * (t->z() - q.z_mm);
    if (r.st != status::ok) continue;
    const ridgeline::result<Eigen::Vector3d> c = calib::map_to_world(r.cal, q.u_px, q.v_px);
    if (!c || !c->allFinite()) { ++r.unmapped; continue; }
    sum += (*c - truth).squaredNorm();
    zsum += (c->z() - q.z_mm) * (c->z() - q.z_mm);
  }
  const double n = r.eval_points ? static_cast<double>(r.eval_points) : 1.0;
  r.rms_true_um = 1000.0 * std::sqrt(sum_true / n);
  r.z_rms_true_um = 1000.0 * std::sqrt(zsum_true / n);
  if (r.st != status::ok) { r.cls = outcome::failed; return; }
  const double mapped = static_cast<double>(r.eval_points - r.unmapped);
  r.rms_um = mapped > 0.0 ? 1000.0 * std::sqrt(sum / mapped) : std::numeric_limits<double>::infinity();
  r.z_rms_um = mapped > 0.0 ? 1000.0 * std::sqrt(zsum / mapped) : std::numeric_limits<double>::infinity();
  r.ratio = r.unmapped ? std::numeric_limits<double>::infinity() : r.rms_um / r.rms_true_um;
  r.z_ratio = r.unmapped ? std::numeric_limits<double>::infinity() : r.z_rms_um / r.z_rms_true_um;
  if ((r.warnings & uncertain_warnings) != 0) r.cls = outcome::flagged;
  else r.cls = (r.unmapped == 0 && r.ratio <= good_ratio) ? outcome::good : outcome::bad;
}

/// Calibrates the prepared sensor of ws by method m and evaluates the result.
inline double cpu_ms_since(std::clock_t t0) noexcept {
  return 1000.0 * static_cast<double>(std::clock() - t0) / static_cast<double>(CLOCKS_PER_SEC);
}

inline case_result run(workspace& ws, method m) noexcept {
  case_result r;
  r.seed = ws.sensor.seed;
  r.m = m;
  const calib::dot_grid_board& board = ws.sensor.board;
  const std::int32_t w = ws.sensor.truth.image_width_px, h = ws.sensor.truth.image_height_px;
  if (m == method::auto_lift) {
    for (std::int32_t i = 0; i < ws.lift.step_count; ++i) {
      const sim::random_sensor_image& im = ws.lift.steps[i];
      ws.steps[i] = calib::platform_step{ws.lift.z_mm[i], im.dots, im.dot_count, im.stripe, im.stripe_count};
    }
    const calib::auto_calib_options opt = auto_options(ws.sensor);
    const std::clock_t t0 = std::clock();
    r.st = calib::auto_calibrate(board, ws.steps, static_cast<std::size_t>(ws.lift.step_count), w, h, ws.stripe,
                                 sizeof ws.stripe / sizeof ws.stripe[0], r.cal, ws.auto_report, opt);
    r.time_ms = cpu_ms_since(t0);
    r.issue = ws.auto_report.issue;
    r.stop = ws.auto_report.stop;
    r.iterations = ws.auto_report.iterations;
    r.reprojection_rms_px = ws.auto_report.reprojection_rms_px;
    r.warnings = ws.auto_report.warnings;
    r.predicted_ratio = ws.auto_report.predicted.ratio;
  } else {
    for (std::int32_t k = 0; k < ws.poses.pose_count; ++k) {
      const sim::random_sensor_image& im = ws.poses.poses[k];
      ws.views[k] = calib::board_pose_view{im.dots, im.dot_count, im.stripe, im.stripe_count};
    }
    const calib::two_step_options opt = two_step_options(ws.sensor);
    const std::clock_t t0 = std::clock();
    r.st = calib::two_step_calibrate<max_poses>(board, ws.views, static_cast<std::size_t>(ws.poses.pose_count),
                                                ws.poses.world_dots, ws.poses.world_dot_count, w, h, r.cal,
                                                ws.two_step_report, opt);
    r.time_ms = cpu_ms_since(t0);
    r.issue = ws.two_step_report.issue;
    // Step 3 (the world pose) runs after the camera's refinement has succeeded.
    r.stop = ws.two_step_report.world_stop != calib::lm_stop::bad_start ? ws.two_step_report.world_stop
                                                                          : ws.two_step_report.stop;
    r.iterations = ws.two_step_report.iterations;
    r.reprojection_rms_px = ws.two_step_report.reprojection_rms_px;
    r.warnings = ws.two_step_report.warnings;
    r.predicted_ratio = ws.two_step_report.predicted.ratio;
  }
  evaluate(ws, r);
  return r;
}

// ---- determinism -----------------------------------------------------------------------------

/// FNV-1a over the bytes of the values fed in: a fingerprint of a case's data and results.
struct fingerprint {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void bytes(const void* p, std::size_t n) noexcept {
    const unsigned char* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
  }
  void add(double v) noexcept { bytes(&v, sizeof v); }
  void add(std::uint64_t v) noexcept { bytes(&v, sizeof v); }
  void add(const calib::board_dot& d) noexcept {
    add(static_cast<std::uint64_t>(static_cast<std::uint16_t>(d.row)) << 16 | static_cast<std::uint16_t>(d.col));
    add(d.u_px);
    add(d.v_px);
  }
  void add(const calib::sensor_calibration& c) noexcept {
    const calib::camera_intrinsics& k = c.camera;
    const double v[] = {k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.k1, k.k2, k.k3, k.p1, k.p2, c.laser_in_camera.d_mm};
    for (double x : v) add(x);
    for (int i = 0; i < 9; ++i) add(c.world_to_camera.R(i / 3, i % 3));
    for (int i = 0; i < 3; ++i) { add(c.world_to_camera.t_mm(i)); add(c.laser_in_camera.n(i)); }
  }
};

/// The fingerprint of everything prepare() produced.
inline std::uint64_t data_fingerprint(const workspace& ws) noexcept {
  fingerprint f;
  f.add(ws.sensor.truth);
  for (std::int32_t i = 0; i < ws.lift.step_count; ++i) {
    const sim::random_sensor_image& im = ws.lift.steps[i];
    for (std::size_t k = 0; k < im.dot_count; ++k) f.add(im.dots[k]);
    for (std::size_t k = 0; k < im.stripe_count; ++k) { f.add(im.stripe[k].u_px); f.add(im.stripe[k].v_px); }
  }
  for (std::int32_t i = 0; i < ws.poses.pose_count; ++i) {
    const sim::random_sensor_image& im = ws.poses.poses[i];
    for (std::size_t k = 0; k < im.dot_count; ++k) f.add(im.dots[k]);
    for (std::size_t k = 0; k < im.stripe_count; ++k) { f.add(im.stripe[k].u_px); f.add(im.stripe[k].v_px); }
  }
  for (std::size_t k = 0; k < ws.poses.world_dot_count; ++k) f.add(ws.poses.world_dots[k]);
  for (std::size_t k = 0; k < ws.eval.count; ++k) {
    const sim::random_sensor_eval_point& q = ws.eval.points[k];
    const double v[] = {q.u_px, q.v_px, q.x_mm, q.y_mm, q.z_mm};
    for (double x : v) f.add(x);
  }
  return f.h;
}

/// The fingerprint of a case's outcome (status, issue, calibration, errors; not the time).
inline std::uint64_t result_fingerprint(const case_result& r) noexcept {
  fingerprint f;
  f.add(static_cast<std::uint64_t>(r.st) << 8 | static_cast<std::uint64_t>(r.issue));
  if (r.st == status::ok) f.add(r.cal);
  f.add(r.rms_um);
  f.add(r.rms_true_um);
  f.add(static_cast<std::uint64_t>(r.iterations));
  return f.h;
}

// ---- summaries ------------------------------------------------------------------------------

/// The q-quantile (0..1) of v[0, n) by linear interpolation between order statistics (sorts v).
inline double quantile(double* v, std::size_t n, double q) noexcept {
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v, v + n);
  const double pos = q * static_cast<double>(n - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  if (i + 1 >= n) return v[n - 1];
  const double f = pos - static_cast<double>(i);
  if (!std::isfinite(v[i + 1])) return f > 0.0 ? v[i + 1] : v[i];
  return v[i] + f * (v[i + 1] - v[i]);
}

/// The distribution of one method over a sweep.
struct summary {
  method m = method::auto_lift;
  std::size_t cases = 0, good = 0, flagged = 0, bad = 0, failed = 0;
  std::size_t flagged_beyond = 0;        ///< flagged with ratio > good_ratio (the warning was right)
  std::size_t by_issue[issue_count] = {};
  std::size_t failed_without_issue = 0;  ///< status != ok but issue none: an invariant breach
  std::size_t ok_with_issue = 0;         ///< status ok but issue set: likewise
  double ratio[max_cases] = {};          ///< converged cases
  double z_ratio[max_cases] = {};
  double clean_ratio[max_cases] = {};    ///< converged without an uncertainty warning
  std::size_t clean = 0;
  double time_ms[max_cases] = {};        ///< every case
  std::size_t converged = 0;
  double total_ms = 0.0;
  /// The first seeds of each non-good class, for reproduction.
  static constexpr std::size_t kept_seeds = 8;
  std::uint64_t bad_seeds[kept_seeds] = {}, failed_seeds[kept_seeds] = {};
  std::size_t n_bad_seeds = 0, n_failed_seeds = 0;

  void add(const case_result& r) noexcept {
    if (cases >= max_cases) return;
    time_ms[cases] = r.time_ms;
    total_ms += r.time_ms;
    ++cases;
    if (r.st == status::ok && r.issue != calib::calib_issue::none) ++ok_with_issue;
    if (r.cls == outcome::failed) {
      ++failed;
      ++by_issue[static_cast<std::size_t>(r.issue) < issue_count ? static_cast<std::size_t>(r.issue) : 0];
      if (r.issue == calib::calib_issue::none) ++failed_without_issue;
      if (n_failed_seeds < kept_seeds) failed_seeds[n_failed_seeds++] = r.seed;
      return;
    }
    ratio[converged] = r.ratio;
    z_ratio[converged] = r.z_ratio;
    ++converged;
    if (r.cls != outcome::flagged) clean_ratio[clean++] = r.ratio;
    if (r.cls == outcome::good) {
      ++good;
    } else if (r.cls == outcome::flagged) {
      ++flagged;
      if (!(r.ratio <= good_ratio)) ++flagged_beyond;
    } else {
      ++bad;
      if (n_bad_seeds < kept_seeds) bad_seeds[n_bad_seeds++] = r.seed;
    }
  }
  /// Failures whose cause is the solver's (the linear start or the refinement), not the input's.
  std::size_t numeric_failures() const noexcept {
    return by_issue[static_cast<std::size_t>(calib::calib_issue::init_failed)] +
           by_issue[static_cast<std::size_t>(calib::calib_issue::refinement_failed)];
  }
};

/// Order statistics of a summary (computed on copies; the summary is unchanged).
struct figures {
  double ratio_median = 0.0, ratio_p95 = 0.0, ratio_worst = 0.0;
  double z_ratio_median = 0.0, z_ratio_p95 = 0.0, z_ratio_worst = 0.0;
  double ms_median = 0.0, ms_p95 = 0.0, ms_worst = 0.0;
  /// Over the results returned without an uncertainty warning: what the goals bound.
  double clean_median = 0.0, clean_p95 = 0.0, clean_worst = 0.0;
};

inline figures figures_of(const summary& s) noexcept {
  static double tmp[max_cases];  // single-threaded harness; too large for some stacks
  figures f;
  std::copy(s.ratio, s.ratio + s.converged, tmp);
  f.ratio_median = quantile(tmp, s.converged, 0.5);
  f.ratio_p95 = quantile(tmp, s.converged, 0.95);
  f.ratio_worst = s.converged ? tmp[s.converged - 1] : std::numeric_limits<double>::quiet_NaN();
  std::copy(s.z_ratio, s.z_ratio + s.converged, tmp);
  f.z_ratio_median = quantile(tmp, s.converged, 0.5);
  f.z_ratio_p95 = quantile(tmp, s.converged, 0.95);
  f.z_ratio_worst = s.converged ? tmp[s.converged - 1] : std::numeric_limits<double>::quiet_NaN();
  std::copy(s.clean_ratio, s.clean_ratio + s.clean, tmp);
  f.clean_median = quantile(tmp, s.clean, 0.5);
  f.clean_p95 = quantile(tmp, s.clean, 0.95);
  f.clean_worst = s.clean ? tmp[s.clean - 1] : std::numeric_limits<double>::quiet_NaN();
  std::copy(s.time_ms, s.time_ms + s.cases, tmp);
  f.ms_median = quantile(tmp, s.cases, 0.5);
  f.ms_p95 = quantile(tmp, s.cases, 0.95);
  f.ms_worst = s.cases ? tmp[s.cases - 1] : std::numeric_limits<double>::quiet_NaN();
  return f;
}

/// The enumerator's name of a calib_issue (to_string gives a sentence; tables want the name).
inline const char* issue_name(calib::calib_issue i) noexcept {
  static const char* const names[issue_count] = {
      "none", "bad_board", "bad_image_size", "too_few_steps", "too_many_steps", "equal_z", "too_few_dots",
      "dot_out_of_board", "collinear_dots", "workspace_too_small", "too_few_stripe_points", "stripe_collinear",
      "parallel_poses", "bad_world_pose", "init_failed", "refinement_failed"};
  const std::size_t k = static_cast<std::size_t>(i);
  return k < issue_count ? names[k] : "unknown";
}

/// "refinement_failed 12, init_failed 1" (or "none") into buf.
inline void format_causes(const summary& s, char* buf, std::size_t n) noexcept {
  std::size_t used = 0;
  buf[0] = '\0';
  for (std::size_t i = 0; i < issue_count; ++i) {
    if (!s.by_issue[i] || used >= n) continue;
    const int k = std::snprintf(buf + used, n - used, "%s%s %zu", used ? ", " : "", issue_name(static_cast<calib::calib_issue>(i)),
                                s.by_issue[i]);
    if (k > 0) used += static_cast<std::size_t>(k);
  }
  if (used == 0) std::snprintf(buf, n, "none");
}

/// The drawn geometry of a sensor on one line, for reproducing a case by its seed.
inline void describe(const sim::random_sensor& s, char* buf, std::size_t n) noexcept {
  const calib::camera_intrinsics& c = s.truth.camera;
  std::snprintf(buf, n,
                "seed %llu: %dx%d px, hfov %.1f deg (fx %.1f), k1 %+.3f k2 %+.3f k3 %+.3f p1 %+.1e p2 %+.1e; "
                "stand-off %.0f mm, triangulation %.1f deg (camera tilt %.1f), roll %.0f deg, stripe %.0f deg; "
                "board %dx%d pitch %.2f mm dot %.2f mm (coverage %.2f); lift %d steps over %.1f mm; %d poses; "
                "noise dot %.3f px, stripe %.3f px",
                static_cast<unsigned long long>(s.seed), s.truth.image_width_px, s.truth.image_height_px, s.hfov_deg,
                c.fx_px, c.k1, c.k2, c.k3, c.p1, c.p2, s.standoff_mm, s.triangulation_deg, s.camera_tilt_deg,
                s.camera_roll_deg, s.stripe_angle_deg, s.board.rows, s.board.cols, s.board.pitch_mm,
                s.board.dot_diameter_mm, s.coverage, s.lift_steps, s.lift_mm, s.pose_count, s.sigma_dot_px,
                s.sigma_stripe_px);
}

/// The seed of case i of a sweep starting at `first_seed` (consecutive: case i is seed first + i).
constexpr std::uint64_t case_seed(std::uint64_t first_seed, std::size_t i) noexcept { return first_seed + i; }

}  // namespace calib_sweep

#endif  // RIDGELINE_TESTS_CALIB_CALIB_SWEEP_HPP
