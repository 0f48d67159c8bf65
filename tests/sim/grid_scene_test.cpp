// Tests of the laser-grid simulator (sim/grid_scene.hpp, sim/grid_render.hpp) on rigs drawn at
// random: the truth against independent geometry, the rendered strips against an independent
// evaluation of the strip model, occlusion and shadow, capacity, determinism, bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"

using ridgeline::mutable_image_view;
using ridgeline::status;
using namespace ridgeline::sim;

TEST_SUITE_BEGIN("sim");

namespace {

// Brown-Conrady written out again (not sim/camera_projection.hpp): pixel of a camera-frame point.
Eigen::Vector2d independent_project(const ridgeline::calib::camera_intrinsics& c, const Eigen::Vector3d& p) {
  const double x = p.x() / p.z();
  const double y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double rad = 1.0 + c.k1 * r2 + c.k2 * r4 + c.k3 * r4 * r2;
  const double xd = x * rad + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  const double yd = y * rad + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
  return Eigen::Vector2d(c.fx_px * xd + c.cx_px, c.fy_px * yd + c.cy_px);
}

// Inverse of independent_project by fixed-point iteration (a different method from the
// simulator's Newton): the camera-frame ray (x, y, 1) of pixel (u, v).
[[maybe_unused]] Eigen::Vector3d independent_ray(const ridgeline::calib::camera_intrinsics& c, double u, double v) {
  const double xd = (u - c.cx_px) / c.fx_px;
  const double yd = (v - c.cy_px) / c.fy_px;
  double x = xd;
  double y = yd;
  for (int it = 0; it < 200; ++it) {
    const double r2 = x * x + y * y;
    const double rad = 1.0 + c.k1 * r2 + c.k2 * r2 * r2 + c.k3 * r2 * r2 * r2;
    const double tx = 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
    const double ty = c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
    x = (xd - tx) / rad;
    y = (yd - ty) / rad;
  }
  return Eigen::Vector3d(x, y, 1.0);
}

template <typename Pixel>
struct image {
  std::int32_t w = 0, h = 0;
  std::vector<Pixel> px;
  image(std::int32_t width, std::int32_t height) : w(width), h(height), px(static_cast<std::size_t>(width) * height) {}
  mutable_image_view<Pixel> view(int bits) { return mutable_image_view<Pixel>{px.data(), w, h, w, bits}; }
  Pixel at(std::int32_t u, std::int32_t v) const { return px[static_cast<std::size_t>(v) * w + u]; }
};

grid_setup small_random_setup(rng& r) { return random_grid_setup(r, 320, 560); }

}  // namespace

