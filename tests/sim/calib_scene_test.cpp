// Tests of the calibration-sequence simulator: geometry against formulas written out here,
// visibility of the default scene, laser ground truth against the stripe extractor.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "sim_test_support.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/calib_poses.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/calib_scene.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_calib_scene_test {

namespace {

using ridgeline::mutable_image_view;
using ridgeline::status;
namespace sim = ridgeline::sim;
namespace calib = ridgeline::calib;

using sim_test::owned_image;

// Independent projection: the types.hpp formulas, written again.
void project_world(const sim::calib_scene& s, double X, double Y, double Z, double& u, double& v) {
  const Eigen::Vector3d xc = s.world_to_camera.R * Eigen::Vector3d(X, Y, Z) + s.world_to_camera.t_mm;
  const double x = xc.x() / xc.z();
  const double y = xc.y() / xc.z();
  const double r2 = x * x + y * y;
  const calib::camera_intrinsics& c = s.camera;
  const double rad = 1 + c.k1 * r2 + c.k2 * r2 * r2 + c.k3 * r2 * r2 * r2;
  const double xd = x * rad + 2 * c.p1 * x * y + c.p2 * (r2 + 2 * x * x);
  const double yd = y * rad + c.p1 * (r2 + 2 * y * y) + 2 * c.p2 * x * y;
  u = c.fx_px * xd + c.cx_px;
  v = c.fy_px * yd + c.cy_px;
}

}  // namespace

TEST_CASE("calib_scene: undistortion inverts distortion over the field of view") {
  const sim::calib_scene s = sim::default_calib_scene();
  double worst = 0.0;
  for (double x = -0.4; x <= 0.4; x += 0.05)
    for (double y = -0.3; y <= 0.3; y += 0.05) {
      double xd = 0, yd = 0, xu = 0, yu = 0;
      sim::distort_normalised(s.camera, x, y, xd, yd);
      REQUIRE(sim::undistort_normalised(s.camera, xd, yd, xu, yu));
      worst = std::fmax(worst, std::fabs(xu - x) + std::fabs(yu - y));
    }
  CHECK(worst < 1e-12);
}

TEST_CASE("calib_scene: default scene geometry, dots inside at every lifting step") {
  for (int big = 0; big <= 1; ++big) {
    const sim::calib_scene s = big ? sim::default_calib_scene(1280, 1024) : sim::default_calib_scene();
    REQUIRE(sim::validate(s) == status::ok);
    // The camera is 150 mm above the platform, its axis 30 degrees from vertical.
    const Eigen::Vector3d eye = -(s.world_to_camera.R.transpose() * s.world_to_camera.t_mm);
    CHECK(eye.z() == doctest::Approx(150.0));
    const Eigen::Vector3d axis = s.world_to_camera.R.row(2).transpose();
    CHECK(std::acos(-axis.z()) * 180.0 / 3.14159265358979 == doctest::Approx(30.0));
    std::vector<sim::dot_truth> t(63);
    double worst_diff = 0.0;
    for (std::int32_t step = 0; step < s.lift_steps; ++step) {
      REQUIRE(sim::board_ground_truth(s, sim::lift_board_to_camera(s, step), t.data(), t.size()) == status::ok);
      for (const sim::dot_truth& d : t) {
        CHECK(d.inside);
        double u = 0, v = 0;
        project_world(s, d.col * s.board.pitch_mm + s.board_origin_x_mm,
                      d.row * s.board.pitch_mm + s.board_origin_y_mm, sim::lift_z_mm(s, step), u, v);
        CHECK(std::fabs(u - d.u_px) < 1e-9);
        CHECK(std::fabs(v - d.v_px) < 1e-9);
        worst_diff = std::fmax(worst_diff, std::hypot(d.area_u_px - d.u_px, d.area_v_px - d.v_px));
      }
      // Board orientation as the detector's convention expects: cols along +u, rows up (-v).
      CHECK(t[8].u_px > t[0].u_px + 100.0 * (big + 1));
      CHECK(t[54].v_px < t[0].v_px - 100.0 * (big + 1));
    }
    // Projected centre vs area centroid of the projected outline (documented in the header).
    MESSAGE("projected centre vs outline centroid, max over the lift sequence: " << worst_diff << " px ("
                                                                              << s.width_px << " wide)");
    CHECK(worst_diff > 0.005);
    CHECK(worst_diff < 0.08 * (big + 1));
  }
}

