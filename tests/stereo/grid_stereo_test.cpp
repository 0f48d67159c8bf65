// Tests of the one-call laser-grid stereo pipeline (stereo/grid_stereo.hpp) on the grid
// simulator at random rigs and scenes: the 3-D points against the simulator's truth with a
// tolerance from each rig's geometry, the grid indices against the truth's up to one offset, the
// report's counts against each other and against the stages run one at a time, and every
// documented failure outcome.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/stereo/grid_stereo.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_grid_stereo_test {

namespace {

using ridgeline::image_view;
using ridgeline::mutable_image_view;
using ridgeline::status;
namespace sim = ridgeline::sim;
namespace stereo = ridgeline::stereo;
namespace grid = ridgeline::grid;

// Small rigs keep the test fast: images up to 720 px wide.
using test_capacity = stereo::grid_stereo_capacities<1024, 128, 512>;
using pipeline_type = stereo::grid_stereo_pipeline<test_capacity>;

// Megabytes: static, not on the stack.
pipeline_type& pipeline_a() {
  static pipeline_type p;
  return p;
}
pipeline_type& pipeline_b() {
  static pipeline_type p;
  return p;
}

struct pair_images {
  std::int32_t width = 0, height = 0;
  std::vector<std::uint8_t> left, right;
  image_view<std::uint8_t> view(bool right_camera) const {
    return image_view<std::uint8_t>(right_camera ? right.data() : left.data(), width, height, width);
  }
};

pair_images render(const sim::grid_setup& g, const sim::grid_scene& s, std::uint64_t seed) {
  pair_images p;
  p.width = g.rig.left.width_px;
  p.height = g.rig.left.height_px;
  p.left.assign(static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height), 0);
  p.right = p.left;
  REQUIRE(sim::render_grid_pair(g, s, seed, mutable_image_view<std::uint8_t>{p.left.data(), p.width, p.height, p.width, 8},
                                mutable_image_view<std::uint8_t>{p.right.data(), p.width, p.height, p.width, 8}) ==
          status::ok);
  return p;
}

std::vector<sim::crossing_truth> truth_of(const sim::grid_setup& g, const sim::grid_scene& s, sim::grid_truth_summary& sum) {
  std::vector<sim::crossing_truth> t(static_cast<std::size_t>((2 * g.projector.half_count_i + 1) * (2 * g.projector.half_count_j + 1)));
  REQUIRE(sim::grid_truth(g, s, t.data(), t.size(), sum) == status::ok);
  return t;
}

// The nearest crossing visible in both images to a point's left pixel, or nullptr when the
// point is false: farther than 2 px (in either image) from a clean crossing, or 6 px from one
// near an occlusion, shadow or fold edge (its arms lie on two faces; it is only required near).
const sim::crossing_truth* nearest(const std::vector<sim::crossing_truth>& t, const stereo::grid_stereo_point& p) {
  const sim::crossing_truth* best = nullptr;
  double best_d = 1e300;
  for (const sim::crossing_truth& c : t) {
    if (!c.visible_left() || !c.visible_right()) continue;
    const double d = std::hypot(c.u_left_px - p.u_left_px, c.v_left_px - p.v_left_px);
    if (d < best_d) {
      best_d = d;
      best = &c;
    }
  }
  if (best == nullptr) return nullptr;
  const double limit = best->clean_left() && best->clean_right() ? 2.0 : 6.0;
  const double dr = std::hypot(best->u_right_px - p.u_right_px, best->v_right_px - p.v_right_px);
  if (best_d > limit || dr > limit) {
    MESSAGE("false point at (" << p.u_left_px << ", " << p.v_left_px << ") epi " << p.epipolar_px << " reproj " << p.reprojection_left_px << "/" << p.reprojection_right_px << " idx " << p.indexed << ": " << best_d << " px from crossing ("
                               << best->i << ", " << best->j << "), " << dr << " px in the right image");
    return nullptr;
  }
  return best;
}

}  // namespace

