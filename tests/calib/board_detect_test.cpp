// Tests of dot-board detection on simulated calibration images (sim/calib_scene.hpp).
//
// Accuracy expectation: the detector's grey-level centroid measures the area centroid of the
// projected dot, so it is compared with dot_truth::area_u/v_px. Noise sigma_n = 2 DN on a
// contrast of ~150 DN gives a weight noise of ~0.013 per pixel over a ~30 x 30 px window;
// sigma_u ~ 0.013 * sqrt(sum (x - u)^2) / sum w ~ 0.013 * 260 / 230 ~ 0.015 px per axis, so
// 0.02 px RMS (2-D) is expected and < 0.03 px is required; noise-free it is < 0.01 px (the
// rendering's straight-edge blur and supersampling). Against the projected centres (what a
// solver matches) the perspective bias of up to 0.07 px adds in, so < 0.1 px RMS is required.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/sim/calib_poses.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/calib_scene.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_board_detect_test {

namespace {

using ridgeline::mutable_image_view;
using ridgeline::status;
namespace sim = ridgeline::sim;
namespace calib = ridgeline::calib;

template <typename Pixel = std::uint8_t>
struct owned_image {
  std::int32_t w, h;
  std::vector<Pixel> px;
  int depth;
  owned_image(std::int32_t width, std::int32_t height, int bit_depth = 8)
      : w(width), h(height), px(static_cast<std::size_t>(width) * static_cast<std::size_t>(height)), depth(bit_depth) {}
  mutable_image_view<Pixel> view() { return mutable_image_view<Pixel>{px.data(), w, h, w, depth}; }
};

calib::board_detector<>& detector() {
  static calib::board_detector<> d;  // ~250 KB: not on the stack
  return d;
}

struct accuracy {
  double rms_area = 0.0;       // vs the outline's area centroid, px
  double rms_projected = 0.0;  // vs the projected centre, px
  int wrong_index = 0;
  int matched = 0;
};

// Matches every detected dot with the truth of its claimed (row, col) and checks that the
// detected position is nearer to that truth than to any other dot's.
accuracy compare(const calib::board_dot* dots, int found, const std::vector<sim::dot_truth>& t, int cols) {
  accuracy a;
  double s_area = 0.0;
  double s_proj = 0.0;
  for (int k = 0; k < found; ++k) {
    const calib::board_dot& d = dots[k];
    const sim::dot_truth& want = t[static_cast<std::size_t>(d.row * cols + d.col)];
    int nearest = -1;
    double best = 1e300;
    for (std::size_t q = 0; q < t.size(); ++q) {
      const double e = std::hypot(d.u_px - t[q].u_px, d.v_px - t[q].v_px);
      if (e < best) { best = e; nearest = static_cast<int>(q); }
    }
    if (nearest != d.row * cols + d.col || !want.rendered) ++a.wrong_index;
    s_area += std::pow(d.u_px - want.area_u_px, 2) + std::pow(d.v_px - want.area_v_px, 2);
    s_proj += std::pow(d.u_px - want.u_px, 2) + std::pow(d.v_px - want.v_px, 2);
    ++a.matched;
  }
  if (a.matched > 0) {
    a.rms_area = std::sqrt(s_area / a.matched);
    a.rms_projected = std::sqrt(s_proj / a.matched);
  }
  return a;
}

// How the detected indices relate to the truth. Without a marker a detector can only label the
// board up to its symmetries that keep handedness: the identity and the 180-degree turn, and
// for a square board the 90-degree turns too. turn: the one symmetry every dot agrees with
// (0, 1, 2, 3 quarter turns counter-clockwise on the board), or -1 when none does (a mirrored,
// shifted or inconsistent labelling).
struct labelling {
  int turn = -1;
  int matched = 0;
  double rms_area = 0.0;   // vs the outline's area centroid of the true dot, px
  double worst_area = 0.0;
};

// The true (row, col) of detected (row, col) under `turn` quarter turns of an R x C board.
void turned_index(int turn, int rows, int cols, int row, int col, int& tr, int& tc) {
  switch (turn) {
    case 0: tr = row; tc = col; break;
    case 1: tr = col; tc = cols - 1 - row; break;  // square boards only
    case 2: tr = rows - 1 - row; tc = cols - 1 - col; break;
    default: tr = rows - 1 - col; tc = row; break;  // 3; square boards only
  }
}

// Each detected dot's true dot is the nearest projected centre; the turns every dot agrees
// with are kept.
labelling check_labelling(const calib::board_dot* dots, int found, const std::vector<sim::dot_truth>& t, int rows,
                          int cols) {
  labelling l;
  unsigned turns = rows == cols ? 0xFu : 0x5u;
  double s = 0.0;
  for (int k = 0; k < found; ++k) {
    const calib::board_dot& d = dots[k];
    int nearest = -1;
    double best = 1e300;
    for (std::size_t q = 0; q < t.size(); ++q) {
      const double e = std::hypot(d.u_px - t[q].u_px, d.v_px - t[q].v_px);
      if (e < best) { best = e; nearest = static_cast<int>(q); }
    }
    unsigned agree = 0;
    for (int turn = 0; turn < 4; ++turn) {
      int tr = 0, tc = 0;
      turned_index(turn, rows, cols, d.row, d.col, tr, tc);
      if (tr * cols + tc == nearest) agree |= 1u << turn;
    }
    turns &= agree;
    const sim::dot_truth& want = t[static_cast<std::size_t>(nearest)];
    const double e2 = std::pow(d.u_px - want.area_u_px, 2) + std::pow(d.v_px - want.area_v_px, 2);
    s += e2;
    l.worst_area = std::fmax(l.worst_area, std::sqrt(e2));
    ++l.matched;
  }
  if (l.matched > 0) l.rms_area = std::sqrt(s / l.matched);
  for (int turn = 0; turn < 4 && l.turn < 0; ++turn)
    if (turns & (1u << turn)) l.turn = turn;
  return l;
}

// A board pose in front of the camera of scene s: facing it (board X along +u, Y up the
// image), tilted by tilt_deg about the in-board axis at axis_deg from X, turned in the image
// plane by spin_deg (counter-clockwise on screen), the board's centre at dist_mm along the
// ray (ox, oy, 1).
calib::pose facing_pose(const sim::calib_scene& s, double tilt_deg, double axis_deg, double spin_deg, double dist_mm,
                        double ox = 0.0, double oy = 0.0) {
  const double deg = 3.14159265358979323846 / 180.0;
  Eigen::Matrix3d facing = Eigen::Matrix3d::Identity();  // board X -> x, Y -> -y, Z -> -z
  facing(1, 1) = -1.0;
  facing(2, 2) = -1.0;
  const Eigen::Vector3d centre(0.5 * (s.board.cols - 1) * s.board.pitch_mm, 0.5 * (s.board.rows - 1) * s.board.pitch_mm,
                               0.0);
  const Eigen::Vector3d axis(std::cos(axis_deg * deg), std::sin(axis_deg * deg), 0.0);
  calib::pose p;
  // Turning about the camera's -z axis turns counter-clockwise on screen (v points down).
  p.R = sim::axis_angle(-Eigen::Vector3d::UnitZ(), spin_deg * deg) * sim::axis_angle(axis, tilt_deg * deg) * facing;
  p.t_mm = dist_mm * Eigen::Vector3d(ox, oy, 1.0).normalized() - p.R * centre;
  return p;
}

bool all_inside(const std::vector<sim::dot_truth>& t) {
  for (const sim::dot_truth& d : t)
    if (!d.inside) return false;
  return true;
}

}  // namespace

