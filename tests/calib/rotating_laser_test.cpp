// Tests of the rotating-laser calibration (calib/rotating_laser.hpp) on rendered board frames
// (sim/sweep_board.hpp): random geometries (f 600..2000 px at 640 px, scaled to 320 px here,
// 250..600 mm, random laser axis offset and tilt, step and distortion), the board detected,
// its pose from the true camera, the laser lines extracted and calibrated.
//
// Tolerances. The line centres carry ~0.03 px of noise per column (2 DN on a 180 DN, 1.5 px
// sigma sheet); one board pose's plane from 63 dots at ~0.02 px is good to ~0.01 mm in depth
// at these sizes. Over 40 such geometries bench_sweep_calib measured per-frame plane errors of
// 0.007 degrees RMS (p95 0.017) and 0.003 mm RMS (p95 0.008) at the working distance, the
// step to 0.06 % and a joint fit RMS of ~0.005 mm. The tests require 0.05 degrees, 0.05 mm,
// 0.5 % of the step and 0.02 mm RMS: 3-6x the p95, still 10x below what a wrong axis or
// a step off by a frame gives (the step here is 0.5..3 degrees).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/rotating_laser.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/sweep_board.hpp"

namespace ridgeline_test_rotating_laser_test {

namespace {

using namespace ridgeline;
using namespace ridgeline::calib;

constexpr int W = 320, H = 240;

struct run {
  sim::sweep_board_setup su;
  std::vector<laser_board_point> pts;
  std::size_t outliers = 0;
};

// Renders, detects and extracts: the points of every frame at every pose.
bool simulate(std::uint64_t seed, std::int32_t frames, std::int32_t poses, run& out, double stripe_noise = 2.0) {
  if (sim::make_sweep_board_setup(seed, W, H, frames, poses, out.su) != status::ok) return false;
  out.su.scene.stripe_look.noise_sigma_dn = stripe_noise;
  static board_detector<16384, 2048, 128> det;
  static frame_extractor<std::uint8_t, 512> fx;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  if (fx.configure(cfg) != status::ok) return false;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(W * H));
  std::vector<sim::dot_truth> dt(63);
  std::vector<sim::stripe_truth> st(W);
  std::vector<stripe_point> prof(W);
  out.pts.assign(static_cast<std::size_t>(poses * frames * W), laser_board_point{});
  std::size_t n = 0;
  for (std::int32_t p = 0; p < poses; ++p) {
    const mutable_image_view<std::uint8_t> view{img.data(), W, H, W, 8};
    if (sim::render_board_image(out.su.scene, out.su.board_to_camera[p], seed * 31 + p, view, dt.data(), dt.size()) != status::ok)
      return false;
    board_dot dots[128];
    const board_detection d = det.detect(image_view<std::uint8_t>(img.data(), W, H, W), out.su.scene.board,
                                         board_detect_config{}, dots, 128);
    if (!d.ok()) return false;
    pose bp;
    two_step_report<4> tr;
    if (two_step_board_pose(out.su.scene.board, out.su.scene.camera, dots, static_cast<std::size_t>(d.found), bp, tr) != status::ok)
      return false;
    for (std::int32_t f = 0; f < frames; ++f) {
      if (sim::render_sweep_board_frame(out.su.scene, out.su.board_to_camera[p], out.su.laser, f, seed * 977 + p * 101 + f,
                                        view, st.data(), st.size()) != status::ok)
        return false;
      if (fx.extract(image_view<std::uint8_t>(img.data(), W, H, W), prof.data(), prof.size()) != status::ok) return false;
      profile_points_report rep;
      board_points_from_profile(out.su.scene.camera, bp, p, f, stripe_axis::cols, prof.data(), prof.size(), true,
                                out.pts.data(), out.pts.size(), &n, &rep);
      out.outliers += rep.outliers;
    }
  }
  out.pts.resize(n);
  return true;
}

// Distance error at the working distance: the truth plane's point nearest (0, 0, z) against the
// estimated plane.
double distance_error_mm(const sweep::frame_plane& truth, const sweep::frame_plane& est, double z_mm) {
  const Eigen::Vector3d n(truth.n[0], truth.n[1], truth.n[2]);
  const Eigen::Vector3d q(0.0, 0.0, z_mm);
  const Eigen::Vector3d x = q - n * (n.dot(q) - truth.d_mm);
  return std::fabs(est.n[0] * x.x() + est.n[1] * x.y() + est.n[2] * x.z() - est.d_mm);
}

double working_z(const run& r) {
  double z = 0.0;
  for (const laser_board_point& p : r.pts) z += p.x_mm[2];
  return z / static_cast<double>(r.pts.size());
}

}  // namespace