TEST_CASE("grid_stereo: random rigs and scenes give the truth's points within the geometry's tolerance") {
  sim::rng r(20261223u);
  const sim::grid_surface surfaces[] = {sim::grid_surface::plane, sim::grid_surface::fold_convex,
                                        sim::grid_surface::cylinder, sim::grid_surface::sphere,
                                        sim::grid_surface::fold_concave};
  int total_clean = 0, total_found = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const sim::grid_setup g = sim::random_grid_setup(r, 400, 720);
    const sim::grid_surface kind = surfaces[r.uniform_int(0, 4)];
    const sim::grid_scene s = sim::make_grid_scene(kind, g.working_distance_mm, &r);
    CAPTURE(trial);
    const std::string kind_name = sim::to_string(kind);
    CAPTURE(kind_name);
    CAPTURE(g.rig.left.width_px);
    const pair_images img = render(g, s, 100u + static_cast<std::uint64_t>(trial));
    sim::grid_truth_summary sum;
    const std::vector<sim::crossing_truth> truth = truth_of(g, s, sum);

    pipeline_type& p = pipeline_a();
    REQUIRE(p.run(g.rig, img.view(false), img.view(true), stereo::grid_stereo_config{}) == status::ok);
    const stereo::grid_stereo_report& rep = p.report();

    // The counts agree with each other and with the data.
    for (const stereo::grid_camera_report* c : {&rep.left, &rep.right}) {
      int rejected = 0;
      for (int k = 1; k < stereo::refine_outcome_count; ++k) rejected += c->rejected[k];
      CHECK(c->refined + c->duplicates + rejected == c->candidates);
      CHECK(c->indexed <= c->refined);
      CHECK(c->candidate_overflow == 0);
    }
    CHECK(static_cast<std::int32_t>(p.camera(stereo::side::left).candidate_count) == rep.left.candidates - rep.left.duplicates);
    CHECK(p.camera(stereo::side::right).point_count == p.camera(stereo::side::right).candidate_count);
    std::uint32_t sum_left = 0, sum_right = 0;
    for (int k = 0; k < stereo::unmatched_reason_count; ++k) {
      sum_left += rep.unmatched_left[k];
      sum_right += rep.unmatched_right[k];
    }
    CHECK(sum_left == static_cast<std::uint32_t>(rep.left.candidates - rep.left.duplicates));
    CHECK(sum_right == static_cast<std::uint32_t>(rep.right.candidates - rep.right.duplicates));
    CHECK(rep.unmatched_left[0] == static_cast<std::uint32_t>(rep.matched));
    CHECK(rep.matched == rep.points + rep.triangulation_failed);
    CHECK(static_cast<std::size_t>(rep.points) == p.point_count());

    // Each point against the truth; the tolerance from the rig: 0.25 px of disparity error in
    // depth (dZ = Z^2 / (f B) dd) and 0.25 px across (Z / f).
    const double f_px = g.rig.left.camera.fx_px;
    const double baseline_mm = g.rig.right_from_left.t_mm.norm();
    int false_points = 0, mismatched_index = 0, indexed = 0, di = 0, dj = 0;
    bool offset_set = false;
    std::vector<int> hit(truth.size(), 0);
    for (std::size_t k = 0; k < p.point_count(); ++k) {
      const stereo::grid_stereo_point& q = p.point(k);
      const sim::crossing_truth* t = nearest(truth, q);
      if (t == nullptr) {
        ++false_points;
        continue;
      }
      ++hit[static_cast<std::size_t>(t - truth.data())];
      if (!t->clean_left() || !t->clean_right()) continue;  // near an edge: only required near
      const double z = t->point_mm.z();
      const double tol_z = z * z / (f_px * baseline_mm) * 0.25, tol_xy = z / f_px * 0.25;
      const double err = (Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) - t->point_mm).norm();
      CHECK_MESSAGE(err <= std::sqrt(tol_z * tol_z + 2.0 * tol_xy * tol_xy) + 0.01,
                    "crossing (" << t->i << ", " << t->j << "): " << err << " mm at Z " << z << " mm");
      // The covariance is a covariance: positive diagonal.
      CHECK(q.cov_mm2[0] > 0.0);
      CHECK(q.cov_mm2[5] > 0.0);
      // The pixels are the refined crossings the point came from.
      CHECK(q.u_left_px == p.camera(stereo::side::left).points[q.left].u_px);
      CHECK(q.v_right_px == p.camera(stereo::side::right).points[q.right].v_px);
      CHECK(p.camera(stereo::side::left).match[q.left] == q.right);
      if (q.indexed) {
        ++indexed;
        if (!offset_set) {
          di = t->i - q.i;
          dj = t->j - q.j;
          offset_set = true;
        } else if (t->i - q.i != di || t->j - q.j != dj) {
          ++mismatched_index;
        }
      }
    }
    for (std::size_t k = 0; k < hit.size(); ++k) CHECK_MESSAGE(hit[k] <= 1, "crossing " << k << " output twice");
    // Pseudo-crossings where a strip meets a silhouette can survive FLM and RCM and match (the
    // benchmark's false % counts them against the 0.2 % goal); here one, or one in 30 points.
    CHECK(false_points <= 1 + static_cast<int>(p.point_count()) / 30);
    CHECK(mismatched_index == 0);
    int clean = 0, found = 0;
    for (std::size_t k = 0; k < truth.size(); ++k)
      if (truth[k].clean_left() && truth[k].clean_right()) {
        ++clean;
        found += hit[k] > 0 ? 1 : 0;
      }
    CHECK(found >= clean * 9 / 10);
    total_clean += clean;
    total_found += found;

    // The stages one at a time give the same points as run().
    pipeline_type& b = pipeline_b();
    REQUIRE(b.begin(g.rig, stereo::grid_stereo_config{}) == status::ok);
    for (const stereo::side sd : {stereo::side::right, stereo::side::left}) {
      REQUIRE(b.detect(sd, img.view(sd == stereo::side::right)) == status::ok);
      REQUIRE(b.refine(sd, img.view(sd == stereo::side::right)) == status::ok);
      REQUIRE(b.index(sd) == status::ok);
    }
    REQUIRE(b.match_and_triangulate() == status::ok);
    REQUIRE(b.point_count() == p.point_count());
    for (std::size_t k = 0; k < p.point_count(); ++k) {
      CHECK(b.point(k).x_mm == p.point(k).x_mm);
      CHECK(b.point(k).z_mm == p.point(k).z_mm);
      CHECK(b.point(k).i == p.point(k).i);
    }
  }
  CHECK(total_found >= total_clean * 95 / 100);
}