TEST_CASE("board_detect: every lifting step of the default scene, exact indices, sub-0.03 px") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  double worst_area = 0.0;
  double worst_proj = 0.0;
  for (std::int32_t step = 0; step < s.lift_steps; ++step) {
    REQUIRE(sim::render_lift_board(s, step, 1000 + step, img.view(), t.data(), t.size()) == status::ok);
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.error == calib::board_error::none);
    CHECK(r.found == 63);
    CHECK(r.missing == 0);
    CHECK(r.unassigned == 0);
    for (int k = 0; k < 63; ++k) {  // sorted by row, then col
      CHECK(dots[k].row == k / 9);
      CHECK(dots[k].col == k % 9);
    }
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    worst_area = std::fmax(worst_area, a.rms_area);
    worst_proj = std::fmax(worst_proj, a.rms_projected);
  }
  MESSAGE("lift sequence, noise 2 DN: worst per-image RMS vs area centroid " << worst_area
                                                                           << " px, vs projected centre " << worst_proj << " px");
  CHECK(worst_area < 0.03);
  CHECK(worst_proj < 0.1);
}

TEST_CASE("board_detect: noise-free accuracy is limited by the rendering only") {
  sim::calib_scene s = sim::default_calib_scene();
  s.board_look.noise_sigma_dn = 0.0;
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  REQUIRE(sim::render_lift_board(s, 3, 1, img.view(), t.data(), t.size()) == status::ok);
  const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  REQUIRE(r.ok());
  const accuracy a = compare(dots, r.found, t, 9);
  MESSAGE("noise-free RMS vs area centroid " << a.rms_area << " px");
  CHECK(a.rms_area < 0.01);
}

