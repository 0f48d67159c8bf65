// Tests of the laser-grid simulator (sim/grid_scene.hpp, sim/grid_render.hpp) on rigs drawn at
// random: the truth against independent geometry, the rendered strips against an independent
// evaluation of the strip model, occlusion and shadow, capacity, determinism, bad input.
#include <doctest/doctest.h>

#include "independent_camera.hpp"

#include <algorithm>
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

using ridgeline_test::independent_project;
using ridgeline_test::independent_ray;

template <typename Pixel>
struct image {
  std::int32_t w = 0, h = 0;
  std::vector<Pixel> px;
  image(std::int32_t width, std::int32_t height) : w(width), h(height), px(static_cast<std::size_t>(width) * height) {}
  mutable_image_view<Pixel> view(int bits) { return mutable_image_view<Pixel>{px.data(), w, h, w, bits}; }
  Pixel at(std::int32_t u, std::int32_t v) const { return px[static_cast<std::size_t>(v) * w + u]; }
};

grid_setup small_random_setup(rng& r) { return random_grid_setup(r, 320, 560); }

// A setup and plane for exact strip measurements: 16-bit, no noise, no ambient light, no texture,
// equal strips.
void make_clean(grid_setup& g, grid_scene& s) {
  g.noise.read_noise_dn = 0.0;
  g.noise.dn_per_electron = 0.0;
  g.projector.strip_variation = 0.0;
  s.ambient_dn = 0.0;
  s.texture_contrast = 0.0;
}

// The strip model evaluated independently on a one-plane scene: the left camera's pixel (u, v)
// box-integrated (m x m midpoint samples) over the Gaussian of light plane `index` (vertical
// strip when !horizontal), times the cosine of incidence and peak, in 8-bit DN.
double analytic_pixel(const grid_setup& g, const surface_primitive& pl, double u, double v, std::int32_t index,
                      bool horizontal, int m) {
  const ridgeline::calib::pose& pp = g.projector.projector_from_left;
  const Eigen::Vector3d pc = -(pp.R.transpose() * pp.t_mm);
  const Eigen::Vector3d n = pl.axes.col(2);
  const double tn = std::tan(index * g.projector.pitch_rad);
  double sum = 0.0;
  for (int a = 0; a < m; ++a) {
    for (int b = 0; b < m; ++b) {
      const Eigen::Vector3d ray = independent_ray(g.rig.left.camera, u - 0.5 + (b + 0.5) / m, v - 0.5 + (a + 0.5) / m);
      const double lambda = n.dot(pl.centre_mm) / n.dot(ray);
      const Eigen::Vector3d x = lambda * ray;
      const Eigen::Vector3d xp = pp.R * x + pp.t_mm;
      const double off = horizontal ? xp.y() - tn * xp.z() : xp.x() - tn * xp.z();
      const double sn = off / std::sqrt(1.0 + tn * tn) / xp.norm() / g.projector.sigma_rad;
      const Eigen::Vector3d to_p = (pc - x).normalized();
      sum += std::exp(-0.5 * sn * sn) * std::fabs(n.dot(to_p));
    }
  }
  return pl.albedo * g.projector.peak_dn * sum / (m * m);
}

// The point of the segment x1..x2 (on one light plane and the scene plane) whose left-image
// coordinate `coord` (0: u, 1: v) is `target`, by bisection; returns the other coordinate.
double line_crossing(const grid_setup& g, const Eigen::Vector3d& x1, const Eigen::Vector3d& x2, int coord,
                     double target) {
  double lo = 0.0, hi = 1.0;
  const double s1 = independent_project(g.rig.left.camera, x1)[coord] - target;
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double sm = independent_project(g.rig.left.camera, x1 + mid * (x2 - x1))[coord] - target;
    if ((sm > 0.0) == (s1 > 0.0)) lo = mid; else hi = mid;
  }
  return independent_project(g.rig.left.camera, x1 + 0.5 * (lo + hi) * (x2 - x1))[1 - coord];
}

