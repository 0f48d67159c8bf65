// bench_fusion: the whole laser-sweep chain on the simulator (issue 15 goals "Fused depth" and
// the whole-fusion part of "Speed"): separation + extraction per frame, triangulation with
// each frame's plane, normals from the averaged restored background, their integration, the
// fusion with the laser points and the attenuation loop (host/sweep_separation.hpp,
// host/sweep_fusion.hpp; seed sections 3.2-3.4).
//
//   bench_fusion [--quick] [--json FILE] [--section chain|methods]
//
// Scenes: the simulator's default (1024 x 768, f = 1500 px, shell at 400 mm, 48 frames) and its
// second (the "steps" object: walls, cast shadows, laser occlusion); --quick: the compact
// 320 x 240 versions with 16 frames. Depth RMS against the truth (mm) on the pixels the fused map
// reports, coverage (% of the pixels with truth that it reports), the laser-only and
// photometric-only maps' RMS on the same pixels, the time of each stage and of the whole fusion
// (one core: everything runs on this thread). Goals: RMS <= 0.1 mm on >= 90 % of the pixels; the
// whole 48-frame fusion (everything after separation and extraction) <= 1 s.
// Section "methods": the fusion's choices measured on the default scene (smoothing along the
// lines, attenuation passes, hole weight) and on the steps scene (the regions: erosion, the
// laser's step cut, the margin at cuts). The chain section also prints, per scene, the regions
// and the share of the squared error held by the pixels next to a discontinuity (within 3 px
// of a pixel without a normal).
#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/host/sweep_fusion.hpp"
#include "ridgeline/host/sweep_separation.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"

