// Multispectral photometric stereo (photometric/normals.hpp, attenuation.hpp; seed section 3.2)
// on the laser-sweep simulator's scenes (sim/sweep_scene.hpp, sweep_render.hpp): the error of
// the fixed-point normals against the simulator's truth where all three lights reach the
// surface, the coverage there, and the time per image.
//
//   bench_photometric [--quick] [--json FILE]
//
// Scenes: default_sweep_scene (1024 x 768, the shell: a ribbed dome on a tilted floor, D = 400
// mm, clear sea water) and its second object (steps: a box and a cylinder on a wavy floor,
// depth discontinuities and cast shadows), each at 8 bits and at 16 bits (12 significant bits,
// the simulator's "16-bit": the same light and noise scaled by 4095 / 255). One laser-off frame
// with the simulator's noise (read noise 0.8 DN and shot noise at 8 bits). --quick: the
// compact 320 x 240 scenes.
//
// Attenuation correction: none (every pixel taken at the working distance), plane (the range
// of each pixel's ray to the plane Z = D, as `ridgeline photometric --calib`), truth (the
// simulator's range per pixel: what the fusion's loop converges to with an exact depth).
//
// mean: 1x1, every pixel solved from its own samples (solve_normals); 3x3, from the mean light
// signals of its 3 x 3 neighbours that pass the saturation and shadow tests (solve_normals
// with a normal_smoothing): the simulator's noise (about 1.5-2 DN on 60-120 DN at 8 bits) is
// what dominates the 1x1 error.
//
// truth mask: pixels whose ray meets the surface and that all three lights reach (the
// simulator's light mask 7). error: angle between the solved and the true normal over the truth
// mask's pixels that the solver kept (median and 95th percentile, degrees). coverage: the share
// of the truth mask the solver kept. outside: solved pixels outside the truth mask (a light
// shadowed or grazing, or no surface), as a share of all solved pixels. Goals (issue 15): median
// <= 2 degrees, 95th percentile <= 6 degrees. Time: the fixed-point path per image
// (solve_normals / solve_normals_attenuated), the best of repeated runs of the thread's CPU
// time, one core.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <time.h>

#include "../common/report.hpp"
#include "ridgeline/photometric/attenuation.hpp"
#include "ridgeline/photometric/normals.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"

using namespace ridgeline;
using namespace ridgeline::photometric;