// Segment a..b (excluding its last 1e-9) against an axis-aligned box: a slab test written anew.
bool segment_hits_box(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& lo,
                      const Eigen::Vector3d& hi) {
  double t0 = 0.0, t1 = 1.0 - 1e-9;
  for (int k = 0; k < 3; ++k) {
    const double d = b[k] - a[k];
    if (std::fabs(d) < 1e-15) {
      if (a[k] <= lo[k] || a[k] >= hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - a[k]) / d, tb = (hi[k] - a[k]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 < t1 - 1e-12;
}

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
      // Strip directions: the light plane meets the scene plane in a line; its image's slope.
      const Eigen::Vector3d ni = pp.R.transpose() * Eigen::Vector3d(1.0, 0.0, -std::tan(c.i * g.projector.pitch_rad));
      const Eigen::Vector3d nj_ = pp.R.transpose() * Eigen::Vector3d(0.0, 1.0, -std::tan(c.j * g.projector.pitch_rad));
      const Eigen::Vector3d li = ni.cross(pl.axes.col(2)).normalized() * 0.05;
      const Eigen::Vector3d lj = nj_.cross(pl.axes.col(2)).normalized() * 0.05;
      const Eigen::Vector2d vi = independent_project(g.rig.left.camera, c.point_mm + li) -
                                 independent_project(g.rig.left.camera, c.point_mm - li);
      const Eigen::Vector2d hj = independent_project(g.rig.left.camera, c.point_mm + lj) -
                                 independent_project(g.rig.left.camera, c.point_mm - lj);
      CHECK(std::fabs(c.vertical_slope_left - vi.x() / vi.y()) < 1e-4);
      CHECK(std::fabs(c.horizontal_slope_left - hj.y() / hj.x()) < 1e-4);
      const Eigen::Vector2d vir = independent_project(g.rig.right.camera, rl.R * (c.point_mm + li) + rl.t_mm) -
                                  independent_project(g.rig.right.camera, rl.R * (c.point_mm - li) + rl.t_mm);
      CHECK(std::fabs(c.vertical_slope_right - vir.x() / vir.y()) < 1e-4);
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

TEST_CASE("grid truth: on spheres and cylinders the crossings lie on the surface, nearest hit first") {
  rng r(8080);
  int on_curve = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const grid_setup g = small_random_setup(r);
    const bool sphere = trial % 2 == 0;
    const grid_scene s = make_grid_scene(sphere ? grid_surface::sphere : grid_surface::cylinder, g.working_distance_mm, &r);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    const surface_primitive& c = s.primitives[0];
    const surface_primitive& back = s.primitives[1];
    const ridgeline::calib::pose& pp = g.projector.projector_from_left;
    const Eigen::Vector3d pc = -(pp.R.transpose() * pp.t_mm);
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& x = t[k];
      REQUIRE(x.face >= 0);
      // Distance from the sphere's centre or the cylinder's axis.
      auto radial = [&](const Eigen::Vector3d& q) {
        const Eigen::Vector3d d = q - c.centre_mm;
        return sphere ? d.norm() : (d - d.dot(c.axes.col(2)) * c.axes.col(2)).norm();
      };
      if (x.face / 8 == 0) {
        CHECK(std::fabs(radial(x.point_mm) - c.size_mm.x()) < 1e-6);
        ++on_curve;
      } else {
        CHECK(std::fabs(back.axes.col(2).dot(x.point_mm - back.centre_mm)) < 1e-6);
      }
      // Nothing of the curved surface between the projector and the point: sample the segment.
      for (int q = 1; q < 200; ++q) {
        const Eigen::Vector3d y = pc + (x.point_mm - pc) * (q / 200.0);
        if (radial(y) < c.size_mm.x() - 1e-6 && (sphere || std::fabs((y - c.centre_mm).dot(c.axes.col(2))) < c.size_mm.z())) {
          FAIL_CHECK("the projector ray passes through the surface before the crossing");
          break;
        }
      }
    }
  }
  CHECK(on_curve > 50);
}

TEST_CASE("grid truth: crossings whose arms reach over a fold's edge are flagged near_edge") {
  rng r(6060);
  int near = 0, far = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const grid_setup g = small_random_setup(r);
    const bool convex = trial % 2 == 0;
    const grid_scene s = make_grid_scene(convex ? grid_surface::fold_convex : grid_surface::fold_concave,
                                         g.working_distance_mm, &r);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    // The faces meet along a line; the plane through it and the projector's centre parts the
    // projector rays that hit one face from those that hit the other.
    const surface_primitive& a = s.primitives[0];
    const Eigen::Vector3d edge = a.centre_mm - a.size_mm.x() * a.axes.col(0);
    const Eigen::Vector3d along = a.axes.col(1);
    const ridgeline::calib::pose& pp = g.projector.projector_from_left;
    const Eigen::Vector3d pc = -(pp.R.transpose() * pp.t_mm);
    const Eigen::Vector3d m = (edge - pc).cross(along);
    const double pr = g.projector.pitch_rad;
    auto side = [&](double i, double j) {
      return m.dot(pp.R.transpose() * Eigen::Vector3d(std::tan(i * pr), std::tan(j * pr), 1.0)) > 0.0;
    };
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& x = t[k];
      if (!x.visible_left()) continue;
      const bool s0 = side(x.i, x.j);
      const bool straddles = side(x.i + 0.4, x.j) != s0 || side(x.i - 0.4, x.j) != s0 ||
                             side(x.i, x.j + 0.4) != s0 || side(x.i, x.j - 0.4) != s0;
      CHECK(((x.flags_left & crossing_near_edge) != 0) == straddles);
      CHECK(((x.flags_right & crossing_near_edge) != 0) == straddles);
      (straddles ? near : far) += 1;
    }
  }
  CHECK(near > 10);
  CHECK(far > 100);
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