TEST_CASE("board_detect: every free pose of the two-step data set, exact indices") {
  const sim::calib_scene s = sim::default_calib_scene();
  sim::free_pose_sequence poses;
  REQUIRE(sim::make_free_poses(s, 16, 3, poses) == status::ok);
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  double worst_area = 0.0;
  for (std::int32_t k = 0; k < poses.count; ++k) {
    REQUIRE(sim::render_board_image(s, poses.board_to_camera[k], 77 + k, img.view(), t.data(), t.size()) == status::ok);
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    CAPTURE(k);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    worst_area = std::fmax(worst_area, a.rms_area);
  }
  MESSAGE("free poses: worst per-image RMS vs area centroid " << worst_area << " px");
  CHECK(worst_area < 0.03);
}

TEST_CASE("board_detect: missing dots (interior and corner) leave the order intact") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  sim::dot_mask mask;
  mask.hide(3 * 9 + 4);  // the centre: the seed must move
  mask.hide(0);          // a corner
  mask.hide(6 * 9 + 7);  // the top row
  REQUIRE(sim::render_lift_board(s, 4, 9, img.view(), t.data(), t.size(), &mask) == status::ok);
  const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  REQUIRE(r.ok());
  CHECK(r.found == 60);
  CHECK(r.missing == 3);
  const accuracy a = compare(dots, r.found, t, 9);
  CHECK(a.wrong_index == 0);
}

TEST_CASE("board_detect: a dot partly outside the image is rejected, the rest ordered") {
  const sim::calib_scene s = sim::default_calib_scene();
  // Turn the board by 34 degrees about its centre so that one corner dot leads, then slide it
  // up into the middle of the image and left until that dot's centre is on the image border.
  const double turn = 34.0 * 3.14159265358979 / 180.0;
  const Eigen::Vector3d centre(28.0, 21.0, 0.0);
  calib::pose inplane;
  inplane.R = sim::axis_angle(Eigen::Vector3d::UnitZ(), turn);
  std::vector<sim::dot_truth> t(63);
  calib::pose p;
  double shift = 0.0;
  for (int it = 0; it < 6; ++it) {
    inplane.t_mm = centre - inplane.R * centre + Eigen::Vector3d(shift, 6.0, 0.0);
    p = sim::compose(inplane, sim::lift_board_to_camera(s, 0));
    REQUIRE(sim::board_ground_truth(s, p, t.data(), t.size()) == status::ok);
    double umin = 1e9;
    for (const sim::dot_truth& d : t) umin = std::fmin(umin, d.u_px);
    shift -= umin / 7.0;  // ~7 px per mm
  }
  int outside = 0;
  for (const sim::dot_truth& d : t) outside += d.inside ? 0 : 1;
  REQUIRE(outside == 1);
  owned_image<> img(s.width_px, s.height_px);
  calib::board_dot dots[63];
  REQUIRE(sim::render_board_image(s, p, 5, img.view(), t.data(), t.size()) == status::ok);
  const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  REQUIRE(r.ok());
  CHECK(r.rejected_border >= 1);
  CHECK(r.found == 62);
  const accuracy a = compare(dots, r.found, t, 9);
  CHECK(a.wrong_index == 0);
  for (int k = 0; k < r.found; ++k) CHECK(t[static_cast<std::size_t>(dots[k].row * 9 + dots[k].col)].inside);
}

