// Stereo calibration (calib/stereo_calibrate.hpp) on random rigs (sim/stereo_board.hpp):
// baselines 60..200 mm, toe-in, roll, focal lengths, distortion and boards drawn at random, the
// dots' truth from the simulator's own projection (the area centroid of the projected outline,
// what a board detector measures) plus Gaussian noise. The recovered intrinsics and relative
// pose must lie within a few reported sigmas of the truth, and the sigmas must scale with the
// noise; poses seen by one camera only; the robust start; every failure outcome. One rig is
// also rendered and detected (board_detect.hpp) end to end.
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/stereo_calibrate.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/stereo_board.hpp"
#include "../sweep_mode.hpp"

namespace stereo_calibrate_test {

using namespace ridgeline;
using namespace ridgeline::calib;

constexpr std::size_t max_poses = 16;
constexpr std::size_t max_dots = 80;  // 8 x 10

struct data_set {
  sim::stereo_board_scene scene{};
  pose board_to_left[max_poses];
  board_dot dots[2][max_poses][max_dots];
  stereo_pose_view views[max_poses];
  std::size_t pose_count = 0;
};

// Random rig `seed`, `n` poses, dots from the simulator's truth with noise sigma_px.
inline bool make(data_set& d, std::uint64_t seed, std::size_t n, double sigma_px) {
  d.scene = sim::random_stereo_board_scene(seed);
  d.pose_count = n;
  if (sim::make_stereo_board_poses(d.scene, static_cast<std::int32_t>(n), seed + 1, d.board_to_left) != status::ok) return false;
  sim::rng noise(seed + 2);
  for (int side = 0; side < 2; ++side) {
    const sim::calib_scene cs = sim::camera_scene(d.scene, side);
    for (std::size_t p = 0; p < n; ++p) {
      sim::dot_truth truth[max_dots];
      if (sim::board_ground_truth(cs, sim::board_to_camera(d.scene, d.board_to_left[p], side), truth, max_dots) != status::ok)
        return false;
      const std::size_t nd = static_cast<std::size_t>(d.scene.board.rows * d.scene.board.cols);
      for (std::size_t i = 0; i < nd; ++i)
        d.dots[side][p][i] = board_dot{truth[i].row, truth[i].col, truth[i].area_u_px + noise.normal(0.0, sigma_px),
                                       truth[i].area_v_px + noise.normal(0.0, sigma_px)};
      if (side == 0) { d.views[p].left = d.dots[0][p]; d.views[p].left_count = nd; }
      else { d.views[p].right = d.dots[1][p]; d.views[p].right_count = nd; }
    }
  }
  return true;
}

inline Eigen::Matrix<double, 9, 1> params_of(const camera_intrinsics& c) {
  Eigen::Matrix<double, 9, 1> k;
  k << c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.k1, c.k2, c.k3, c.p1, c.p2;
  return k;
}

// Errors over sigma of every determined parameter: the worst, and how many beyond 3.
struct z_tally {
  double worst = 0.0;
  int beyond3 = 0;
  int count = 0;
  void add(double err, double sigma) {
    if (!(sigma > 0.0) || !std::isfinite(sigma)) return;  // fixed or undetermined
    const double z = std::fabs(err) / sigma;
    worst = std::fmax(worst, z);
    beyond3 += z > 3.0;
    ++count;
  }
};

// Adds the solution's z-scores against the truth of d; returns the baseline error (mm).
template <std::size_t N>
inline double tally(const data_set& d, const stereo::stereo_rig& rig, const stereo_calib_report<N>& rep, z_tally& z) {
  const camera_intrinsics truth[2] = {d.scene.rig.left.camera, d.scene.rig.right.camera};
  const camera_intrinsics est[2] = {rig.left.camera, rig.right.camera};
  for (int c = 0; c < 2; ++c) {
    const Eigen::Matrix<double, 9, 1> e = params_of(est[c]) - params_of(truth[c]);
    for (int j = 0; j < 9; ++j) z.add(e(j), rep.camera[c].sigma(j));
  }
  const Eigen::Vector3d dr = vector_from_rotation(rig.right_from_left.R) - vector_from_rotation(d.scene.rig.right_from_left.R);
  const Eigen::Vector3d dt = rig.right_from_left.t_mm - d.scene.rig.right_from_left.t_mm;
  for (int j = 0; j < 3; ++j) {
    z.add(dr(j), rep.pose_sigma(j));
    z.add(dt(j), rep.pose_sigma(3 + j));
  }
  const double db = rig.right_from_left.t_mm.norm() - d.scene.rig.right_from_left.t_mm.norm();
  z.add(db, rep.baseline_sigma_mm);
  return db;
}

// Runs random rigs 1..rigs (noise 0.065..0.2 px, by seed) with distortion model `model`; z-scores of the determined parameters
// (fixed ones skipped), and the errors per 0.1 px of noise.
struct sweep_result {
  z_tally z;
  int rigs = 0;
  double worst_rel_baseline = 0.0, worst_rot_rad = 0.0, worst_f_rel = 0.0, worst_rms_ratio = 0.0, min_rms_ratio = 1e9;
};

inline sweep_result sweep(distortion_model model, std::uint64_t rigs) {
  sweep_result r;
  for (std::uint64_t seed = 1; seed <= rigs; ++seed) {
    static data_set d;
    const double sigma_px = 0.05 + 0.015 * static_cast<double>(1 + (seed - 1) % 10);  // 0.065 .. 0.2 px
    REQUIRE(make(d, 1000 * seed, 12, sigma_px));
    stereo::stereo_rig rig;
    static stereo_calib_report<max_poses> rep;
    stereo_calib_options opt;
    opt.distortion = model;
    const status s = stereo_calibrate<max_poses>(d.scene.board, d.views, d.pose_count, 640, 480, 640, 480, rig, rep, opt);
    INFO("seed " << seed << " issue " << to_string(rep.issue));
    REQUIRE(s == status::ok);
    CHECK((rep.stop == lm_stop::converged || rep.stop == lm_stop::damping_limit));
    ++r.rigs;
    const double db = tally(d, rig, rep, r.z);
    // The residual RMS (Euclidean, per dot) is sqrt(2) times the noise per axis, less the
    // fitted parameters' share.
    for (int c = 0; c < 2; ++c) {
      const double ratio = rep.camera[c].reprojection_rms_px / (std::sqrt(2.0) * sigma_px);
      r.worst_rms_ratio = std::fmax(r.worst_rms_ratio, ratio);
      r.min_rms_ratio = std::fmin(r.min_rms_ratio, ratio);
    }
    const double scale = sigma_px / 0.1;
    r.worst_rel_baseline = std::fmax(r.worst_rel_baseline, std::fabs(db) / d.scene.rig.right_from_left.t_mm.norm() / scale);
    r.worst_rot_rad = std::fmax(r.worst_rot_rad,
                                calib::detail::rotation_angle(rig.right_from_left.R * d.scene.rig.right_from_left.R.transpose()) / scale);
    r.worst_f_rel = std::fmax(r.worst_f_rel, std::fabs(rig.left.camera.fx_px / d.scene.rig.left.camera.fx_px - 1.0) / scale);
    r.worst_f_rel = std::fmax(r.worst_f_rel, std::fabs(rig.right.camera.fx_px / d.scene.rig.right.camera.fx_px - 1.0) / scale);
    CHECK(rep.common_poses == 12);
    CHECK(rep.init_inliers >= 6);
    CHECK(rep.baseline_sigma_mm > 0.0);
    CHECK(rep.rotation_sigma_rad > 0.0);
  }
  MESSAGE("stereo calibration, distortion " << std::string(model == distortion_model::automatic ? "auto" : "k1k2p1p2") << ", " << r.rigs << " rigs: worst |err|/sigma "
          << r.z.worst << ", " << r.z.beyond3 << " of " << r.z.count << " beyond 3 sigma; worst per 0.1 px noise: baseline "
          << 1e2 * r.worst_rel_baseline << " %, rotation " << r.worst_rot_rad * 1e3 << " mrad, fx " << 1e2 * r.worst_f_rel
          << " %; rms / (sqrt 2 noise) " << r.min_rms_ratio << " .. " << r.worst_rms_ratio);
  return r;
}

// The tests stay inside the namespace: in a unity build its names must not meet the other files'.

TEST_CASE("stereo calibration: random rigs recover the truth within the reported sigmas") {
  // The model of the truth (k3 = 0): every error must be within the sigmas. 4 rigs in the unit
  // suites (the sanitizer build is ~30x slower here), 24 with RIDGELINE_SWEEP_FULL=1
  // (tests/sweep_mode.hpp).
  const std::uint64_t rigs = ridgeline_test_sweep::full() ? 24 : 4;
  const sweep_result r = sweep(distortion_model::k1k2p1p2, rigs);
  CHECK(r.rigs == static_cast<int>(rigs));
  CHECK(r.z.count > 20 * static_cast<int>(rigs));
  CHECK(r.z.worst < 5.0);
  CHECK(r.z.beyond3 <= r.z.count / 50 + 1);
  CHECK(r.min_rms_ratio > 0.8);
  CHECK(r.worst_rms_ratio < 1.1);
  CHECK(r.worst_rel_baseline < 0.01);  // 1 % of the baseline per 0.1 px of noise
  // The rotation is the least determined part, and how well depends on the rig (up to 8 mrad
  // per 0.1 px over 24 rigs, within 3.5 of its sigmas): a loose bound, the sigmas above decide.
  CHECK(r.worst_rot_rad < 1.5e-2);
  CHECK(r.worst_f_rel < 0.01);
  // The automatic choice fixes terms the data barely see (boards in the common view leave the
  // image corners empty), which biases the rest by a little more than their sigmas: figures
  // only, and the same tolerances on the errors.
  const sweep_result a = sweep(distortion_model::automatic, ridgeline_test_sweep::full() ? 12 : 2);
  CHECK(a.worst_rms_ratio < 1.1);
  CHECK(a.worst_rel_baseline < 0.01);
  CHECK(a.worst_rot_rad < 1.5e-2);
  CHECK(a.worst_f_rel < 0.01);
}

TEST_CASE("stereo calibration: board poses seen by one camera only") {
  static data_set d;
  REQUIRE(make(d, 777, 14, 0.1));
  // Poses 0-2: the right camera missed the board; 3-4: the left one did.
  for (std::size_t p = 0; p < 3; ++p) { d.views[p].right = nullptr; d.views[p].right_count = 0; }
  for (std::size_t p = 3; p < 5; ++p) { d.views[p].left = nullptr; d.views[p].left_count = 0; }
  stereo::stereo_rig rig;
  static stereo_calib_report<max_poses> rep;
  stereo_calib_options opt;
  opt.distortion = distortion_model::k1k2p1p2;
  REQUIRE(stereo_calibrate<max_poses>(d.scene.board, d.views, d.pose_count, 640, 480, 640, 480, rig, rep, opt) == status::ok);
  CHECK(rep.camera[0].views == 12);
  CHECK(rep.camera[1].views == 11);
  CHECK(rep.common_poses == 9);
  z_tally z;
  tally(d, rig, rep, z);
  CHECK(z.count >= 22);
  CHECK(z.worst < 5.0);
  // A right-only pose's board is placed in the left frame through the relative pose.
  for (std::size_t p = 3; p < 5; ++p) {
    const double dt = (rep.board_to_left[p].t_mm - d.board_to_left[p].t_mm).norm();
    CHECK(dt < 0.01 * d.board_to_left[p].t_mm.norm());
  }
}

TEST_CASE("stereo board poses: the draw's tilt and shift are honoured, every dot inside both images") {
  // A board pose's tilt and shift, measured in the rig frame from the pose itself: the board's
  // normal against the rig's axis, and its centre's lateral offset over its distance.
  struct drawn {
    double tilt_deg, shift_x, shift_y;
  };
  const auto measure = [](const sim::stereo_board_scene& s, const pose& board_to_left) {
    const Eigen::Matrix3d rig_R = s.rig_to_left.R.transpose() * board_to_left.R;
    const Eigen::Vector3d centre_b(0.5 * (s.board.cols - 1) * s.board.pitch_mm, 0.5 * (s.board.rows - 1) * s.board.pitch_mm,
                                   0.0);
    const Eigen::Vector3d c =
        s.rig_to_left.R.transpose() * (board_to_left.R * centre_b + board_to_left.t_mm - s.rig_to_left.t_mm);
    const double cos_tilt = std::fmin(1.0, -rig_R(2, 2));  // the untilted board faces -Z of the rig
    return drawn{std::acos(cos_tilt) * 180.0 / 3.14159265358979323846, c.x() / c.z(), c.y() / c.z()};
  };
  constexpr std::int32_t n = 30;
  pose poses[n];
  int spread_wider = 0, tilted_further = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    sim::stereo_board_scene s = sim::random_stereo_board_scene(300 + seed);
    for (const sim::board_pose_draw draw : {sim::board_pose_draw{}, sim::board_pose_draw{50.0, 0.20}}) {
      s.draw = draw;
      INFO("rig " << seed << " draw " << draw.max_tilt_deg << " deg, " << draw.max_shift);
      REQUIRE(sim::make_stereo_board_poses(s, n, seed, poses) == status::ok);
      for (const pose& p : poses) {
        const drawn d = measure(s, p);
        CHECK(d.tilt_deg <= draw.max_tilt_deg + 1e-6);
        CHECK(std::fabs(d.shift_x) <= draw.max_shift + 1e-9);
        CHECK(std::fabs(d.shift_y) <= 0.8 * draw.max_shift + 1e-9);
        for (int side = 0; side < 2; ++side)
          CHECK(sim::all_dots_inside(sim::camera_scene(s, side), sim::board_to_camera(s, p, side), 0.0));
        if (draw.max_shift > 0.1) {
          spread_wider += std::fabs(d.shift_x) > 0.1;
          tilted_further += d.tilt_deg > 35.0;
        }
      }
    }
  }
  // The wider draw is used: of its 180 poses, some lie beyond the default's shift and tilt.
  CHECK(spread_wider > 10);
  CHECK(tilted_further > 10);
  // Draws outside the documented ranges are refused.
  sim::stereo_board_scene s = sim::random_stereo_board_scene(301);
  for (const sim::board_pose_draw bad : {sim::board_pose_draw{9.0, 0.1}, sim::board_pose_draw{81.0, 0.1},
                                         sim::board_pose_draw{35.0, -0.01}, sim::board_pose_draw{35.0, 1.5}}) {
    s.draw = bad;
    CHECK(sim::make_stereo_board_poses(s, 4, 1, poses) == status::invalid_argument);
  }
}