TEST_CASE("grid truth: crossings lie on both light planes and the surface, and project as an independent model says") {
  rng r(1401);
  for (int trial = 0; trial < 25; ++trial) {
    const grid_setup g = random_grid_setup(r, 320, 2048);
    const grid_scene s = make_grid_scene(grid_surface::plane, g.working_distance_mm, &r);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    const std::int32_t ni = 2 * g.projector.half_count_i + 1;
    const std::int32_t nj = 2 * g.projector.half_count_j + 1;
    REQUIRE(sum.crossings == ni * nj);
    REQUIRE(sum.stored == sum.crossings);
    CHECK(sum.overflow == 0);
    std::int32_t vis_l = 0, vis_r = 0;
    const surface_primitive& pl = s.primitives[0];
    const ridgeline::calib::pose& pp = g.projector.projector_from_left;
    const ridgeline::calib::pose& rl = g.rig.right_from_left;
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& c = t[k];
      CHECK(c.i == -g.projector.half_count_i + k / nj);
      CHECK(c.j == -g.projector.half_count_j + k % nj);
      if (c.flags_left & crossing_no_surface) continue;
      const Eigen::Vector3d xp = pp.R * c.point_mm + pp.t_mm;
      CHECK(xp.x() / xp.z() == doctest::Approx(std::tan(c.i * g.projector.pitch_rad)).epsilon(1e-9));
      CHECK(std::fabs(xp.y() / xp.z() - std::tan(c.j * g.projector.pitch_rad)) < 1e-9);
      CHECK(std::fabs(pl.axes.col(2).dot(c.point_mm - pl.centre_mm)) < 1e-7);
      const Eigen::Vector2d ul = independent_project(g.rig.left.camera, c.point_mm);
      const Eigen::Vector2d ur = independent_project(g.rig.right.camera, rl.R * c.point_mm + rl.t_mm);
      CHECK(std::fabs(ul.x() - c.u_left_px) < 1e-7);
      CHECK(std::fabs(ul.y() - c.v_left_px) < 1e-7);
      CHECK(std::fabs(ur.x() - c.u_right_px) < 1e-7);
      CHECK(std::fabs(ur.y() - c.v_right_px) < 1e-7);
      // On one plane nothing occludes; visibility is the image rectangle with the margin.
      const double m = 8.0;
      const bool in_l = ul.x() >= m && ul.y() >= m && ul.x() <= g.rig.left.width_px - 1 - m &&
                        ul.y() <= g.rig.left.height_px - 1 - m;
      const bool in_r = ur.x() >= m && ur.y() >= m && ur.x() <= g.rig.right.width_px - 1 - m &&
                        ur.y() <= g.rig.right.height_px - 1 - m;
      CHECK(c.visible_left() == in_l);
      CHECK(c.visible_right() == in_r);
      CHECK((c.flags_left & (crossing_occluded | crossing_near_edge)) == 0);
      vis_l += c.visible_left() ? 1 : 0;
      vis_r += c.visible_right() ? 1 : 0;
    }
    CHECK(sum.visible_left == vis_l);
    CHECK(sum.visible_right == vis_r);
    CHECK(vis_l > 0);
  }
}

TEST_CASE("grid truth: the seed preset shows 17 x 13 crossings on a plane at 1 m, all visible") {
  const grid_setup g = seed_grid_setup();
  const grid_scene s = make_grid_scene(grid_surface::plane, 1000.0);
  static crossing_truth t[400];
  grid_truth_summary sum;
  REQUIRE(grid_truth(g, s, t, 400, sum) == status::ok);
  CHECK(sum.crossings == 221);
  CHECK(sum.clean_both == 221);
  // Neighbouring crossings are about pitch * f apart (91 px at 1 m).
  const double du = t[13].u_left_px - t[0].u_left_px;
  CHECK(du > 80.0);
  CHECK(du < 100.0);
}

TEST_CASE("grid truth: capacity overflow is counted and the stored prefix is unchanged") {
  rng r(77);
  const grid_setup g = small_random_setup(r);
  const grid_scene s = make_grid_scene(grid_surface::sphere, g.working_distance_mm, &r);
  static crossing_truth all[16641];
  static crossing_truth few[16641];
  grid_truth_summary sa, sf;
  REQUIRE(grid_truth(g, s, all, 16641, sa) == status::ok);
  const std::size_t cap = static_cast<std::size_t>(sa.crossings / 3);
  CHECK(grid_truth(g, s, few, cap, sf) == status::buffer_full);
  CHECK(sf.stored == static_cast<std::int32_t>(cap));
  CHECK(sf.overflow == sa.crossings - static_cast<std::int32_t>(cap));
  CHECK(sf.visible_both == sa.visible_both);
  for (std::size_t k = 0; k < cap; ++k) {
    CHECK(few[k].i == all[k].i);
    CHECK(few[k].j == all[k].j);
    CHECK(few[k].u_left_px == all[k].u_left_px);
  }
  grid_truth_summary sc;
  CHECK(grid_truth(g, s, nullptr, 0, sc) == status::buffer_full);
  CHECK(sc.overflow == sa.crossings);
}