TEST_CASE("board_detect: boards that cannot be ordered fail with the reason") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  auto run = [&](const sim::dot_mask& mask) {
    REQUIRE(sim::render_lift_board(s, 0, 3, img.view(), t.data(), t.size(), &mask) == status::ok);
    return detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  };
  SUBCASE("one row only: collinear") {
    sim::dot_mask m;
    for (int i = 0; i < 63; ++i)
      if (i / 9 != 3) m.hide(i);
    const calib::board_detection r = run(m);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::collinear_dots);
    CHECK(r.candidates == 9);
  }
  SUBCASE("four dots: too few") {
    sim::dot_mask m;
    for (int i = 4; i < 63; ++i) m.hide(i);
    const calib::board_detection r = run(m);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::too_few_dots);
  }
  SUBCASE("a whole column missing: the origin is unknown") {
    sim::dot_mask m;
    for (int r = 0; r < 7; ++r) m.hide(r * 9 + 8);
    const calib::board_detection r = run(m);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::grid_incomplete);
    CHECK(r.grid_cols == 8);  // the extent found, for a tool's message
    CHECK(r.grid_rows == 7);
  }
  SUBCASE("only the outer ring of dots: no dot has a cross of neighbours") {
    sim::dot_mask m;
    for (int i = 0; i < 63; ++i)
      if (i / 9 != 0 && i / 9 != 6 && i % 9 != 0 && i % 9 != 8) m.hide(i);
    const calib::board_detection r = run(m);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::no_seed_cell);
    CHECK(r.candidates == 28);
  }
  SUBCASE("every other dot: a 45-degree lattice wider than the board") {
    sim::dot_mask m;
    for (int i = 0; i < 63; ++i)
      if (((i / 9) + (i % 9)) % 2 == 1) m.hide(i);
    const calib::board_detection r = run(m);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::grid_too_large);
  }
  SUBCASE("a board description smaller than the grid seen") {
    sim::dot_mask none;
    REQUIRE(sim::render_lift_board(s, 0, 3, img.view(), t.data(), t.size(), &none) == status::ok);
    calib::dot_grid_board smaller = s.board;
    smaller.cols = 7;
    const calib::board_detection r = detector().detect(img.view().view(), smaller, calib::board_detect_config{}, dots, 63);
    CHECK(r.error == calib::board_error::grid_too_large);
    CHECK(r.grid_cols == 9);
    CHECK(r.grid_rows == 7);
  }
  SUBCASE("bad arguments") {
    sim::dot_mask none;
    REQUIRE(sim::render_lift_board(s, 0, 3, img.view(), t.data(), t.size(), &none) == status::ok);
    CHECK(detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 62).error ==
          calib::board_error::invalid_argument);
    calib::board_detect_config bad;
    bad.tile_px = 48;  // not a power of two
    CHECK(detector().detect(img.view().view(), s.board, bad, dots, 63).status == status::invalid_argument);
  }
}

TEST_CASE("board_detect: a full run or label table is reported") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  REQUIRE(sim::render_lift_board(s, 0, 3, img.view(), t.data(), t.size()) == status::ok);
  static calib::board_detector<256, 2048, 64> few_runs;
  calib::board_detection r = few_runs.detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  CHECK(r.status == status::buffer_full);
  CHECK(r.error == calib::board_error::run_overflow);
  static calib::board_detector<8192, 32, 64> few_labels;
  r = few_labels.detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
  CHECK(r.status == status::buffer_full);
  CHECK(r.error == calib::board_error::label_overflow);
  static calib::board_detector<8192, 2048, 32> few_dots;
  calib::dot_grid_board small = s.board;  // fits MaxDots = 32, but 63 dots are seen
  small.rows = 3;
  small.cols = 3;
  r = few_dots.detect(img.view().view(), small, calib::board_detect_config{}, dots, 63);
  CHECK(r.status == status::buffer_full);
  CHECK(r.error == calib::board_error::candidate_overflow);
}

TEST_CASE("board_detect: strong uneven light (gain 0.32 .. 1.19) with the local threshold") {
  sim::calib_scene s = sim::default_calib_scene();
  s.board_look.light = sim::light_field{0.3, 0.3, 0.25};
  double gmin = 1e9, gmax = 0.0;
  for (int y = 0; y < s.height_px; y += 8)
    for (int x = 0; x < s.width_px; x += 8) {
      const double g = sim::light_gain(s.board_look.light, s.width_px, s.height_px, x, y);
      gmin = std::fmin(gmin, g);
      gmax = std::fmax(gmax, g);
    }
  MESSAGE("gain range " << gmin << " .. " << gmax);
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  for (std::int32_t step : {0, 7}) {
    REQUIRE(sim::render_lift_board(s, step, 21 + step, img.view(), t.data(), t.size()) == status::ok);
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    MESSAGE("uneven light, step " << step << ": RMS vs area centroid " << a.rms_area << " px, rejected blobs "
                                  << r.rejected);
    CHECK(a.rms_area < 0.03);
    // A single global threshold does worse here: count what it still gets right.
    calib::board_detect_config otsu;
    otsu.threshold = calib::threshold_mode::otsu;
    const calib::board_detection ro = detector().detect(img.view().view(), s.board, otsu, dots, 63);
    MESSAGE("  global Otsu: " << std::string(calib::to_string(ro.error)) << ", blobs " << ro.blobs << ", found "
                              << ro.found);
  }
}