namespace {

enum class correction { none, plane, truth };

const char* name_of(correction c) {
  switch (c) {
    case correction::none: return "none";
    case correction::plane: return "plane";
    case correction::truth: return "truth";
  }
  return "?";
}

struct result_row {
  std::string scene;
  int bits = 8;
  correction corr = correction::none;
  bool smooth = false;
  double median_deg = 0.0, p95_deg = 0.0, coverage = 0.0, outside = 0.0, ms = 0.0;
  long truth_px = 0;
};

// The thread's CPU time (the machine this ran on was shared: wall time would count the others).
double thread_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

template <typename F>
double best_ms(F&& f, int runs) {
  double best = 1e30;
  for (int r = 0; r < runs; ++r) {
    const double t0 = thread_ms();
    f();
    best = std::min(best, thread_ms() - t0);
  }
  return best;
}

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return NAN;
  const std::size_t k = static_cast<std::size_t>(std::floor(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

template <typename Pixel>
bool run_scene(const char* scene_name, const sim::sweep_scene& s, int runs, std::vector<result_row>& rows) {
  const std::int32_t W = s.camera.width_px, H = s.camera.height_px;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> render(n);
  std::vector<sim::sweep_truth_pixel> truth(n);
  const sim::sweep_static st{render.data(), truth.data(), n};
  if (sim::precompute_sweep(s, st) != status::ok) {
    std::fprintf(stderr, "bench_photometric: %s: precompute failed\n", scene_name);
    return false;
  }
  std::vector<Pixel> img(n * 3);
  const mutable_rgb_view<Pixel> out{img.data(), W, H, 3 * W, s.camera.bit_depth};
  sim::sweep_frame_options opt;
  opt.laser_on = false;
  if (sim::render_sweep_frame(s, st, 0, opt, out) != status::ok) {
    std::fprintf(stderr, "bench_photometric: %s: render failed\n", scene_name);
    return false;
  }
  const result<normal_setup> setup = normal_setup::create(s.lights, s.camera.bit_depth);
  if (!setup) {
    std::fprintf(stderr, "bench_photometric: %s: set-up failed: %s\n", scene_name, to_string(setup.error()));
    return false;
  }
  // Range maps: the working-distance plane (from the camera model) and the truth.
  std::vector<float> ray_norm(n);
  std::vector<std::uint16_t> plane_q4(n), truth_q4(n);
  if (fill_ray_norms(s.camera.intrinsics, W, H, ray_norm.data(), W) != status::ok ||
      fill_working_plane_ranges(ray_norm.data(), W, s.lights.working_distance_mm, W, H, plane_q4.data(), W) !=
          status::ok)
    return false;
  double r_min = 1e9, r_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    truth_q4[i] = range_q4_from_mm(truth[i].range_mm);
    for (const std::uint16_t r : {plane_q4[i], truth_q4[i]})
      if (r != 0) {
        r_min = std::min(r_min, r / 16.0);
        r_max = std::max(r_max, r / 16.0);
      }
  }
  const result<attenuation_lut<256>> lut = attenuation_lut<256>::create(s.lights, r_min, r_max);
  if (!lut) return false;

  std::vector<normal_q14> normals(n);
  std::vector<std::uint8_t> mask(n);
  const normal_map map{normals.data(), nullptr, mask.data(), W, H, W};
  const rgb_view<Pixel> view(img.data(), W, H, 3 * W, s.camera.bit_depth);
  std::vector<std::int32_t> sm_signal(static_cast<std::size_t>(9) * static_cast<std::size_t>(W));
  std::vector<std::uint8_t> sm_mask(static_cast<std::size_t>(3) * static_cast<std::size_t>(W));
  const normal_smoothing sm{sm_signal.data(), sm_mask.data(), W};
  for (const bool smooth : {false, true})
  for (const correction c : {correction::none, correction::plane, correction::truth}) {
    const image_view<std::uint16_t> ranges(c == correction::plane ? plane_q4.data() : truth_q4.data(), W, H, W, 16);
    status rc = status::ok;
    const double ms = best_ms(
        [&] {
          if (smooth)
            rc = c == correction::none ? solve_normals(*setup, view, map, sm)
                                       : solve_normals_attenuated(*setup, *lut, view, ranges, map, sm);
          else
            rc = c == correction::none ? solve_normals(*setup, view, map)
                                       : solve_normals_attenuated(*setup, *lut, view, ranges, map);
        },
        runs);
    if (rc != status::ok) return false;
    std::vector<double> err;
    long truth_px = 0, kept = 0, solved = 0, outside = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const bool in_truth = (truth[i].flags & sim::sweep_hit) != 0 && truth[i].light_mask() == 7u;
      const bool ok = mask[i] == 0;
      solved += ok ? 1 : 0;
      if (!in_truth) {
        outside += ok ? 1 : 0;
        continue;
      }
      ++truth_px;
      if (!ok) continue;
      ++kept;
      const double a[3] = {normals[i].x / 16384.0, normals[i].y / 16384.0, normals[i].z / 16384.0};
      const double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
      const double dot = (a[0] * truth[i].normal[0] + a[1] * truth[i].normal[1] + a[2] * truth[i].normal[2]) / la;
      err.push_back(std::acos(std::max(-1.0, std::min(1.0, dot))) * 180.0 / 3.141592653589793);
    }
    result_row r;
    r.scene = scene_name;
    r.bits = s.camera.bit_depth;
    r.corr = c;
    r.smooth = smooth;
    r.truth_px = truth_px;
    r.median_deg = percentile(err, 0.5);
    r.p95_deg = percentile(err, 0.95);
    r.coverage = truth_px > 0 ? static_cast<double>(kept) / static_cast<double>(truth_px) : 0.0;
    r.outside = solved > 0 ? static_cast<double>(outside) / static_cast<double>(solved) : 0.0;
    r.ms = ms;
    rows.push_back(r);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options o = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!o.ok) return 2;
  const int runs = o.quick ? 2 : 9;
  std::vector<result_row> rows;
  struct scene_case {
    const char* name;
    sim::sweep_object_kind kind;
  };
  const scene_case cases[] = {{"shell", sim::sweep_object_kind::shell}, {"steps", sim::sweep_object_kind::steps}};
  bool ok = true;
  for (const scene_case& c : cases)
    for (const int bits : {8, 12}) {
      const sim::sweep_scene s = o.quick ? sim::compact_sweep_scene(c.kind, bits) : sim::default_sweep_scene(c.kind, bits);
      ok = (bits == 8 ? run_scene<std::uint8_t>(c.name, s, runs, rows) : run_scene<std::uint16_t>(c.name, s, runs, rows)) && ok;
    }
  if (!ok) return 1;

  const sim::sweep_scene ref = o.quick ? sim::compact_sweep_scene() : sim::default_sweep_scene();
  std::printf("Photometric normals (fixed point) on the sweep simulator's scenes, %d x %d, one laser-off frame\n",
              ref.camera.width_px, ref.camera.height_px);
  std::printf("%-6s %5s %-6s %-6s %10s %10s %10s %9s %9s %9s\n", "scene", "bits", "atten", "mean", "truth px", "median deg",
              "p95 deg", "coverage", "outside", "ms/image");
  for (const result_row& r : rows)
    std::printf("%-6s %5d %-6s %-6s %10ld %10.3f %10.3f %8.1f%% %8.2f%% %9.2f\n", r.scene.c_str(), r.bits, name_of(r.corr),
                r.smooth ? "3x3" : "1x1", r.truth_px, r.median_deg, r.p95_deg, 100.0 * r.coverage, 100.0 * r.outside, r.ms);
  std::printf("goals: median <= 2 deg, 95th percentile <= 6 deg where all three lights reach the surface\n");

  if (!o.json_path.empty()) {
    bench::json_rows j;
    for (const result_row& r : rows) {
      j.begin_row();
      j.add("scene", r.scene);
      j.add("bit_depth", static_cast<long long>(r.bits));
      j.add("attenuation", name_of(r.corr));
      j.add("mean", r.smooth ? "3x3" : "1x1");
      j.add("truth_px", static_cast<long long>(r.truth_px));
      j.add("median_deg", r.median_deg);
      j.add("p95_deg", r.p95_deg);
      j.add("coverage", r.coverage);
      j.add("outside", r.outside);
      j.add("ms_per_image", r.ms);
    }
    if (!j.write(o.json_path, "photometric", {{"width_px", std::to_string(ref.camera.width_px)},
                                              {"height_px", std::to_string(ref.camera.height_px)},
                                              {"quick", o.quick ? "true" : "false"}}))
      return 1;
  }
  return 0;
}