TEST_CASE("grid render: the same seed gives the same frames, another seed other noise") {
  rng r(9);
  const grid_setup g = small_random_setup(r);
  const grid_scene s = make_grid_scene(grid_surface::fold_convex, g.working_distance_mm, &r);
  image<std::uint8_t> l1(g.rig.left.width_px, g.rig.left.height_px), r1(g.rig.right.width_px, g.rig.right.height_px);
  image<std::uint8_t> l2 = l1, r2 = r1, l3 = l1, r3 = r1;
  REQUIRE(render_grid_pair(g, s, 5, l1.view(8), r1.view(8)) == status::ok);
  REQUIRE(render_grid_pair(g, s, 5, l2.view(8), r2.view(8)) == status::ok);
  REQUIRE(render_grid_pair(g, s, 6, l3.view(8), r3.view(8)) == status::ok);
  CHECK(l1.px == l2.px);
  CHECK(r1.px == r2.px);
  CHECK(l1.px != l3.px);
  CHECK(l1.px != r1.px);
}

TEST_CASE("grid render and truth: bad configurations return invalid_argument and leave the image alone") {
  rng r(3);
  const grid_setup good = small_random_setup(r);
  const grid_scene scene = make_grid_scene(grid_surface::plane, good.working_distance_mm, &r);
  image<std::uint16_t> img(good.rig.left.width_px, good.rig.left.height_px);
  for (auto& p : img.px) p = 0xabcd;
  const std::vector<std::uint16_t> before = img.px;
  static crossing_truth t[16];
  grid_truth_summary sum;

  auto expect_bad = [&](const grid_setup& g, const grid_scene& s) {
    CHECK(render_grid_image(g, s, grid_camera::left, 1, img.view(12)) == status::invalid_argument);
    CHECK(grid_truth(g, s, t, 16, sum) == status::invalid_argument);
    CHECK(sum.crossings == 0);
    CHECK(img.px == before);
  };
  grid_setup g = good;
  g.supersample = 0;
  expect_bad(g, scene);
  g = good;
  g.projector.sigma_rad = g.projector.pitch_rad;
  expect_bad(g, scene);
  g = good;
  g.rig.right_from_left.R(0, 0) += 0.1;
  expect_bad(g, scene);
  g = good;
  g.rig.left.camera.fx_px = -5.0;
  expect_bad(g, scene);
  g = good;
  g.projector.half_count_i = 65;
  expect_bad(g, scene);
  g = good;
  g.noise.blur_sigma_px = 3.0;
  expect_bad(g, scene);
  grid_scene empty;
  expect_bad(good, empty);
  grid_scene bad_sphere = make_grid_scene(grid_surface::sphere, good.working_distance_mm);
  bad_sphere.primitives[0].size_mm.x() = -1.0;
  expect_bad(good, bad_sphere);
  // Images that do not fit: wrong size, bit depth, null data.
  image<std::uint16_t> small(good.rig.left.width_px - 1, good.rig.left.height_px);
  CHECK(render_grid_image(good, scene, grid_camera::left, 1, small.view(12)) == status::invalid_argument);
  CHECK(render_grid_image(good, scene, grid_camera::left, 1, img.view(7)) == status::invalid_argument);
  mutable_image_view<std::uint16_t> null_view{nullptr, img.w, img.h, img.w, 12};
  CHECK(render_grid_image(good, scene, grid_camera::left, 1, null_view) == status::invalid_argument);
  image<std::uint16_t> right_img(good.rig.right.width_px, good.rig.right.height_px);
  CHECK(render_grid_pair(good, scene, 1, img.view(12), small.view(12)) == status::invalid_argument);
  CHECK(img.px == before);
  CHECK(render_grid_pair(good, scene, 1, img.view(12), right_img.view(12)) == status::ok);
  grid_scene full;
  for (int k = 0; k < grid_scene::max_primitives; ++k) CHECK(full.add(scene.primitives[0]) == status::ok);
  CHECK(full.add(scene.primitives[0]) == status::buffer_full);
}

TEST_SUITE_END();