TEST_CASE("stereo calibration: the relative pose's start ignores a wrong candidate") {
  sim::rng g(5);
  pose cand[8];
  const Eigen::Vector3d r0(0.01, -0.2, 0.03), t0(-120.0, 1.0, 5.0);
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
  for (int i = 0; i < 7; ++i) {
    cand[i].R = rotation_from_vector(r0 + Eigen::Vector3d(g.normal(), g.normal(), g.normal()) * 1e-3);
    cand[i].t_mm = t0 + Eigen::Vector3d(g.normal(), g.normal(), g.normal()) * 0.2;
    sum += cand[i].R;
    tsum += cand[i].t_mm;
  }
  cand[7].R = rotation_from_vector(r0 + Eigen::Vector3d(0.0, 0.1, 0.0));  // a board detected with a wrong index
  cand[7].t_mm = t0 + Eigen::Vector3d(30.0, 0.0, 0.0);
  std::size_t inliers = 0;
  double spread_rad = 0.0, spread_mm = 0.0;
  const pose p = calib::detail::robust_relative_pose<8>(cand, 8, inliers, spread_rad, spread_mm);
  CHECK(inliers == 7);
  const Eigen::Matrix3d mean_R = nearest_rotation(sum);
  CHECK(calib::detail::rotation_angle(p.R * mean_R.transpose()) < 1e-12);
  CHECK((p.t_mm - tsum / 7.0).norm() < 1e-9);
  CHECK(spread_rad > 1e-4);
  CHECK(spread_rad < 5e-3);
  CHECK(spread_mm < 1.0);
  // Equal candidates (no noise) all count.
  for (int i = 0; i < 8; ++i) cand[i] = cand[0];
  (void)calib::detail::robust_relative_pose<8>(cand, 8, inliers, spread_rad, spread_mm);
  CHECK(inliers == 8);
}

