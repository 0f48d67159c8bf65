// Photometric normals on the laser-sweep simulator's rendered scenes (sim/sweep_scene.hpp,
// sweep_render.hpp; laser off): random scenes, the normals against the simulator's truth where
// all three lights reach the surface, and the shadow mask where one does not.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "doctest/doctest.h"
#include "ridgeline/photometric/attenuation.hpp"
#include "ridgeline/photometric/normals.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"

// Everything in a namespace of its own: the Eigen suite is a unity build, and unqualified
// lookup then finds these helpers before other test files' ones.
namespace photometric_sim_test {

using namespace ridgeline;
using namespace ridgeline::photometric;

namespace {

struct sim_result {
  double median_deg = 0.0, p95_deg = 0.0, coverage = 0.0;
  double shadow_flagged = 0.0;  // share of the pixels a light does not reach that are masked
  long truth_px = 0, unlit_px = 0;
};

sim_result run(const sim::sweep_scene& s, bool noise, bool mean) {
  const std::int32_t W = s.camera.width_px, H = s.camera.height_px;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> render(n);
  std::vector<sim::sweep_truth_pixel> truth(n);
  const sim::sweep_static st{render.data(), truth.data(), n};
  REQUIRE(sim::precompute_sweep(s, st) == status::ok);
  std::vector<std::uint16_t> img(n * 3);
  const mutable_rgb_view<std::uint16_t> out{img.data(), W, H, 3 * W, s.camera.bit_depth};
  sim::sweep_frame_options opt;
  opt.laser_on = false;
  opt.noise = noise;
  REQUIRE(sim::render_sweep_frame(s, st, 0, opt, out) == status::ok);
  const normal_setup setup = normal_setup::create(s.lights, s.camera.bit_depth).value();
  std::vector<std::uint16_t> ranges(n);
  for (std::size_t i = 0; i < n; ++i) ranges[i] = range_q4_from_mm(truth[i].range_mm);
  const auto lut = attenuation_lut<256>::create(s.lights, 0.5 * s.lights.working_distance_mm,
                                                2.0 * s.lights.working_distance_mm).value();
  std::vector<normal_q14> normals(n);
  std::vector<std::uint8_t> mask(n);
  const normal_map map{normals.data(), nullptr, mask.data(), W, H, W};
  std::vector<std::int32_t> sig(static_cast<std::size_t>(W) * 9);
  std::vector<std::uint8_t> sm_mask(static_cast<std::size_t>(W) * 3);
  const normal_smoothing sm{sig.data(), sm_mask.data(), W};
  const rgb_view<std::uint16_t> view(img.data(), W, H, 3 * W, s.camera.bit_depth);
  const image_view<std::uint16_t> rv(ranges.data(), W, H, W, 16);
  REQUIRE((mean ? solve_normals_attenuated(setup, lut, view, rv, map, sm)
                : solve_normals_attenuated(setup, lut, view, rv, map)) == status::ok);
  sim_result r;
  std::vector<double> err;
  long kept = 0, flagged = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool hit = (truth[i].flags & sim::sweep_hit) != 0;
    if (!hit || truth[i].light_mask() != 7u) {
      ++r.unlit_px;
      if (mask[i] & mask_shadowed) ++flagged;
      continue;
    }
    ++r.truth_px;
    if (mask[i] != 0) continue;
    ++kept;
    const double a[3] = {normals[i].x / 16384.0, normals[i].y / 16384.0, normals[i].z / 16384.0};
    const double dot = (a[0] * truth[i].normal[0] + a[1] * truth[i].normal[1] + a[2] * truth[i].normal[2]) /
                       std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    err.push_back(std::acos(std::max(-1.0, std::min(1.0, dot))) * 180.0 / 3.141592653589793);
  }
  REQUIRE(!err.empty());
  std::sort(err.begin(), err.end());
  r.median_deg = err[err.size() / 2];
  r.p95_deg = err[err.size() * 95 / 100];
  r.coverage = static_cast<double>(kept) / static_cast<double>(r.truth_px);
  r.shadow_flagged = r.unlit_px > 0 ? static_cast<double>(flagged) / static_cast<double>(r.unlit_px) : 1.0;
  return r;
}

}  // namespace

TEST_CASE("photometric on the sweep simulator: noise-free random scenes give the true normals") {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    const sim::sweep_scene s = sim::random_sweep_scene(seed, 160, 120, 4, 12);
    const sim_result r = run(s, false, false);
    CAPTURE(seed);
    CHECK(r.truth_px > 160 * 120 / 3);
    // 12-bit rounding only: a few hundredths of a degree.
    CHECK(r.median_deg < 0.1);
    CHECK(r.p95_deg < 0.5);
    CHECK(r.coverage > 0.99);
    // A light that does not reach (facing away, cast shadow, no surface): the channel is at the
    // backscatter exactly, so the shadow mask is set.
    CHECK(r.shadow_flagged > 0.99);
  }
}

TEST_CASE("photometric on the sweep simulator: with noise the 3 x 3 mean meets the Normals goal") {
  for (std::uint64_t seed : {21u, 22u}) {
    const sim::sweep_scene s = sim::random_sweep_scene(seed, 160, 120, 4, 8);
    CAPTURE(seed);
    const sim_result pix = run(s, true, false);
    const sim_result mean = run(s, true, true);
    CHECK(mean.median_deg < 2.0);
    CHECK(mean.p95_deg < 6.0);
    CHECK(mean.median_deg < 0.7 * pix.median_deg);
    CHECK(mean.coverage > 0.95);
  }
}

}  // namespace photometric_sim_test