TEST_CASE("calib_scene: a board image has paper and dot levels where the truth says") {
  sim::calib_scene s = sim::default_calib_scene();
  s.board_look.noise_sigma_dn = 0.0;
  s.board_look.light = sim::light_field{0.0, 0.0, 0.0};
  owned_image img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  sim::dot_mask mask;
  mask.hide(3 * 9 + 4);
  REQUIRE(sim::render_lift_board(s, 2, 1, img.view(), t.data(), t.size(), &mask) == status::ok);
  for (const sim::dot_truth& d : t) {
    const double centre = img.at(static_cast<int>(std::lround(d.u_px)), static_cast<int>(std::lround(d.v_px)));
    if (d.row == 3 && d.col == 4) {
      CHECK_FALSE(d.rendered);
      CHECK(centre == doctest::Approx(190.0).epsilon(0.01));
    } else {
      CHECK(d.rendered);
      CHECK(centre == doctest::Approx(35.0).epsilon(0.03));
    }
  }
  CHECK(img.at(2, 2) == doctest::Approx(190.0).epsilon(0.01));
  // Uneven light scales the paper: the top-left corner gain is (1 - 0.2)(1 - 0.15 - 0.1).
  s.board_look.light = sim::light_field{};
  REQUIRE(sim::render_lift_board(s, 2, 1, img.view(), t.data(), t.size()) == status::ok);
  CHECK(img.at(0, 0) == doctest::Approx(190.0 * 0.8 * 0.75).epsilon(0.01));
}

TEST_CASE("calib_scene: laser truth lies on the laser plane and the lifted board") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image img(s.width_px, s.height_px);
  std::vector<sim::stripe_truth> t(static_cast<std::size_t>(s.width_px));
  double prev_mid_v = 1e9;
  for (std::int32_t step = 0; step < s.lift_steps; step += 7) {
    REQUIRE(sim::render_lift_laser(s, step, 5, img.view(), t.data(), t.size()) == status::ok);
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      REQUIRE(t[x].present);
      const double* p = t[x].point_mm;
      CHECK(std::fabs(s.laser_in_world.n.dot(Eigen::Vector3d(p[0], p[1], p[2])) - s.laser_in_world.d_mm) < 1e-9);
      CHECK(std::fabs(p[2] - sim::lift_z_mm(s, step)) < 1e-9);
      double u = 0, v = 0;
      project_world(s, p[0], p[1], p[2], u, v);
      CHECK(std::fabs(u - x) < 1e-6);
      CHECK(std::fabs(v - t[x].v_px) < 1e-6);
    }
    // Raising the board moves the stripe up the image (the camera looks from -Y).
    CHECK(t[320].v_px < prev_mid_v - 40.0 * (step > 0));
    prev_mid_v = t[320].v_px;
  }
}

TEST_CASE("calib_scene: the stripe extractor finds the true laser curve within 0.1 px") {
  const sim::calib_scene s = sim::default_calib_scene();
  owned_image img(s.width_px, s.height_px);
  std::vector<sim::stripe_truth> t(static_cast<std::size_t>(s.width_px));
  static ridgeline::frame_extractor<std::uint8_t, 2048> fx;
  ridgeline::extractor_config cfg{};
  cfg.axis = ridgeline::stripe_axis::cols;
  REQUIRE(fx.configure(cfg) == status::ok);
  std::vector<ridgeline::stripe_point> pts(static_cast<std::size_t>(s.width_px));
  auto check_image = [&](const std::string& what) {
    REQUIRE(fx.extract(img.view().view(), pts.data(), pts.size()) == status::ok);
    double sum2 = 0.0;
    double worst = 0.0;
    int n = 0;
    for (std::int32_t x = 2; x < s.width_px - 2; ++x) {
      if (!t[x].present) continue;
      REQUIRE(pts[x].source == ridgeline::point_source::measured);
      const double e = pts[x].x.px() - t[x].v_px;
      sum2 += e * e;
      worst = std::fmax(worst, std::fabs(e));
      ++n;
    }
    REQUIRE(n > 100);
    MESSAGE(what << ": " << n << " columns, rms " << std::sqrt(sum2 / n) << " px, max " << worst << " px");
    CHECK(std::sqrt(sum2 / n) < 0.05);
    CHECK(worst < 0.1);
  };
  for (std::int32_t step : {0, 3, 7}) {
    REQUIRE(sim::render_lift_laser(s, step, 40 + step, img.view(), t.data(), t.size()) == status::ok);
    check_image("lift step");
  }
  sim::free_pose_sequence poses;
  REQUIRE(sim::make_free_poses(s, 16, 11, poses) == status::ok);
  for (std::int32_t k : {0, 5}) {
    REQUIRE(sim::render_laser_image(s, poses.board_to_camera[k], poses.laser_in_camera, 60 + k, img.view(),
                                    t.data(), t.size()) == status::ok);
    // The truth point is on the board plane and on the laser plane (camera frame).
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      if (!t[x].present) continue;
      CHECK(std::fabs(t[x].point_mm[2]) < 1e-9);
      const Eigen::Vector3d c(t[x].camera_mm[0], t[x].camera_mm[1], t[x].camera_mm[2]);
      CHECK(std::fabs(poses.laser_in_camera.n.dot(c) - poses.laser_in_camera.d_mm) < 1e-9);
    }
    check_image("free pose");
  }
}

