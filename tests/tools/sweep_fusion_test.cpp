// Tests of host/sweep_fusion.hpp: the fusion half of the chain on a rendered random scene
// (fusion_scene.hpp: Lambertian background with attenuation and noise, laser centres of a
// rotating plane with centre noise): depth against the truth, the attenuation loop's effect,
// and the counting of centres without a plane.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "fusion_scene.hpp"
#include "ridgeline/host/sweep_fusion.hpp"

namespace sweep_fusion_test {

using namespace ridgeline;

struct run_result {
  double rms_mm = 0.0, rms_ps_mm = 0.0;
  int count = 0;
  host::sweep_fusion_result r;
};

run_result run(const fusion_scene::scene& sc, const photometric::light_set& lights, const std::vector<std::uint8_t>& bg,
               const std::vector<host::laser_centre>& centres, const std::vector<sweep::frame_plane>& planes,
               int iterations) {
  host::sweep_fusion_config cfg;
  cfg.attenuation_iterations = iterations;
  std::unique_ptr<host::sweep_fusion> chain;
  REQUIRE(host::sweep_fusion::create(sc.cam, lights, sc.w, sc.h, 8, cfg, chain).ok());
  run_result out;
  REQUIRE(chain->run(rgb_view<std::uint8_t>(bg.data(), sc.w, sc.h, 3 * sc.w), centres, planes, out.r).ok());
  double s = 0.0, sp = 0.0;
  for (std::size_t i = 0; i < out.r.depth_mm.size(); ++i) {
    if (!std::isfinite(out.r.depth_mm[i]) || !std::isfinite(sc.z_mm[i])) continue;
    s += (out.r.depth_mm[i] - sc.z_mm[i]) * (out.r.depth_mm[i] - sc.z_mm[i]);
    sp += (out.r.photometric_depth_mm[i] - sc.z_mm[i]) * (out.r.photometric_depth_mm[i] - sc.z_mm[i]);
    ++out.count;
  }
  out.rms_mm = std::sqrt(s / out.count);
  out.rms_ps_mm = std::sqrt(sp / out.count);
  return out;
}

TEST_CASE("the fusion chain on rendered scenes: metric depth, and the attenuation loop helps in water") {
  sim::rng g(1541);
  for (int trial = 0; trial < 2; ++trial) {
    const fusion_scene::scene sc = fusion_scene::random_scene(g, 160, 120);
    const photometric::light_set lights = fusion_scene::random_lights(g, sc.dist_mm, g.uniform(0.002, 0.004));
    const std::vector<std::uint8_t> bg = fusion_scene::render_background(sc, lights, g, 0.3);
    const int frames = 24;
    const double baseline = g.uniform(80.0, 150.0);
    std::vector<sweep::frame_plane> planes;
    std::vector<host::laser_centre> centres;
    for (int f = 0; f < frames; ++f) {
      planes.push_back(fusion_scene::laser_plane(sc, f, frames, baseline));
      planes.back().frame = 100 + f;  // frame numbers need not start at 0
      for (int v = 0; v < sc.h; ++v) {
        const double x = fusion_scene::laser_centre_px(sc, planes.back(), v);
        if (std::isfinite(x)) centres.push_back(host::laser_centre{100 + f, v, static_cast<float>(x + 0.05 * g.normal())});
      }
    }
    // A centre of a frame without a plane is counted and left out.
    centres.push_back(host::laser_centre{7, 3, 50.0f});
    const run_result once = run(sc, lights, bg, centres, planes, 0);
    const run_result looped = run(sc, lights, bg, centres, planes, 2);
    MESSAGE("trial " << trial << ": fused RMS " << once.rms_mm << " mm without the loop, " << looped.rms_mm
                     << " mm with 2 passes (photometric only " << once.rms_ps_mm << " -> " << looped.rms_ps_mm
                     << " mm) over " << looped.count << " px; pass changes " << looped.r.pass_change_mm[0] << ", "
                     << looped.r.pass_change_mm[1] << " mm");
    CHECK(looped.r.centres_without_plane == 1);
    CHECK(looped.r.points.size() + 1 == centres.size());
    CHECK(looped.count > sc.w * sc.h * 7 / 10);
    CHECK(looped.rms_mm < 0.5);
    CHECK(looped.rms_mm <= once.rms_mm * 1.01);
    CHECK(looped.rms_ps_mm < once.rms_ps_mm);
    REQUIRE(looped.r.pass_change_mm.size() == 2);
    CHECK(looped.r.pass_change_mm[1] < looped.r.pass_change_mm[0]);
  }
}

TEST_CASE("the fusion chain rejects a background of another size and lights it cannot invert") {
  sim::rng g(1542);
  const fusion_scene::scene sc = fusion_scene::random_scene(g, 40, 30);
  photometric::light_set lights = fusion_scene::random_lights(g, sc.dist_mm, 0.0);
  std::unique_ptr<host::sweep_fusion> chain;
  REQUIRE(host::sweep_fusion::create(sc.cam, lights, sc.w, sc.h, 8, host::sweep_fusion_config{}, chain).ok());
  std::vector<std::uint8_t> small(3 * 20 * 30, 0);
  host::sweep_fusion_result r;
  CHECK(chain->run(rgb_view<std::uint8_t>(small.data(), 20, 30, 60), {}, {}, r).code == status::invalid_argument);
  for (int k = 0; k < 3; ++k) {  // every light from the same direction: no inverse
    lights.lights[k].direction[0] = 0.0f;
    lights.lights[k].direction[1] = 0.0f;
    lights.lights[k].direction[2] = -1.0f;
  }
  CHECK_FALSE(host::sweep_fusion::create(sc.cam, lights, sc.w, sc.h, 8, host::sweep_fusion_config{}, chain).ok());
}

}  // namespace sweep_fusion_test