TEST_CASE("rotating laser: recovered planes match the truth on random geometries, uniform and per-frame angles") {
  const double deg = 3.14159265358979323846 / 180.0;
  // Two random set-ups (the benchmark covers 40); the seeds were not tuned.
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    CAPTURE(seed);
    run r;
    REQUIRE(simulate(seed, 8, 3, r));
    REQUIRE(r.pts.size() > 1000);
    const double z = working_z(r);
    for (laser_angles mode : {laser_angles::uniform, laser_angles::per_frame}) {
      CAPTURE(static_cast<int>(mode));
      rotating_laser_options opt;
      opt.angles = mode;
      sweep::rotating_laser est;
      static rotating_laser_report<256> rep;
      const status s = rotating_laser_calibrate<256>(r.pts.data(), r.pts.size(), est, rep, opt);
      CAPTURE(std::string(to_string(rep.stop)));
      CAPTURE(rep.iterations);
      CAPTURE(rep.rms_mm);
      REQUIRE(s == status::ok);
      CHECK(rep.frames == 8);
      CHECK(rep.poses == 3);
      CHECK(rep.rms_mm < 0.02);
      CHECK(rep.rms_mm <= rep.initial_rms_mm + 1e-9 * (1.0 + rep.initial_rms_mm));
      // The axis direction (up to sign) and the step.
      const Eigen::Vector3d kt(r.su.laser.axis_dir), ke(est.axis_dir);
      CHECK(std::acos(std::fmin(1.0, std::fabs(kt.dot(ke)))) < 1.0 * deg);
      const double step_sign = kt.dot(ke) > 0.0 ? 1.0 : -1.0;
      CHECK(std::fabs(step_sign * est.step_rad - r.su.laser.step_rad) < 0.005 * std::fabs(r.su.laser.step_rad));
      for (std::int32_t f = 0; f < 8; ++f) {
        CAPTURE(f);
        const sweep::frame_plane t = sweep::plane_of_frame(r.su.laser, f);
        const sweep::frame_plane e = calibrated_plane(est, rep, f);
        CHECK(plane_angle_rad(t, e) < 0.05 * deg);
        CHECK(distance_error_mm(t, e, z) < 0.05);
      }
      // The axis point lies on the true axis within the depth accuracy scaled by the lever.
      const Eigen::Vector3d pt(r.su.laser.axis_point_mm), pe(est.axis_point_mm);
      const Eigen::Vector3d off = (pe - pt) - kt * kt.dot(pe - pt);
      CHECK(off.norm() < 1.0);
    }
  }
}

TEST_CASE("rotating laser: non-uniform encoder angles need per_frame, which recovers them") {
  run r;
  REQUIRE(simulate(11, 8, 3, r, 0.0));
  // Re-render is costly; instead perturb the truth: move each frame's points onto a plane at a
  // jittered angle by rebuilding the points geometrically from the same board rays.
  // Simpler and exact: replace every point by its projection onto the jittered frame plane
  // along its camera ray (the point stays on its board ray and so on the board).
  const double deg = 3.14159265358979323846 / 180.0;
  double jitter[8];
  sim::rng g(5);
  for (double& j : jitter) j = g.uniform(-0.3, 0.3) * deg;
  std::vector<laser_board_point> moved;
  // Board planes per pose from the true poses.
  for (const laser_board_point& p : r.pts) {
    sweep::rotating_laser l = r.su.laser;
    l.angle0_rad += jitter[p.frame];
    const sweep::frame_plane pl = sweep::plane_of_frame(l, p.frame);
    const sweep::frame_plane board = board_plane_of_pose(r.su.board_to_camera[p.pose]);
    // The line where pl meets the board; the old point moved onto it along the board, across
    // the line: X' = X + s m with m in the board, perpendicular to the new line.
    const Eigen::Vector3d nb(board.n), nl(pl.n), X(p.x_mm);
    const Eigen::Vector3d dir = nb.cross(nl);
    const Eigen::Vector3d m = dir.cross(nb).normalized();
    const double s = (pl.d_mm - nl.dot(X)) / nl.dot(m);
    laser_board_point q = p;
    const Eigen::Vector3d Y = X + s * m;
    for (int i = 0; i < 3; ++i) q.x_mm[i] = Y(i);
    moved.push_back(q);
  }
  sweep::rotating_laser est;
  static rotating_laser_report<256> rep;
  rotating_laser_options opt;
  REQUIRE(rotating_laser_calibrate<256>(moved.data(), moved.size(), est, rep, opt) == status::ok);
  CHECK(rep.rms_mm > 0.1);  // the uniform model cannot follow 0.3 degree jitter
  opt.angles = laser_angles::per_frame;
  REQUIRE(rotating_laser_calibrate<256>(moved.data(), moved.size(), est, rep, opt) == status::ok);
  CHECK(rep.rms_mm < 0.03);
  const double z = working_z(r);
  for (std::int32_t f = 0; f < 8; ++f) {
    sweep::rotating_laser l = r.su.laser;
    l.angle0_rad += jitter[f];
    const sweep::frame_plane t = sweep::plane_of_frame(l, f);
    const sweep::frame_plane e = calibrated_plane(est, rep, f);
    CHECK(plane_angle_rad(t, e) < 0.05 * deg);
    CHECK(distance_error_mm(t, e, z) < 0.05);
  }
}