namespace {

using namespace ridgeline;

struct sweep_data {
  sim::sweep_scene scene;
  std::vector<sim::sweep_truth_pixel> truth;
  std::vector<std::vector<std::uint8_t>> frames;
  std::vector<sweep::frame_plane> planes;
  double render_ms = 0.0;
};

bool simulate(const sim::sweep_scene& s, sweep_data& d) {
  const auto t0 = std::chrono::steady_clock::now();
  d.scene = s;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> render(n);
  d.truth.assign(n, sim::sweep_truth_pixel{});
  const sim::sweep_static st{render.data(), d.truth.data(), n};
  if (sim::precompute_sweep(s, st) != status::ok) return false;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  for (std::int32_t f = 0; f < s.laser.frame_count; ++f) {
    std::vector<std::uint8_t> img(3 * n);
    const mutable_rgb_view<std::uint8_t> out{img.data(), w, h, 3 * w, s.camera.bit_depth};
    sim::sweep_frame_options o;
    o.seed = 15;
    if (sim::render_sweep_frame(s, st, f, o, out) != status::ok) return false;
    d.frames.push_back(std::move(img));
    d.planes.push_back(sim::sweep_plane(s, f));
  }
  d.render_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

struct chain_figures {
  double rms_mm = 0, rms_laser_mm = 0, rms_ps_mm = 0, coverage_pct = 0, swept_coverage_pct = 0;
  double separate_ms_per_frame = 0, triangulate_ms = 0, normals_ms = 0, integrate_ms = 0, fuse_ms = 0,
         fusion_total_ms = 0, setup_ms = 0;
  int centres = 0, points = 0, outliers = 0, normal_pixels = 0;
  std::vector<double> pass_change_mm;
  std::vector<int> cg_iterations;
  double near_pct_px = 0, near_pct_error = 0;  // pixels within 3 px of a pixel without a normal
  int regions = 0, regions_unanchored = 0, pixels_unanchored = 0, pixels_at_cuts = 0;
  bool ok = false;
};

std::string fixed1(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

double rms_on(const std::vector<float>& est, const std::vector<float>& mask, const std::vector<sim::sweep_truth_pixel>& t) {
  double s = 0;
  long c = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    if (!std::isfinite(mask[i]) || !std::isfinite(t[i].depth_mm) || !std::isfinite(est[i])) continue;
    s += (est[i] - t[i].depth_mm) * (est[i] - t[i].depth_mm);
    ++c;
  }
  return c ? std::sqrt(s / static_cast<double>(c)) : NAN;
}

chain_figures run_chain(const sweep_data& d, const host::sweep_fusion_config& cfg) {
  chain_figures f;
  const sim::sweep_scene& s = d.scene;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  std::vector<rgb_view<std::uint8_t>> views;
  std::vector<std::int32_t> numbers;
  for (std::size_t k = 0; k < d.frames.size(); ++k) {
    views.emplace_back(d.frames[k].data(), w, h, 3 * w, s.camera.bit_depth);
    numbers.push_back(static_cast<std::int32_t>(k));
  }
  sweep::keyframe_config kc;
  if (sweep::weights_for_colour(s.laser.gain[0], s.laser.gain[1], s.laser.gain[2], kc.weights) != status::ok) return f;
  extractor_config ec;
  ec.gradient_threshold_dn = 4;  // the separated image has no background
  host::sweep_separation_result<std::uint8_t> sep;
  const io::outcome so = host::separate_sweep(views, numbers, kc, ec, sep);
  if (!so.ok()) {
    std::fprintf(stderr, "separation: %s\n", so.error.c_str());
    return f;
  }
  f.separate_ms_per_frame = sep.per_frame_ms;
  f.centres = static_cast<int>(sep.centres.size());
  const std::clock_t t0 = std::clock();
  std::unique_ptr<host::sweep_fusion> chain;
  const io::outcome co = host::sweep_fusion::create(s.camera.intrinsics, s.lights, w, h, s.camera.bit_depth, cfg, chain);
  if (!co.ok()) {
    std::fprintf(stderr, "set-up: %s\n", co.error.c_str());
    return f;
  }
  f.setup_ms = 1000.0 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC;
  host::sweep_fusion_result r;
  const io::outcome ro = chain->run(rgb_view<std::uint8_t>(sep.background.data(), w, h, 3 * w, s.camera.bit_depth),
                                    sep.centres, d.planes, r);
  if (!ro.ok()) {
    std::fprintf(stderr, "fusion: %s\n", ro.error.c_str());
    return f;
  }
  long truth_px = 0, covered = 0;
  for (std::size_t i = 0; i < r.depth_mm.size(); ++i) {
    if (!std::isfinite(d.truth[i].depth_mm)) continue;
    ++truth_px;
    if (std::isfinite(r.depth_mm[i])) ++covered;
  }
  f.coverage_pct = truth_px ? 100.0 * static_cast<double>(covered) / static_cast<double>(truth_px) : 0.0;
  // The swept part: pixels with truth between the first and the last laser centre of their row.
  std::vector<float> lo(static_cast<std::size_t>(h), 1e9f), hi(static_cast<std::size_t>(h), -1e9f);
  for (const host::laser_centre& c : sep.centres) {
    lo[static_cast<std::size_t>(c.row)] = std::min(lo[static_cast<std::size_t>(c.row)], c.x_px);
    hi[static_cast<std::size_t>(c.row)] = std::max(hi[static_cast<std::size_t>(c.row)], c.x_px);
  }
  long swept = 0, swept_covered = 0;
  for (std::int32_t v = 0; v < h; ++v)
    for (std::int32_t u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (!std::isfinite(d.truth[i].depth_mm) || u < lo[static_cast<std::size_t>(v)] || u > hi[static_cast<std::size_t>(v)]) continue;
      ++swept;
      if (std::isfinite(r.depth_mm[i])) ++swept_covered;
    }
  f.swept_coverage_pct = swept ? 100.0 * static_cast<double>(swept_covered) / static_cast<double>(swept) : 0.0;
  {
    // The error next to the discontinuities: the pixels within 3 px of a pixel without a normal.
    std::vector<std::uint8_t> kn(r.depth_mm.size());
    for (std::size_t i = 0; i < kn.size(); ++i) kn[i] = std::isfinite(r.normals_xyz[3 * i]);
    double near = 0, far = 0;
    long nn = 0;
    for (std::int32_t v = 0; v < h; ++v)
      for (std::int32_t u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (!std::isfinite(r.depth_mm[i]) || !std::isfinite(d.truth[i].depth_mm)) continue;
        bool nb = false;
        for (int dv = -3; dv <= 3 && !nb; ++dv)
          for (int du = -3; du <= 3; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
            if (!kn[static_cast<std::size_t>(vv) * static_cast<std::size_t>(w) + static_cast<std::size_t>(uu)]) {
              nb = true;
              break;
            }
          }
        const double e = r.depth_mm[i] - d.truth[i].depth_mm;
        if (nb) {
          near += e * e;
          ++nn;
        } else {
          far += e * e;
        }
      }
    f.near_pct_px = covered ? 100.0 * static_cast<double>(nn) / static_cast<double>(covered) : 0.0;
    f.near_pct_error = near + far > 0.0 ? 100.0 * near / (near + far) : 0.0;
    f.regions = r.report.regions;
    f.regions_unanchored = r.report.regions_unanchored;
    f.pixels_unanchored = r.report.pixels_unanchored;
    f.pixels_at_cuts = r.report.pixels_at_cuts;
  }
  f.rms_mm = rms_on(r.depth_mm, r.depth_mm, d.truth);
  f.rms_laser_mm = rms_on(r.laser_depth_mm, r.depth_mm, d.truth);
  f.rms_ps_mm = rms_on(r.photometric_depth_mm, r.depth_mm, d.truth);
  f.triangulate_ms = r.timing.triangulate_ms;
  f.normals_ms = r.timing.normals_ms;
  f.integrate_ms = r.timing.integrate_ms;
  f.fuse_ms = r.timing.fuse_ms;
  f.fusion_total_ms = r.timing.total_ms;
  f.points = static_cast<int>(r.report.points_used);
  f.outliers = r.report.points_outliers;
  f.normal_pixels = r.normal_pixels;
  f.pass_change_mm = r.pass_change_mm;
  f.cg_iterations = r.cg_iterations;
  f.ok = true;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE] [--section chain|methods]");
  if (!opt.ok) return 2;
  struct scene_case {
    const char* name;
    sim::sweep_scene scene;
  };
  std::vector<scene_case> scenes;
  if (opt.quick) {
    scenes = {{"compact shell", sim::compact_sweep_scene(sim::sweep_object_kind::shell)},
              {"compact steps", sim::compact_sweep_scene(sim::sweep_object_kind::steps)}};
  } else {
    scenes = {{"default shell", sim::default_sweep_scene(sim::sweep_object_kind::shell)},
              {"default steps", sim::default_sweep_scene(sim::sweep_object_kind::steps)}};
  }
  bench::json_rows json;
  std::vector<sweep_data> data(scenes.size());
  for (std::size_t k = 0; k < scenes.size(); ++k)
    if (!simulate(scenes[k].scene, data[k])) {
      std::fprintf(stderr, "cannot simulate %s\n", scenes[k].name);
      return 1;
    }
  bool all_ok = true;
  if (opt.runs("chain")) {
    std::printf("bench_fusion: the whole chain on the simulator (one core)\n\n");
    std::printf("%-14s %9s %7s %7s %7s %9s %9s %9s | %8s %7s %7s %7s %7s %8s %6s\n", "scene", "size", "frames", "cover%", "swept%",
                "RMS mm", "laser mm", "photo mm", "sep+ex", "triang", "normals", "integr", "fuse", "fusion", "goal");
    std::vector<std::string> notes;
    for (std::size_t k = 0; k < scenes.size(); ++k) {
      const sweep_data& d = data[k];
      const chain_figures f = run_chain(d, host::sweep_fusion_config{});
      if (!f.ok) {
        all_ok = false;
        continue;
      }
      const bool goal = f.rms_mm <= 0.1 && f.coverage_pct >= 90.0 && f.fusion_total_ms <= 1000.0;
      const std::string size = std::to_string(d.scene.camera.width_px) + "x" + std::to_string(d.scene.camera.height_px);
      std::printf("%-14s %9s %7d %7.1f %7.1f %9.4f %9.4f %9.4f | %6.2fms %5.1fms %5.0fms %5.0fms %5.0fms %6.0fms %6s\n",
                  scenes[k].name, size.c_str(), d.scene.laser.frame_count, f.coverage_pct, f.swept_coverage_pct, f.rms_mm, f.rms_laser_mm,
                  f.rms_ps_mm, f.separate_ms_per_frame, f.triangulate_ms, f.normals_ms, f.integrate_ms, f.fuse_ms,
                  f.fusion_total_ms, goal ? "met" : "NOT met");
      json.begin_row();
      json.add("section", "chain");
      json.add("scene", scenes[k].name);
      json.add("width_px", static_cast<long long>(d.scene.camera.width_px));
      json.add("height_px", static_cast<long long>(d.scene.camera.height_px));
      json.add("frames", static_cast<long long>(d.scene.laser.frame_count));
      json.add("coverage_percent", f.coverage_pct);
      json.add("swept_coverage_percent", f.swept_coverage_pct);
      json.add("rms_mm", f.rms_mm);
      json.add("laser_only_rms_mm", f.rms_laser_mm);
      json.add("photometric_only_rms_mm", f.rms_ps_mm);
      json.add("separate_extract_ms_per_frame", f.separate_ms_per_frame);
      json.add("triangulate_ms", f.triangulate_ms);
      json.add("normals_ms", f.normals_ms);
      json.add("integrate_ms", f.integrate_ms);
      json.add("fuse_ms", f.fuse_ms);
      json.add("fusion_total_ms", f.fusion_total_ms);
      json.add("setup_ms", f.setup_ms);
      json.add("centres", static_cast<long long>(f.centres));
      json.add("points_used", static_cast<long long>(f.points));
      json.add("outliers", static_cast<long long>(f.outliers));
      json.add("regions", static_cast<long long>(f.regions));
      json.add("regions_unanchored", static_cast<long long>(f.regions_unanchored));
      json.add("pixels_unanchored", static_cast<long long>(f.pixels_unanchored));
      json.add("pixels_at_cuts", static_cast<long long>(f.pixels_at_cuts));
      json.add("near_discontinuity_percent_of_pixels", f.near_pct_px);
      json.add("near_discontinuity_percent_of_squared_error", f.near_pct_error);
      json.add("goal_met", goal);
      notes.push_back(std::string("  ") + scenes[k].name + ": " + std::to_string(f.regions) + " regions (" +
                      std::to_string(f.regions_unanchored) + " without a laser point: " + std::to_string(f.pixels_unanchored) +
                      " px left unknown), " + std::to_string(f.pixels_at_cuts) + " px left unknown at cuts; the pixels within 3 px of a pixel without a normal are " +
                      fixed1(f.near_pct_px) + " % of the fused pixels and hold " + fixed1(f.near_pct_error) +
                      " % of the squared error");
    }
    for (const std::string& n : notes) std::printf("%s\n", n.c_str());
    std::printf("\n(sep+ex: separation + extraction per frame; fusion: triangulation, normals, integration and\n"
                "fusion with the attenuation passes, the whole 48-frame fusion; set-up per camera not included)\n");
  }
  if (opt.runs("methods")) {
    const sweep_data& d = data[0];
    std::printf("\nmethods on %s: RMS mm / coverage %% / swept coverage %% / fusion ms\n", scenes[0].name);
    struct variant {
      const char* name;
      host::sweep_fusion_config cfg;
    };
    std::vector<variant> vs;
    auto add = [&](const char* name, auto edit) {
      host::sweep_fusion_config c;
      edit(c);
      vs.push_back({name, c});
    };
    add("default (32 rows, 24 px, 1 pass, 10 CG, 400 px)", [](host::sweep_fusion_config&) {});
    add("no field smoothing", [](host::sweep_fusion_config& c) { c.fusion.field_smoothing_px = 0; });
    add("field smoothing 48 px", [](host::sweep_fusion_config& c) { c.fusion.field_smoothing_px = 48; });
    add("field smoothing 96 px", [](host::sweep_fusion_config& c) { c.fusion.field_smoothing_px = 96; });
    add("no line smoothing", [](host::sweep_fusion_config& c) { c.fusion.line_smoothing_rows = 0; });
    add("smooth 8 rows", [](host::sweep_fusion_config& c) { c.fusion.line_smoothing_rows = 8; });
    add("smooth 16 rows", [](host::sweep_fusion_config& c) { c.fusion.line_smoothing_rows = 16; });
    add("smooth 64 rows", [](host::sweep_fusion_config& c) { c.fusion.line_smoothing_rows = 64; });
    add("attenuation passes 0", [](host::sweep_fusion_config& c) { c.attenuation_iterations = 0; });
    add("attenuation passes 2", [](host::sweep_fusion_config& c) { c.attenuation_iterations = 2; });
    add("attenuation passes 3", [](host::sweep_fusion_config& c) { c.attenuation_iterations = 3; });
    add("extrapolate 16 px beyond the lines", [](host::sweep_fusion_config& c) { c.fusion.limits.max_extrapolation_px = 16.0f; });
    add("CG steps at most 40", [](host::sweep_fusion_config& c) { c.poisson.max_iterations = 40; });
    add("hole weight 0.01", [](host::sweep_fusion_config& c) { c.poisson.hole_weight = 0.01; });
    add("hole weight 0.1", [](host::sweep_fusion_config& c) { c.poisson.hole_weight = 0.1; });
    add("plain Frankot-Chellappa (hole weight 1)", [](host::sweep_fusion_config& c) { c.poisson.hole_weight = 1.0; });
    for (const variant& v : vs) {
      const chain_figures f = run_chain(d, v.cfg);
      if (!f.ok) {
        all_ok = false;
        continue;
      }
      std::string changes;
      for (double c : f.pass_change_mm) changes += " " + std::to_string(c);
      std::string cg;
      for (int c : f.cg_iterations) cg += " " + std::to_string(c);
      std::printf("  %-40s %8.4f %6.1f %6.1f %7.0f  photometric-only %.4f, CG steps%s, pass changes (mm):%s\n", v.name, f.rms_mm,
                  f.coverage_pct, f.swept_coverage_pct, f.fusion_total_ms, f.rms_ps_mm, cg.c_str(), changes.c_str());
      json.begin_row();
      json.add("section", "methods");
      json.add("scene", scenes[0].name);
      json.add("variant", v.name);
      json.add("rms_mm", f.rms_mm);
      json.add("coverage_percent", f.coverage_pct);
      json.add("photometric_only_rms_mm", f.rms_ps_mm);
      json.add("fusion_total_ms", f.fusion_total_ms);
    }
  }
  if (opt.runs("methods") && data.size() > 1) {
    const sweep_data& d = data[1];
    std::printf("\nmethods on %s: RMS mm / coverage %% / swept coverage %% / fusion ms\n", scenes[1].name);
    struct variant {
      const char* name;
      host::sweep_fusion_config cfg;
    };
    std::vector<variant> vs;
    auto add = [&](const char* name, auto edit) {
      host::sweep_fusion_config c;
      edit(c);
      vs.push_back({name, c});
    };
    add("default (regions, erosion 2 px, laser steps 0.004, margin 4 px)", [](host::sweep_fusion_config&) {});
    add("one region (the fusion before the split)", [](host::sweep_fusion_config& c) { c.fusion.split_regions = false; });
    add("regions from the normals only (no laser steps)", [](host::sweep_fusion_config& c) { c.fusion.step_log_depth = 0.0; });
    add("no erosion", [](host::sweep_fusion_config& c) { c.fusion.region_erosion_px = 0; });
    add("erosion 8 px", [](host::sweep_fusion_config& c) { c.fusion.region_erosion_px = 8; });
    add("erosion 15 px", [](host::sweep_fusion_config& c) { c.fusion.region_erosion_px = 15; });
    add("cut margin 0 px", [](host::sweep_fusion_config& c) { c.fusion.cut_margin_px = 0; });
    add("cut margin 2 px", [](host::sweep_fusion_config& c) { c.fusion.cut_margin_px = 2; });
    add("no region fill (median residual)", [](host::sweep_fusion_config& c) { c.fusion.fill_regions = false; });
    for (const variant& v : vs) {
      const chain_figures f = run_chain(d, v.cfg);
      if (!f.ok) {
        all_ok = false;
        continue;
      }
      std::printf("  %-64s %8.4f %6.1f %6.1f %7.0f  near-discontinuity share of the squared error %.1f %%\n", v.name, f.rms_mm,
                  f.coverage_pct, f.swept_coverage_pct, f.fusion_total_ms, f.near_pct_error);
      json.begin_row();
      json.add("section", "methods");
      json.add("scene", scenes[1].name);
      json.add("variant", v.name);
      json.add("rms_mm", f.rms_mm);
      json.add("coverage_percent", f.coverage_pct);
      json.add("fusion_total_ms", f.fusion_total_ms);
    }
  }
  if (!opt.json_path.empty() && !json.write(opt.json_path, "bench_fusion", {{"quick", opt.quick ? "1" : "0"}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return all_ok ? 0 : 1;
}