TEST_CASE("board_detect: bright dots, 12-bit pixels and 1280 x 1024") {
  SUBCASE("bright dots on a dark board") {
    sim::calib_scene s = sim::default_calib_scene();
    s.board_look.paper_dn = 30.0;
    s.board_look.dot_dn = 200.0;
    owned_image<> img(s.width_px, s.height_px);
    std::vector<sim::dot_truth> t(63);
    calib::board_dot dots[63];
    REQUIRE(sim::render_lift_board(s, 5, 2, img.view(), t.data(), t.size()) == status::ok);
    calib::board_detect_config cfg;
    cfg.polarity = calib::dot_polarity::bright_on_dark;
    const calib::board_detection r = detector().detect(img.view().view(), s.board, cfg, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    CHECK(a.rms_area < 0.04);  // the noise is divided by the dark board level
  }
  SUBCASE("12-bit pixels in std::uint16_t") {
    const sim::calib_scene s = sim::default_calib_scene();
    owned_image<std::uint16_t> img(s.width_px, s.height_px, 12);
    std::vector<sim::dot_truth> t(63);
    calib::board_dot dots[63];
    REQUIRE(sim::render_lift_board(s, 1, 2, img.view(), t.data(), t.size()) == status::ok);
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    CHECK(a.rms_area < 0.03);
  }
  SUBCASE("1280 x 1024") {
    const sim::calib_scene s = sim::default_calib_scene(1280, 1024);
    owned_image<> img(s.width_px, s.height_px);
    std::vector<sim::dot_truth> t(63);
    calib::board_dot dots[63];
    REQUIRE(sim::render_lift_board(s, 6, 2, img.view(), t.data(), t.size()) == status::ok);
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    const accuracy a = compare(dots, r.found, t, 9);
    CHECK(a.wrong_index == 0);
    CHECK(a.rms_area < 0.03);
  }
}

TEST_CASE("board_detect: a board turned by 90 degrees is grid_turned, and with any_turn labelled right-handed") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  calib::board_detect_config any;
  any.any_turn = true;
  for (double spin : {90.0, -90.0}) {
    CAPTURE(spin);
    REQUIRE(sim::render_board_image(s, facing_pose(s, 15.0, 30.0, spin, 165.0), 31, img.view(), t.data(), t.size()) ==
            status::ok);
    REQUIRE(all_inside(t));
    calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    CHECK(r.status == status::not_found);
    CHECK(r.error == calib::board_error::grid_turned);
    CHECK(r.grid_cols == 7);  // the board's rows run along +u
    CHECK(r.grid_rows == 9);
    r = detector().detect(img.view().view(), s.board, any, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.turned);
    CHECK(r.grid_cols == 7);
    CHECK(r.grid_rows == 9);
    REQUIRE(r.found == 63);
    for (int k = 0; k < 63; ++k) {  // still sorted by the board's row, then col
      CHECK(dots[k].row == k / 9);
      CHECK(dots[k].col == k % 9);
    }
    const labelling l = check_labelling(dots, r.found, t, 7, 9);
    // X up the image: the board's own indices; X down: turned by 180 degrees.
    CHECK(l.turn == (spin > 0.0 ? 0 : 2));
    CHECK(l.rms_area < 0.03);
  }
}

TEST_CASE("board_detect: a description with rows and columns swapped is told by the extent found") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  REQUIRE(sim::render_lift_board(s, 2, 7, img.view(), t.data(), t.size()) == status::ok);
  calib::dot_grid_board swapped = s.board;  // 9 rows x 7 cols for a 7 x 9 board
  swapped.rows = s.board.cols;
  swapped.cols = s.board.rows;
  calib::board_detection r = detector().detect(img.view().view(), swapped, calib::board_detect_config{}, dots, 63);
  CHECK(r.status == status::not_found);
  CHECK(r.error == calib::board_error::grid_turned);
  CHECK(r.found == 0);
  // The hint a tool can give: grid_cols x grid_rows is the description turned round.
  CHECK(r.grid_cols == swapped.rows);
  CHECK(r.grid_rows == swapped.cols);
  // With any_turn the same image is a 9 x 7 board turned by 90 degrees: consistent, but not
  // the board's own frame, which is why the default does not accept it.
  calib::board_detect_config any;
  any.any_turn = true;
  r = detector().detect(img.view().view(), swapped, any, dots, 63);
  REQUIRE(r.ok());
  CHECK(r.turned);
  REQUIRE(r.found == 63);
  int wrong = 0;
  for (int k = 0; k < 63; ++k) {
    int nearest = 0;
    for (int q = 1; q < 63; ++q)
      if (std::hypot(dots[k].u_px - t[q].u_px, dots[k].v_px - t[q].v_px) <
          std::hypot(dots[k].u_px - t[nearest].u_px, dots[k].v_px - t[nearest].v_px))
        nearest = q;
    // col' along the board's rows (up the image), row' against its columns.
    wrong += dots[k].col == nearest / 9 && dots[k].row == 8 - nearest % 9 ? 0 : 1;
  }
  CHECK(wrong == 0);
}