TEST_CASE("grid render: strip centres agree with an independent evaluation of the strip model to 0.002 px") {
  rng r(2024);
  double worst_model = 0.0;
  double worst_line = 0.0;
  int measured = 0;
  for (int trial = 0; trial < 5; ++trial) {
    grid_setup g = small_random_setup(r);
    grid_scene s = make_grid_scene(grid_surface::plane, g.working_distance_mm, &r);
    make_clean(g, s);
    image<std::uint16_t> img(g.rig.left.width_px, g.rig.left.height_px);
    REQUIRE(render_grid_image(g, s, grid_camera::left, 1, img.view(16)) == status::ok);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    const std::int32_t nj = 2 * g.projector.half_count_j + 1;
    const double scale = 65535.0 / 255.0;
    const double sigma_px = g.projector.sigma_rad * g.rig.left.camera.fx_px * 1.3;
    const int half = static_cast<int>(std::ceil(6.0 * sigma_px));
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& c = t[k];
      if (!c.clean_left()) continue;
      for (int dir = 0; dir < 2; ++dir) {  // 0: along the vertical strip i, 1: along horizontal strip j
        const std::int32_t k2 = dir == 0 ? k + 1 : k + nj;
        if (k2 >= sum.stored || (dir == 0 && c.j == g.projector.half_count_j) || !t[k2].clean_left()) continue;
        const crossing_truth& c2 = t[k2];
        // A row (vertical strip) or column (horizontal strip) half way between the crossings.
        const int coord = dir == 0 ? 1 : 0;
        const double a1 = coord == 1 ? c.v_left_px : c.u_left_px;
        const double a2 = coord == 1 ? c2.v_left_px : c2.u_left_px;
        const int line = static_cast<int>(std::lround(0.5 * (a1 + a2)));
        const double centre = line_crossing(g, c.point_mm, c2.point_mm, coord, line);
        const int c0 = static_cast<int>(std::lround(centre));
        const int limit = coord == 1 ? img.w : img.h;
        if (c0 - half < 0 || c0 + half >= limit) continue;
        double sr = 0.0, wr = 0.0, sa = 0.0, wa = 0.0;
        for (int q = c0 - half; q <= c0 + half; ++q) {
          const int u = coord == 1 ? q : line;
          const int v = coord == 1 ? line : q;
          const double rendered = img.at(u, v);
          const double model = analytic_pixel(g, s.primitives[0], u, v, dir == 0 ? c.i : c.j, dir == 1, 8) * scale;
          sr += q * rendered;
          wr += rendered;
          sa += q * model;
          wa += model;
        }
        REQUIRE(wr > 0.0);
        const double rendered_centroid = sr / wr;
        const double model_centroid = sa / wa;
        worst_model = std::max(worst_model, std::fabs(rendered_centroid - model_centroid));
        worst_line = std::max(worst_line, std::fabs(rendered_centroid - centre));
        ++measured;
      }
    }
  }
  MESSAGE("strip centroids: " << measured << " measured, worst against the model " << worst_model
                              << " px, against the projected light plane " << worst_line << " px");
  CHECK(measured > 100);
  CHECK(worst_model < 0.002);
  // The intensity centroid is not the light plane's image exactly: perspective across a strip
  // a few pixels wide shifts it by up to about 3 sigma_px^2 tan(angle) / f (docs/grid.md).
  CHECK(worst_line < 0.05);
}

