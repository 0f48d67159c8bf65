// The laser sweep with multispectral photometric stereo in a few calls (issue 15): simulate a
// small sweep (sim/sweep_scene.hpp, sim/sweep_render.hpp), separate the laser from the scene and
// extract its centres (host/sweep_separation.hpp), then triangulate, solve the normals,
// integrate and fuse (host/sweep_fusion.hpp), and compare the fused depth with the truth.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "ridgeline/host/sweep_fusion.hpp"
#include "ridgeline/host/sweep_separation.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"

int main() {
  using namespace ridgeline;
  // 1. A scene: 320 x 240 camera, a shell at 400 mm in sea water, 16 laser frames.
  const sim::sweep_scene scene = sim::compact_sweep_scene(sim::sweep_object_kind::shell);
  const std::int32_t w = scene.camera.width_px, h = scene.camera.height_px;
  const std::size_t n = sim::sweep_pixels_needed(scene);
  std::vector<sim::sweep_render_pixel> render(n);
  std::vector<sim::sweep_truth_pixel> truth(n);
  const sim::sweep_static st{render.data(), truth.data(), n};
  if (sim::precompute_sweep(scene, st) != status::ok) return 1;
  std::vector<std::vector<std::uint8_t>> frames;
  std::vector<rgb_view<std::uint8_t>> views;
  std::vector<std::int32_t> numbers;
  std::vector<sweep::frame_plane> planes;  // in a real sensor: the laser planes file
  for (std::int32_t f = 0; f < scene.laser.frame_count; ++f) {
    frames.emplace_back(3 * n);
    const mutable_rgb_view<std::uint8_t> out{frames.back().data(), w, h, 3 * w, 8};
    if (sim::render_sweep_frame(scene, st, f, sim::sweep_frame_options{}, out) != status::ok) return 1;
    planes.push_back(sim::sweep_plane(scene, f));
    numbers.push_back(f);
  }
  for (const auto& f : frames) views.emplace_back(f.data(), w, h, 3 * w);

  // 2. Separation and extraction: laser centres per frame and row, the restored background. The
  // laser-only image is weighted by the laser's colour; it has no background, so the
  // extractor's gradient threshold can be low.
  sweep::keyframe_config kc;
  if (sweep::weights_for_colour(scene.laser.gain[0], scene.laser.gain[1], scene.laser.gain[2], kc.weights) != status::ok)
    return 1;
  extractor_config ec;
  ec.gradient_threshold_dn = 4;
  host::sweep_separation_result<std::uint8_t> sep;
  if (io::outcome o = host::separate_sweep(views, numbers, kc, ec, sep); !o.ok()) {
    std::fprintf(stderr, "separation: %s\n", o.error.c_str());
    return 1;
  }

  // 3. The fusion: made once per camera and lights, run per sweep.
  std::unique_ptr<host::sweep_fusion> chain;
  if (io::outcome o = host::sweep_fusion::create(scene.camera.intrinsics, scene.lights, w, h, 8, {}, chain); !o.ok()) {
    std::fprintf(stderr, "set-up: %s\n", o.error.c_str());
    return 1;
  }
  host::sweep_fusion_result r;
  if (io::outcome o = chain->run(rgb_view<std::uint8_t>(sep.background.data(), w, h, 3 * w), sep.centres, planes, r);
      !o.ok()) {
    std::fprintf(stderr, "fusion: %s\n", o.error.c_str());
    return 1;
  }

  // 4. The depth error against the simulator's truth.
  double s2 = 0.0;
  long known = 0, with_truth = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isfinite(truth[i].depth_mm)) ++with_truth;
    if (!std::isfinite(r.depth_mm[i]) || !std::isfinite(truth[i].depth_mm)) continue;
    s2 += (r.depth_mm[i] - truth[i].depth_mm) * (r.depth_mm[i] - truth[i].depth_mm);
    ++known;
  }
  std::printf("%zu laser centres, %d laser points used, %d normals\n", sep.centres.size(), r.report.points_used,
              r.normal_pixels);
  std::printf("fused depth: %ld of %ld pixels, RMS %.4f mm against the truth (fusion %.0f ms)\n", known, with_truth,
              std::sqrt(s2 / static_cast<double>(known > 0 ? known : 1)), r.timing.total_ms);
  return known > 0 ? 0 : 1;
}