TEST_CASE("board_detect: tilted by 55 degrees about its diagonal, a sheared seed basis is straightened") {
  // Foreshortened to 0.57 across the diagonal, the short diagonal step a - b is shorter than
  // b: the seed's steps become (a, a - b), a basis of the dot lattice in which the board is a
  // parallelogram 9 x 15 cells wide (the detector before this fix: grid_too_large). The
  // extent then picks the shear that gives exactly the board.
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  calib::board_dot dots[63];
  for (double axis : {45.0, 135.0}) {
    CAPTURE(axis);
    REQUIRE(sim::render_board_image(s, facing_pose(s, 55.0, axis, 0.0, 165.0), 13, img.view(), t.data(), t.size()) ==
            status::ok);
    REQUIRE(all_inside(t));
    const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 63);
    REQUIRE(r.ok());
    CHECK(r.found == 63);
    CHECK(r.grid_cols == 9);
    CHECK(r.grid_rows == 7);
    const labelling l = check_labelling(dots, r.found, t, 7, 9);
    CHECK(l.turn == 0);
    CHECK(l.rms_area < 0.03);
    // The path under test: the seed's own indices span more than the board. If a better seed
    // choice ever finds the board's axes here, tilt this test further.
    std::int32_t imin = 99, imax = -99, jmin = 99, jmax = -99;
    for (std::size_t k = 0; k < detector().candidate_count(); ++k) {
      const calib::dot_candidate& c = detector().candidate(k);
      imin = std::min(imin, c.i);
      imax = std::max(imax, c.i);
      jmin = std::min(jmin, c.j);
      jmax = std::max(jmax, c.j);
    }
    CHECK((imax - imin + 1) * (jmax - jmin + 1) > 63);
  }
}

TEST_CASE("board_detect: strong barrel distortion (k1 = -0.45, 56-degree field of view), every dot placed") {
  // The one homography of the grid leaves up to a third of a spacing at the corners; the
  // residual of the placed neighbours corrects each prediction (without it: 2 corner dots lost).
  sim::calib_scene s = sim::default_calib_scene();
  s.camera.fx_px = s.camera.fy_px = 600.0;
  s.camera.k1 = -0.45;
  s.board.rows = 9;
  s.board.cols = 13;
  s.board.pitch_mm = 5.0;
  s.board.dot_diameter_mm = 2.5;
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(117);
  calib::board_dot dots[117];
  REQUIRE(sim::render_board_image(s, facing_pose(s, 20.0, 30.0, -5.0, 90.75), 17, img.view(), t.data(), t.size()) ==
          status::ok);
  REQUIRE(all_inside(t));
  const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 117);
  REQUIRE(r.ok());
  CHECK(r.found == 117);
  const labelling l = check_labelling(dots, r.found, t, 9, 13);
  CHECK(l.turn == 0);
  CHECK(l.rms_area < 0.03);
}

TEST_CASE("board_detect: a 3 x 44 board tilted by 45 degrees about its long axis is a grid, not a line") {
  // Its centres' principal std deviations are 0.57 and 12.7 pitches apart (ratio 0.045): the
  // collinearity test is asked only once no seed is found.
  sim::calib_scene s = sim::default_calib_scene();
  s.board.rows = 3;
  s.board.cols = 44;
  s.board.pitch_mm = 2.0;
  s.board.dot_diameter_mm = 1.0;
  owned_image<> img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(132);
  calib::board_dot dots[132];
  REQUIRE(sim::render_board_image(s, facing_pose(s, 45.0, 0.0, 0.0, 173.25), 19, img.view(), t.data(), t.size()) ==
          status::ok);
  REQUIRE(all_inside(t));
  const calib::board_detection r = detector().detect(img.view().view(), s.board, calib::board_detect_config{}, dots, 132);
  REQUIRE(r.ok());
  CHECK(r.found == 132);
  const labelling l = check_labelling(dots, r.found, t, 3, 44);
  CHECK(l.turn == 0);
  CHECK(l.rms_area < 0.05);  // 7 px dots foreshortened to 5 px: more noise than the default's 23 px
}