TEST_CASE("rotating laser: every failure is a status") {
  run r;
  REQUIRE(simulate(21, 6, 2, r));
  sweep::rotating_laser est, before;
  static rotating_laser_report<256> rep;
  // Null points / a frame out of range.
  CHECK(rotating_laser_calibrate<256>(nullptr, 0, est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::bad_input);
  std::vector<laser_board_point> bad = r.pts;
  bad[0].frame = 300;
  CHECK(rotating_laser_calibrate<256>(bad.data(), bad.size(), est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::bad_input);
  // One pose only.
  std::vector<laser_board_point> one;
  for (const laser_board_point& p : r.pts)
    if (p.pose == 0) one.push_back(p);
  CHECK(rotating_laser_calibrate<256>(one.data(), one.size(), est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::too_few_poses);
  // Two frames only seen by both poses (the others by one pose).
  std::vector<laser_board_point> few;
  for (const laser_board_point& p : r.pts)
    if (p.frame < 2 || p.pose == 0) few.push_back(p);
  CHECK(rotating_laser_calibrate<256>(few.data(), few.size(), est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::too_few_frames);
  // A laser that does not turn: every frame's points put on frame 0's plane.
  std::vector<laser_board_point> still;
  for (const laser_board_point& p : r.pts)
    if (p.frame == 0)
      for (std::int32_t f = 0; f < 6; ++f) { laser_board_point q = p; q.frame = f; still.push_back(q); }
  CHECK(rotating_laser_calibrate<256>(still.data(), still.size(), est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::parallel_planes);
  // Planes that are not a pencil: a translating laser (frame f's points shifted along the
  // normal of frame 0, i.e. parallel planes would be caught above; here each frame's plane is
  // translated by 5 mm * f along the axis-perpendicular direction, so the planes do not share
  // a line).
  std::vector<laser_board_point> shifted;
  {
    const sweep::frame_plane p0 = sweep::plane_of_frame(r.su.laser, 0);
    for (const laser_board_point& p : r.pts) {
      laser_board_point q = p;
      for (int i = 0; i < 3; ++i) q.x_mm[i] += 5.0 * p.frame * p0.n[i] * (p.frame % 2 ? 1.0 : -1.0);
      shifted.push_back(q);
    }
  }
  CHECK(rotating_laser_calibrate<256>(shifted.data(), shifted.size(), est, rep) == status::invalid_argument);
  CHECK(rep.issue == rotating_laser_issue::not_a_pencil);
  // Nothing was written on failure.
  CHECK(est.axis_dir[1] == before.axis_dir[1]);
  CHECK(est.step_rad == before.step_rad);
  // The refinement's iteration limit.
  rotating_laser_options opt;
  opt.lm.max_iterations = 0;
  CHECK(rotating_laser_calibrate<256>(r.pts.data(), r.pts.size(), est, rep, opt) == status::numeric_failure);
  CHECK(rep.issue == rotating_laser_issue::refinement_failed);
  opt.angles = laser_angles::per_frame;
  CHECK(rotating_laser_calibrate<256>(r.pts.data(), r.pts.size(), est, rep, opt) == status::numeric_failure);
  CHECK(rep.issue == rotating_laser_issue::refinement_failed);
}

}  // namespace ridgeline_test_rotating_laser_test