TEST_CASE("calib_scene: free poses face the camera, tilted up to 30 degrees, all dots inside") {
  const sim::calib_scene s = sim::default_calib_scene();
  sim::free_pose_sequence poses;
  REQUIRE(sim::make_free_poses(s, 16, 3, poses) == status::ok);
  REQUIRE(poses.count == 16);
  double max_tilt = 0.0;
  double min_tilt = 90.0;
  for (std::int32_t k = 0; k < poses.count; ++k) {
    const calib::pose& p = poses.board_to_camera[k];
    CHECK((p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    CHECK(p.R.determinant() == doctest::Approx(1.0));
    const double tilt = std::acos(-p.R(2, 2)) * 180.0 / 3.14159265358979;  // board normal vs -axis
    max_tilt = std::fmax(max_tilt, tilt);
    min_tilt = std::fmin(min_tilt, tilt);
    CHECK(sim::all_dots_inside(s, p, 4.0));
  }
  CHECK(max_tilt <= 30.0 + 1e-9);
  CHECK(max_tilt > 25.0);
  CHECK(min_tilt > 5.0);
  CHECK(sim::make_free_poses(s, 0, 3, poses) == status::invalid_argument);
}

TEST_CASE("calib_scene: bad arguments are rejected without writing") {
  sim::calib_scene s = sim::default_calib_scene();
  owned_image img(s.width_px, s.height_px);
  std::vector<sim::dot_truth> t(63);
  std::vector<sim::stripe_truth> st(static_cast<std::size_t>(s.width_px));
  CHECK(sim::render_lift_board(s, 8, 1, img.view(), t.data(), t.size()) == status::invalid_argument);
  CHECK(sim::render_lift_board(s, 0, 1, img.view(), t.data(), 62) == status::invalid_argument);
  mutable_image_view<std::uint8_t> small{img.px.data(), 320, 240, 320, 8};
  CHECK(sim::render_lift_board(s, 0, 1, small, t.data(), t.size()) == status::invalid_argument);
  CHECK(sim::render_lift_laser(s, 0, 1, img.view(), st.data(), st.size() - 1) == status::invalid_argument);
  calib::plane parallel;  // the laser parallel to the board: no line
  parallel.n = sim::lift_board_to_camera(s, 0).R.col(2);
  parallel.d_mm = 1.0;
  CHECK(sim::render_laser_image(s, sim::lift_board_to_camera(s, 0), parallel, 1, img.view(), st.data(),
                                st.size()) == status::invalid_argument);
  s.board.dot_diameter_mm = 8.0;  // larger than the pitch
  CHECK(sim::validate(s) == status::invalid_argument);
}

TEST_CASE("calib_scene: a region-of-interest scene sees the laser line where the full image does") {
  for (const std::int32_t w : {640, 1280, 2048}) {
    const sim::calib_scene full = sim::default_calib_scene(w, w * 3 / 4);
    const sim::calib_scene roi = sim::roi_calib_scene(w, 256);
    REQUIRE(sim::validate(roi) == status::ok);
    CHECK(roi.width_px == w);
    CHECK(roi.height_px == 256);
    const double top = full.camera.cy_px - roi.camera.cy_px;
    CHECK(top >= 0.0);
    CHECK(top + 256 <= full.height_px);
    CHECK(top == std::floor(top));
    // The laser line on the platform (Z = 0) and 4 mm above it, across the middle half of the
    // image, projects inside the window, at the full image's row minus the window's first row.
    const double n_y = full.laser_in_world.n.y();
    for (const double z : {0.0, 4.0}) {
      for (double x = 5.0; x <= 60.0; x += 5.0) {
        const double y = (full.laser_in_world.d_mm - full.laser_in_world.n.x() * x - full.laser_in_world.n.z() * z) / n_y;
        double uf = 0, vf = 0, ur = 0, vr = 0;
        project_world(full, x, y, z, uf, vf);
        project_world(roi, x, y, z, ur, vr);
        CHECK(ur == doctest::Approx(uf));
        CHECK(vr == doctest::Approx(vf - top));
        if (uf > 0.25 * w && uf < 0.75 * w) {
          CHECK(vr > 0.0);
          CHECK(vr < 255.0);
        }
      }
    }
  }
  // A window taller than the full image is the full image.
  CHECK(sim::roi_calib_scene(640, 600).height_px == 480);
}

}  // namespace ridgeline_test_calib_scene_test