namespace {
// Room for 25 x 25 dots in a 2048 x 1536 image (~1.5 MB: static).
calib::board_detector<65536, 8192, 1024>& big_detector() {
  static calib::board_detector<65536, 8192, 1024> d;
  return d;
}
}  // namespace

TEST_CASE("board_detect: sweep over sensors, boards and free poses (any_turn): found, right-handed, accurate") {
  // Seeded, so repeatable. Per case: an image size (mostly 640 x 480: rendering is most of the
  // run time, ~70 ms per 640 x 480 image at -O2); a camera of focal length 1.0..2.2 image
  // widths with k1 in -0.3..0.1; a board of 5..25 x 5..25 dots, dot diameter 0.4..0.5 of the
  // pitch (some square; one 25 x 25 at 2048 x 1536; and the users' case, 16 rows x 21 cols,
  // dots 0.4 of the pitch, at 1024 x 768, tilted by 45 degrees about a diagonal and turned by
  // up to 15 degrees); a pose facing the camera, tilted by 0..45 degrees about a random
  // in-board axis and turned in the image plane by any angle (some near 45 degrees, where the
  // two grid directions swap); uneven light (vignetting up to 0.35, gradients up to +-0.3),
  // noise 1..2 DN, blur 0.5..1 px. Each board is placed fully visible and shrunk until its
  // dots are imaged at >= 9 px across and >= 6 px apart: the blob filters and the centroid
  // window need less (~5 px), but the noise error grows as the dots shrink (the window's second
  // moment over the dot's weight: at 2 DN about 0.02 px for the default scene's 23 px dots,
  // 0.03 px at 8 px), and the bound here is the default scene's 0.03 px.
  struct image_size {
    std::int32_t w, h, cases;
  };
  const image_size sizes[] = {{2048, 1536, 1}, {1280, 1024, 2}, {1024, 768, 4}, {800, 600, 7}, {640, 480, 26}};
  sim::rng r(20240611);
  calib::board_detect_config cfg;
  cfg.any_turn = true;
  std::vector<std::uint8_t> px;
  std::vector<sim::dot_truth> t;
  std::vector<calib::board_dot> dots;
  int cases = 0, detected = 0, consistent = 0, read_turned = 0, squares = 0;
  int turns[4] = {};
  double worst_rms = 0.0, worst_dot = 0.0, render_ms = 0.0, max_tilt = 0.0;
  int worst_case = -1, largest = 0;
  for (const image_size& sz : sizes)
    for (std::int32_t n = 0; n < sz.cases; ++n, ++cases) {
      sim::calib_scene s = sim::default_calib_scene(sz.w, sz.h);
      s.camera.fx_px = s.camera.fy_px = r.uniform(1.0, 2.2) * sz.w;
      s.camera.k1 = r.uniform(-0.3, 0.1);
      std::int32_t rows = r.uniform_int(5, 25);
      std::int32_t cols = r.uniform_int(5, 25);
      if (cases % 6 == 5) cols = rows;
      double ratio = r.uniform(0.4, 0.5);
      double tilt = r.uniform(0.0, 45.0);
      double axis = r.uniform(0.0, 360.0);
      double spin = cases % 7 == 3 ? 45.0 + 90.0 * r.uniform_int(0, 3) + r.uniform(-3.0, 3.0) : r.uniform(-180.0, 180.0);
      if (sz.w == 2048) rows = cols = 25;
      const bool users_case = sz.w == 1024 && n == 0;
      if (users_case) {  // a free pose of their 21 x 16 board
        rows = 16;
        cols = 21;
        ratio = 0.4;
        tilt = 45.0;
        axis = 45.0 + 90.0 * r.uniform_int(0, 3);
        spin = r.uniform(-15.0, 15.0);
      }
      s.board_look.blur_sigma_px = r.uniform(0.5, 1.0);
      s.board_look.noise_sigma_dn = r.uniform(1.0, 2.0);
      s.board_look.light = sim::light_field{r.uniform(0.0, 0.35), r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3)};
      const double frac = r.uniform(0.6, 0.85);
      s.board.pitch_mm = 5.0;
      s.board.dot_diameter_mm = 5.0 * ratio;
      calib::pose p;
      bool placed = false;
      while (!placed) {
        s.board.rows = rows;
        s.board.cols = cols;
        REQUIRE(sim::validate(s) == status::ok);
        // At this distance the board's diagonal spans frac of the image's shorter side (the
        // users' case, turned by 15 degrees at most: its width 0.9 of the image's).
        double dist = users_case ? s.camera.fx_px * s.board.pitch_mm * cols / (0.9 * sz.w)
                                 : s.camera.fx_px * s.board.pitch_mm * std::hypot(cols, rows) / (frac * sz.h);
        for (int attempt = 0; attempt < 60 && !placed; ++attempt) {
          if (attempt % 20 == 19) dist *= 1.1;
          p = facing_pose(s, tilt, axis, spin, dist, r.uniform(-0.08, 0.08), r.uniform(-0.06, 0.06));
          placed = sim::all_dots_inside(s, p, 4.0 + 3.0 * s.board_look.blur_sigma_px);
        }
        if (placed) {
          t.assign(static_cast<std::size_t>(rows * cols), sim::dot_truth{});
          REQUIRE(sim::board_ground_truth(s, p, t.data(), t.size()) == status::ok);
          double step = 1e300;  // the smallest image distance between neighbouring dots
          for (int q = 0; q < rows * cols; ++q) {
            if (q % cols + 1 < cols) step = std::fmin(step, std::hypot(t[q + 1].u_px - t[q].u_px, t[q + 1].v_px - t[q].v_px));
            if (q + cols < rows * cols)
              step = std::fmin(step, std::hypot(t[q + cols].u_px - t[q].u_px, t[q + cols].v_px - t[q].v_px));
          }
          placed = step * ratio >= 9.0 && step * (1.0 - ratio) >= 6.0;
        }
        if (!placed) {
          REQUIRE_MESSAGE((rows > 5 || cols > 5), "case " << cases << ": even a 5 x 5 board does not fit");
          // Keep the aspect ratio: 0.9 of each side, at least one dot less, at least 5.
          rows = std::max(5, std::min(rows - 1, static_cast<std::int32_t>(0.9 * rows + 0.5)));
          cols = std::max(5, std::min(cols - 1, static_cast<std::int32_t>(0.9 * cols + 0.5)));
        }
      }
      CAPTURE(cases);
      CAPTURE(sz.w);
      CAPTURE(rows);
      CAPTURE(cols);
      CAPTURE(tilt);
      CAPTURE(axis);
      CAPTURE(spin);
      px.assign(static_cast<std::size_t>(sz.w) * static_cast<std::size_t>(sz.h), 0);
      const mutable_image_view<std::uint8_t> view{px.data(), sz.w, sz.h, sz.w, 8};
      const auto t0 = std::chrono::steady_clock::now();
      REQUIRE(sim::render_board_image(s, p, 500u + static_cast<std::uint64_t>(cases), view, t.data(), t.size()) ==
              status::ok);
      render_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      dots.assign(t.size(), calib::board_dot{});
      const calib::board_detection d = big_detector().detect(view.view(), s.board, cfg, dots.data(), dots.size());
      CHECK(d.ok());
      CHECK(d.found == rows * cols);
      if (!d.ok()) continue;
      ++detected;
      const labelling l = check_labelling(dots.data(), d.found, t, rows, cols);
      CHECK(l.turn >= 0);  // for a non-square board 0 or 2 only (check_labelling allows no other)
      if (l.turn >= 0) {
        ++consistent;
        ++turns[l.turn];
      }
      read_turned += d.turned ? 1 : 0;
      squares += rows == cols ? 1 : 0;
      largest = std::max(largest, rows * cols);
      max_tilt = std::fmax(max_tilt, tilt);
      CHECK(l.rms_area < 0.03);
      CHECK(l.worst_area < 0.15);
      if (l.rms_area > worst_rms) {
        worst_rms = l.rms_area;
        worst_case = cases;
      }
      worst_dot = std::fmax(worst_dot, l.worst_area);
    }
  MESSAGE("sweep: " << cases << " cases (640 x 480 .. 2048 x 1536, boards 5 x 5 .. " << largest << " dots, " << squares
                    << " square, tilt up to " << max_tilt << " deg, any in-plane angle): " << detected << " detected, "
                    << consistent << " right-handed and consistent (turns 0/90/180/270 deg: " << turns[0] << "/"
                    << turns[1] << "/" << turns[2] << "/" << turns[3] << ", " << read_turned
                    << " read with rows and columns swapped); worst per-image RMS vs area centroid " << worst_rms
                    << " px (case " << worst_case << "), worst dot " << worst_dot << " px; rendering " << render_ms
                    << " ms");
  CHECK(detected == cases);
  CHECK(consistent == cases);
}

}  // namespace ridgeline_test_board_detect_test