TEST_CASE("stereo calibration: every failure is a status and an issue, the rig left unchanged") {
  static data_set d;
  REQUIRE(make(d, 4242, 8, 0.1));
  static stereo_calib_report<max_poses> rep;
  stereo::stereo_rig rig;
  rig.right_from_left.t_mm = Eigen::Vector3d(1.0, 2.0, 3.0);  // a marker: must survive failures
  const auto run = [&](const stereo_pose_view* v, std::size_t n, const dot_grid_board& b, std::int32_t w = 640) {
    return stereo_calibrate<max_poses>(b, v, n, w, 480, 640, 480, rig, rep);
  };
  const dot_grid_board board = d.scene.board;
  dot_grid_board bad_board = board;
  bad_board.rows = 1;
  CHECK(run(d.views, 8, bad_board) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::bad_board);
  CHECK(run(d.views, 8, board, 0) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::bad_image_size);
  CHECK(run(nullptr, 0, board) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_steps);
  // Too few views of the right camera (5 < 6), then too few common poses.
  static stereo_pose_view v[max_poses];
  for (std::size_t p = 0; p < 8; ++p) v[p] = d.views[p];
  for (std::size_t p = 0; p < 3; ++p) { v[p].right = nullptr; v[p].right_count = 0; }
  CHECK(run(v, 8, board) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_steps);
  CHECK(rep.bad_camera == stereo_camera::right);
  CHECK(rep.camera[1].views == 5);
  for (std::size_t p = 0; p < 8; ++p) v[p] = d.views[p];
  for (std::size_t p = 0; p < 6; ++p) (p % 2 ? v[p].left : v[p].right) = nullptr;
  for (std::size_t p = 0; p < 6; ++p) (p % 2 ? v[p].left_count : v[p].right_count) = 0;
  // 8 poses: the left sees 0 2 4 6 7 + 5 more? No: left sees 0, 2, 4, 6, 7; right 1, 3, 5, 6, 7.
  stereo_calib_options few;
  few.min_poses_per_camera = 5;
  few.min_common_poses = 3;
  CHECK(stereo_calibrate<max_poses>(board, v, 8, 640, 480, 640, 480, rig, rep, few) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_steps);
  CHECK(rep.common_poses == 2);
  // Too few dots, a dot off the board, dots on one line: the pose and camera are named.
  for (std::size_t p = 0; p < 8; ++p) v[p] = d.views[p];
  v[4].left_count = 5;
  CHECK(run(v, 8, board) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::too_few_dots);
  CHECK(rep.bad_pose == 4);
  CHECK(rep.bad_camera == stereo_camera::left);
  static board_dot bad[max_dots];
  for (std::size_t i = 0; i < d.views[2].right_count; ++i) bad[i] = d.views[2].right[i];
  bad[3].col = static_cast<std::int16_t>(board.cols);
  v[4] = d.views[4];
  v[2].right = bad;
  CHECK(run(v, 8, board) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::dot_out_of_board);
  CHECK(rep.bad_pose == 2);
  CHECK(rep.bad_camera == stereo_camera::right);
  std::size_t nline = 0;
  for (std::size_t i = 0; i < d.views[2].right_count; ++i)
    if (d.views[2].right[i].row == 1) bad[nline++] = d.views[2].right[i];
  v[2].right_count = nline;
  stereo_calib_options four;
  four.min_dots_per_view = 4;
  CHECK(stereo_calibrate<max_poses>(board, v, 8, 640, 480, 640, 480, rig, rep, four) == status::invalid_argument);
  CHECK(rep.issue == calib_issue::collinear_dots);
  // More poses than the capacity.
  static stereo_calib_report<4> small;
  CHECK(stereo_calibrate<4>(board, d.views, 8, 640, 480, 640, 480, rig, small) == status::too_large);
  CHECK(small.issue == calib_issue::too_many_steps);
  // The marker survived every failure.
  CHECK(rig.right_from_left.t_mm == Eigen::Vector3d(1.0, 2.0, 3.0));
}