TEST_CASE("grid render: optical blur widens the strips by its variance and keeps their centres") {
  rng r(4242);
  int measured = 0;
  double worst_shift = 0.0, worst_rel = 0.0;
  for (int trial = 0; trial < 3; ++trial) {
    grid_setup g = small_random_setup(r);
    grid_scene s = make_grid_scene(grid_surface::plane, g.working_distance_mm, &r);
    make_clean(g, s);
    const double blur = r.uniform(0.4, 1.2);
    image<std::uint16_t> sharp(g.rig.left.width_px, g.rig.left.height_px), soft = sharp;
    REQUIRE(render_grid_image(g, s, grid_camera::left, 1, sharp.view(16)) == status::ok);
    g.noise.blur_sigma_px = blur;
    REQUIRE(render_grid_image(g, s, grid_camera::left, 1, soft.view(16)) == status::ok);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    const int half = static_cast<int>(std::ceil(6.0 * g.projector.sigma_rad * g.rig.left.camera.fx_px * 1.3 + 4.0 * blur));
    for (std::int32_t k = 0; k + 1 < sum.stored; ++k) {
      const crossing_truth& c = t[k];
      if (c.j == g.projector.half_count_j || !c.clean_left() || !t[k + 1].clean_left()) continue;
      const int v = static_cast<int>(std::lround(0.5 * (c.v_left_px + t[k + 1].v_left_px)));
      const int u0 = static_cast<int>(std::lround(0.5 * (c.u_left_px + t[k + 1].u_left_px)));
      if (u0 - half < 0 || u0 + half >= sharp.w) continue;
      double m[2][3] = {};
      for (int q = 0; q < 2; ++q) {
        const image<std::uint16_t>& im = q == 0 ? sharp : soft;
        for (int u = u0 - half; u <= u0 + half; ++u) {
          const double w = im.at(u, v);
          m[q][0] += w;
          m[q][1] += w * u;
          m[q][2] += w * u * u;
        }
      }
      const double c0 = m[0][1] / m[0][0], c1 = m[1][1] / m[1][0];
      const double var0 = m[0][2] / m[0][0] - c0 * c0, var1 = m[1][2] / m[1][0] - c1 * c1;
      // The cut along a row of a strip tilted by slope du/dv is wider by 1 + slope^2.
      const double expected = blur * blur * (1.0 + c.vertical_slope_left * c.vertical_slope_left);
      worst_shift = std::max(worst_shift, std::fabs(c1 - c0));
      worst_rel = std::max(worst_rel, std::fabs((var1 - var0) - expected) / expected);
      ++measured;
    }
  }
  MESSAGE("blur: " << measured << " strips, centre shift " << worst_shift << " px, variance error " << worst_rel);
  CHECK(measured > 20);
  CHECK(worst_shift < 0.003);
  CHECK(worst_rel < 0.03);
}

