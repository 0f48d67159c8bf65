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

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/calib/board_detect.hpp"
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

}  // namespace ridgeline_test_board_detect_test