TEST_CASE("grid_stereo: failures are values: bad rig, size mismatch, capacity, order of the stages") {
  sim::rng r(7u);
  const sim::grid_setup g = sim::random_grid_setup(r, 400, 480);
  const sim::grid_scene s = sim::make_grid_scene(sim::grid_surface::plane, g.working_distance_mm, &r);
  const pair_images img = render(g, s, 3u);
  pipeline_type& p = pipeline_a();
  const stereo::grid_stereo_config cfg{};

  // A stage before begin() succeeded.
  stereo::stereo_rig bad = g.rig;
  bad.left.camera.fx_px = 0.0;
  CHECK(p.begin(bad, cfg) == status::invalid_argument);
  CHECK(p.detect(stereo::side::left, img.view(false)) == status::invalid_argument);
  CHECK(p.match_and_triangulate() == status::invalid_argument);
  CHECK(p.run(bad, img.view(false), img.view(true), cfg) == status::invalid_argument);

  // Images of another size than the rig's.
  const image_view<std::uint8_t> smaller(img.left.data(), img.width - 1, img.height, img.width);
  CHECK(p.run(g.rig, smaller, img.view(true), cfg) == status::invalid_argument);

  // Wider than the capacity.
  stereo::stereo_rig wide = g.rig;
  wide.left.width_px = test_capacity::max_width_px + 1;
  CHECK(p.begin(wide, cfg) == status::too_large);

  // Configuration out of range.
  stereo::grid_stereo_config c2;
  c2.strip_width_px = 200.0f;
  CHECK(p.begin(g.rig, c2) == status::invalid_argument);
  stereo::grid_stereo_config c3;
  c3.roi_radius_px = 500.0f;  // beyond RCM's largest ROI
  CHECK(p.run(g.rig, img.view(false), img.view(true), c3) == status::invalid_argument);

  // Too many crossings for the capacity: buffer_full, the overflow counted, the points valid.
  static stereo::grid_stereo_pipeline<stereo::grid_stereo_capacities<1024, 128, 8>> tiny;
  const status st = tiny.run(g.rig, img.view(false), img.view(true), cfg);
  CHECK(st == status::buffer_full);
  CHECK(tiny.report().left.candidate_overflow > 0);
  CHECK(tiny.report().left.candidates == 8);
  CHECK(tiny.point_count() <= 8);
  // The same pair fits the larger pipeline without overflow.
  CHECK(p.run(g.rig, img.view(false), img.view(true), cfg) == status::ok);
  CHECK(p.report().left.candidate_overflow == 0);
  CHECK(p.report().left.candidates > 8);
}

}  // namespace ridgeline_test_grid_stereo_test