TEST_CASE("grid render: crossings saturate an 8-bit frame, single strips do not") {
  rng r(555);
  for (int trial = 0; trial < 3; ++trial) {
    grid_setup g = small_random_setup(r);
    g.projector.peak_dn = 170.0;
    g.projector.strip_variation = 0.1;
    grid_scene s = make_grid_scene(grid_surface::plane, g.working_distance_mm);
    image<std::uint8_t> img(g.rig.left.width_px, g.rig.left.height_px);
    REQUIRE(render_grid_image(g, s, grid_camera::left, 3, img.view(8)) == status::ok);
    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    const std::int32_t nj = 2 * g.projector.half_count_j + 1;
    int clean = 0, saturated = 0, arms = 0, arm_saturated = 0;
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& c = t[k];
      if (!c.clean_left()) continue;
      ++clean;
      if (img.at(static_cast<int>(std::lround(c.u_left_px)), static_cast<int>(std::lround(c.v_left_px))) == 255)
        ++saturated;
      if (c.j < g.projector.half_count_j && t[k + 1].clean_left()) {
        // The brightest pixel of the row half way to the next crossing along strip i.
        const int v = static_cast<int>(std::lround(0.5 * (c.v_left_px + t[k + 1].v_left_px)));
        const int u0 = static_cast<int>(std::lround(0.5 * (c.u_left_px + t[k + 1].u_left_px)));
        int peak = 0;
        for (int u = std::max(0, u0 - 6); u <= std::min(img.w - 1, u0 + 6); ++u) peak = std::max<int>(peak, img.at(u, v));
        ++arms;
        arm_saturated += peak == 255 ? 1 : 0;
        CHECK(peak > 100);
      }
    }
    (void)nj;
    CHECK(clean >= 4);
    CHECK(saturated >= clean * 9 / 10);
    CHECK(arm_saturated == 0);
    CHECK(arms >= 2);
  }
}