TEST_CASE("stereo calibration: rendered board pairs, detected, calibrate the rig") {
  // One random rig end to end: the simulator's images (8 pairs), board_detect's dots.
  const sim::stereo_board_scene scene = sim::random_stereo_board_scene(91);
  constexpr std::size_t n = 8;
  pose poses[n];
  REQUIRE(sim::make_stereo_board_poses(scene, n, 92, poses) == status::ok);
  static std::uint8_t pixels[640 * 480];
  static sim::dot_truth truth[max_dots];
  static board_dot dots[2][n][max_dots];
  static board_detector<8192, 2048, 512> det;
  stereo_pose_view views[n];
  const std::size_t nd = static_cast<std::size_t>(scene.board.rows * scene.board.cols);
  for (int side = 0; side < 2; ++side) {
    const sim::calib_scene cs = sim::camera_scene(scene, side);
    for (std::size_t p = 0; p < n; ++p) {
      const mutable_image_view<std::uint8_t> img{pixels, 640, 480, 640, 8};
      REQUIRE(sim::render_board_image(cs, sim::board_to_camera(scene, poses[p], side), 100 * p + side, img, truth, max_dots) == status::ok);
      const board_detection r = det.detect(img.view(), scene.board, board_detect_config{}, dots[side][p], max_dots);
      INFO("side " << side << " pose " << p << " " << to_string(r.error));
      REQUIRE(r.ok());
      REQUIRE(static_cast<std::size_t>(r.found) == nd);
      if (side == 0) { views[p].left = dots[0][p]; views[p].left_count = nd; }
      else { views[p].right = dots[1][p]; views[p].right_count = nd; }
    }
  }
  stereo::stereo_rig rig;
  static stereo_calib_report<max_poses> rep;
  REQUIRE(stereo_calibrate<max_poses>(scene.board, views, n, 640, 480, 640, 480, rig, rep) == status::ok);
  const double B = scene.rig.right_from_left.t_mm.norm();
  const double dB = std::fabs(rig.right_from_left.t_mm.norm() - B);
  const double dR = calib::detail::rotation_angle(rig.right_from_left.R * scene.rig.right_from_left.R.transpose());
  MESSAGE("rendered rig: baseline " << B << " mm, error " << dB << " mm (sigma " << rep.baseline_sigma_mm << "), rotation error "
          << dR * 1e3 << " mrad (sigma " << rep.rotation_sigma_rad * 1e3 << "), rms " << rep.camera[0].reprojection_rms_px
          << " / " << rep.camera[1].reprojection_rms_px << " px");
  CHECK(rep.camera[0].reprojection_rms_px < 0.1);
  CHECK(rep.camera[1].reprojection_rms_px < 0.1);
  CHECK(dB < 0.005 * B);
  CHECK(dB < 5.0 * rep.baseline_sigma_mm + 0.001 * B);
  CHECK(dR < 5e-3);
  CHECK(dR < 4.0 * rep.rotation_sigma_rad);
  CHECK(std::fabs(rig.left.camera.fx_px / scene.rig.left.camera.fx_px - 1.0) < 0.01);
}

}  // namespace stereo_calibrate_test