TEST_CASE("grid truth and render: a box on a plane occludes crossings from each camera and shadows the plane") {
  rng r(31337);
  int occluded_seen = 0, shadow_pixels = 0, lit_pixels = 0, near_edges = 0;
  for (int trial = 0; trial < 4; ++trial) {
    grid_setup g = small_random_setup(r);
    const double d = g.working_distance_mm;
    const double depth = d * r.uniform(0.15, 0.3);
    grid_scene s;
    surface_primitive box;
    box.kind = primitive_kind::box;
    box.centre_mm = Eigen::Vector3d(r.uniform(-0.03, 0.03) * d, r.uniform(-0.03, 0.03) * d, d + 0.5 * depth);
    box.size_mm = Eigen::Vector3d(d * r.uniform(0.06, 0.12), d * r.uniform(0.06, 0.15), 0.5 * depth);
    REQUIRE(s.add(box) == status::ok);
    surface_primitive back;
    back.kind = primitive_kind::plane;
    back.centre_mm = Eigen::Vector3d(0.0, 0.0, d + depth);
    back.axes.col(0) = Eigen::Vector3d::UnitX();
    back.axes.col(1) = -Eigen::Vector3d::UnitY();
    back.axes.col(2) = -Eigen::Vector3d::UnitZ();
    REQUIRE(s.add(back) == status::ok);
    make_clean(g, s);
    const Eigen::Vector3d lo = box.centre_mm - box.size_mm;
    const Eigen::Vector3d hi = box.centre_mm + box.size_mm;
    const ridgeline::calib::pose& pp = g.projector.projector_from_left;
    const Eigen::Vector3d pc = -(pp.R.transpose() * pp.t_mm);
    const ridgeline::calib::pose& rl = g.rig.right_from_left;
    const Eigen::Vector3d cr = -(rl.R.transpose() * rl.t_mm);

    static crossing_truth t[16641];
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, t, 16641, sum) == status::ok);
    for (std::int32_t k = 0; k < sum.stored; ++k) {
      const crossing_truth& c = t[k];
      // The first hit of the projector ray, found anew: the back plane, unless the box is nearer.
      const Eigen::Vector3d dir = pp.R.transpose() * Eigen::Vector3d(std::tan(c.i * g.projector.pitch_rad),
                                                                    std::tan(c.j * g.projector.pitch_rad), 1.0);
      const double tp = (d + depth - pc.z()) / dir.z();
      Eigen::Vector3d x = pc + tp * dir;
      // Slab entry into the box along the ray.
      double t0 = 0.0, t1 = tp;
      for (int a = 0; a < 3; ++a) {
        double ta = (lo[a] - pc[a]) / dir[a], tb = (hi[a] - pc[a]) / dir[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (t0 < t1) x = pc + t0 * dir;
      REQUIRE((c.flags_left & crossing_no_surface) == 0);
      CHECK((c.point_mm - x).norm() < 1e-6);
      const bool occ_l = segment_hits_box(Eigen::Vector3d::Zero(), x, lo, hi);
      const bool occ_r = segment_hits_box(cr, x, lo, hi);
      CHECK(((c.flags_left & crossing_occluded) != 0) == occ_l);
      CHECK(((c.flags_right & crossing_occluded) != 0) == occ_r);
      occluded_seen += (occ_l ? 1 : 0) + (occ_r ? 1 : 0);
      near_edges += (c.flags_left & crossing_near_edge) ? 1 : 0;
    }

    // Pixels of the left image that see the back plane: in the projector's shadow they get no
    // laser; lit and on a light plane they do.
    image<std::uint16_t> img(g.rig.left.width_px, g.rig.left.height_px);
    REQUIRE(render_grid_image(g, s, grid_camera::left, 1, img.view(16)) == status::ok);
    for (int v = 2; v < img.h - 2; v += 2) {
      for (int u = 2; u < img.w - 2; ++u) {
        int cls = -1;  // 0 shadowed, 1 lit on a strip centre; -1 other or mixed
        bool mixed = false;
        for (int q = 0; q < 5 && !mixed; ++q) {
          const double du = q == 1 ? 1.0 : q == 2 ? -1.0 : 0.0;
          const double dv = q == 3 ? 1.0 : q == 4 ? -1.0 : 0.0;
          const Eigen::Vector3d ray = independent_ray(g.rig.left.camera, u + du, v + dv);
          const Eigen::Vector3d x = ray * ((d + depth) / ray.z());
          const bool seen = !segment_hits_box(Eigen::Vector3d::Zero(), x, lo, hi);
          const bool lit = !segment_hits_box(pc, x, lo, hi);
          const int this_cls = !seen ? -2 : lit ? 1 : 0;
          if (q == 0) cls = this_cls; else if (this_cls != cls) mixed = true;
        }
        if (mixed || cls < 0) continue;
        const Eigen::Vector3d ray = independent_ray(g.rig.left.camera, u, v);
        const Eigen::Vector3d xp = pp.R * (ray * ((d + depth) / ray.z())) + pp.t_mm;
        const double ti = xp.x() / xp.z(), tj = xp.y() / xp.z();
        const std::int32_t i = static_cast<std::int32_t>(std::lround(std::atan(ti) / g.projector.pitch_rad));
        const std::int32_t j = static_cast<std::int32_t>(std::lround(std::atan(tj) / g.projector.pitch_rad));
        if (std::abs(i) > g.projector.half_count_i || std::abs(j) > g.projector.half_count_j) continue;
        const double ai = std::fabs(std::atan(ti) - i * g.projector.pitch_rad) / g.projector.sigma_rad;
        if (cls == 0) {
          if (ai < 1.0) {
            CHECK(img.at(u, v) == 0);
            ++shadow_pixels;
          }
        } else if (ai < 0.3) {
          CHECK(img.at(u, v) > 0.3 * g.projector.peak_dn * 65535.0 / 255.0);
          ++lit_pixels;
        }
      }
    }
  }
  MESSAGE("occluded " << occluded_seen << ", near edge " << near_edges << ", shadow pixels " << shadow_pixels
                      << ", lit strip pixels " << lit_pixels);
  CHECK(occluded_seen > 0);
  CHECK(near_edges > 0);
  CHECK(shadow_pixels > 20);
  CHECK(lit_pixels > 100);
}

TEST_SUITE_END();
