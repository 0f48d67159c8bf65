// Volume of simulated parts through the whole chain (measure/scan_volume.hpp): the ready-made
// parts of sim/scan_part.hpp (straight, curved and annular beads, five dots, on a 0.3 degree
// substrate) scanned by sim/scan_scene.hpp through the default calibration scene's camera and
// laser and a profiler-resolution one (occlusion, noise), each scan with new noise; the true
// calibration maps the points. Then the same at the finer scene with the transparent bead's
// reflection, corrected, the dots one by one, and the reflection by intensity against three
// ways of centring (docs/volume.md has the tables).
//
// Per part: true volume (exact), mean measured volume and relative error over the scans,
// repeatability (standard deviation over the scans, as the paper's Table 4 reports), the same
// chain fed the TRUE stripe centres instead of the extracted ones (so the extraction's share of
// the error is visible), time per profile (extraction + mapping + depth map) and per scan
// (analysis at the end), the chain's memory, and the heap allocations of the chain (0).
//
//   bench_volume [--quick] [--json FILE] [--section main|reflection|transparent|cost]
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../common/alloc_counter.hpp"
#include "../common/report.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_match.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

using namespace ridgeline;

namespace {

using clock_type = std::chrono::steady_clock;
// The map's widest row, cells: the transparent section's 1024 x 768 scenes at 50 um cells see
// more than 2048 cells of platform (scan_plan.hpp plans the map over all of it).
constexpr std::size_t max_map_width = 4096;
using chain_type = scan_volume<std::uint8_t, 2048, 2048, max_map_width, 65536, 8192>;

constexpr std::int32_t max_features = sim::max_scan_features;

struct scan_figures {
  double worst_feature_rel = 0.0;  // largest |relative error| of one feature (matched by centroid)
  double feature_rel[max_features] = {};          // per feature, measured
  double feature_truth_v_rel[max_features] = {};  // per feature, the truth-fed chain
  double volume_mm3 = 0.0;        // sum over the regions (rim-inclusive eq. 16)
  double truth_v_volume_mm3 = 0.0;  // the same chain fed the true stripe centres
  std::size_t regions = 0;
  double profile_us = 0.0;        // per frame: extraction + mapping + depth map
  double analysis_ms = 0.0;       // per scan: plane, segmentation, measures
  std::size_t frames = 0;
  long long heap = 0;
  reflection_side side_used = reflection_side::none;  // the chain's, resolved
  long truth_after = 0, truth_before = 0;  // columns where the simulator put the reflection after / before the stripe
  bool ok = false;
};

struct part_case {
  const char* name;
  sim::scan_part part;
};

// Per feature: the relative volume error of the region matched to it (sim/scan_match.hpp); a
// feature without a region counts as -100 %.
void feature_errors(const sim::scan_part& part, const sim::scan_setup& setup, const scan_region* regions,
                    std::size_t count, double* rel_out) {
  std::vector<sim::region_match> m(count);
  sim::match_regions_to_features(regions, count, part, setup, m.data());
  std::int32_t of[max_features];
  sim::regions_of_features(m.data(), count, part.feature_count, of);
  for (std::int32_t f = 0; f < part.feature_count; ++f) {
    const double tv = sim::feature_volume_mm3(part.features[f]);
    rel_out[f] = of[f] >= 0 ? (regions[of[f]].volume_with_rim_mm3 - tv) / tv : -1.0;
  }
}

// reflection_intensity 0: the reflection off (the main tables).
// transparent: for_transparent_parts() (leading edge, side from the calibration, fit), which
// overrides `correction`; surface_gain >= 0 replaces the features' stripe gain.
scan_figures run_scan(const sim::scan_part& part_in, double pitch_mm, std::int32_t cell_um, std::uint64_t seed,
                      const sim::calib_scene& scene, double reflection_intensity = 0.0, std::int32_t half_window_px = 0,
                      reflection_side correction = reflection_side::none, bool transparent = false,
                      double surface_gain = -1.0, reflection_method method = reflection_method::fit) {
  scan_figures fig;
  sim::scan_part part = part_in;
  if (surface_gain >= 0.0)
    for (std::int32_t k = 0; k < part.feature_count; ++k) part.features[static_cast<std::size_t>(k)].surface_gain = surface_gain;
  sim::scan_setup setup = sim::default_scan_setup(part, pitch_mm, scene);
  setup.seed = seed;
  setup.reflection.enabled = reflection_intensity > 0.0;
  setup.reflection.relative_intensity = reflection_intensity;
  const sim::calib_scene& sc = setup.scene;
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sc);
  const std::int32_t dy_um = static_cast<std::int32_t>(std::lround(pitch_mm * 1000.0));
  const std::int32_t height = setup.frame_count;
  const result<scan_map_plan> plan = plan_scan_map(cal, cell_um, height, dy_um, static_cast<std::int32_t>(max_map_width));
  if (!plan) return fig;
  std::vector<std::int32_t> cells(plan->cell_count());
  std::vector<std::int32_t> cells_t(cells.size());
  const result<depth_map> map = plan->map_over(cells.data());
  const result<depth_map> map_t = plan->map_over(cells_t.data());
  if (!map || !map_t) return fig;
  scan_settings settings;
  settings.extraction.axis = stripe_axis::cols;
  settings.extraction.centroid_half_window_px = half_window_px;
  settings.reflection = correction;
  settings.transparent = transparent;
  settings.pitch_um = dy_um;
  settings.cell_um = cell_um;
  if (validate(settings) != status::ok) return fig;
  scan_volume_config cfg = make_scan_volume_config(settings);
  if (!transparent) cfg.reflection.method = method;
  static chain_type chain;
  if (chain.begin(cal, *map, cfg) != status::ok) return fig;
  fig.side_used = chain.config().reflection.side;
  // The truth-fed chain: its own builder, plane and segmentation on the true centres.
  auto builder = std::make_unique<depth_map_builder<max_map_width>>();
  map_t->fill(depth_invalid_um);
  if (builder->begin(*map_t, cfg.depth) != status::ok) return fig;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px));
  const mutable_image_view<std::uint8_t> view{px.data(), sc.width_px, sc.height_px, sc.width_px, 8};
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(sc.width_px));
  std::vector<profile_point_um> prof(static_cast<std::size_t>(sc.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  double chain_s = 0.0;
  long long heap = 0;
  for (std::int32_t n = 0; n < height; ++n) {
    if (sim::render_scan_frame(setup, part, n, view, truth.data(), truth.size(), *ws) != status::ok) return fig;
    const long long a0 = bench::heap_allocations.load();
    const auto t0 = clock_type::now();
    if (chain.push_frame_trigger(view.view(), n) != status::ok) return fig;
    chain_s += std::chrono::duration<double>(clock_type::now() - t0).count();
    heap += bench::heap_allocations.load() - a0;
    for (const sim::scan_column_truth& t : truth)
      if (t.present && t.reflection && t.feature >= 0 && std::fabs(t.reflection_v_px - t.v_px) > 1.0)
        ++(t.reflection_v_px > t.v_px ? fig.truth_after : fig.truth_before);
    std::size_t k = 0;
    for (std::size_t u = 0; u < truth.size(); ++u) {
      if (!truth[u].present) continue;
      const result<Eigen::Vector3d> w = calib::map_to_world(cal, static_cast<double>(u), truth[u].v_px);
      if (!w) continue;
      prof[k++] = profile_point_um{static_cast<std::int32_t>(std::lround(w->x() * 1000.0)),
                                   static_cast<std::int32_t>(std::lround(w->z() * 1000.0))};
    }
    if (!builder->push_profile_trigger(n, prof.data(), k)) return fig;
  }
  std::vector<scan_region> regs(64);
  std::vector<std::uint8_t> mask(cells.size());
  const long long a0 = bench::heap_allocations.load();
  const auto t0 = clock_type::now();
  const result<scan_volume_result> r = chain.finish(regs.data(), regs.size(), mask.data(), mask.size());
  fig.analysis_ms = std::chrono::duration<double, std::milli>(clock_type::now() - t0).count();
  heap += bench::heap_allocations.load() - a0;
  if (!r) return fig;
  for (std::size_t k = 0; k < r->regions_written; ++k) fig.volume_mm3 += regs[k].volume_with_rim_mm3;
  fig.regions = r->regions_written;
  feature_errors(part, setup, regs.data(), r->regions_written, fig.feature_rel);
  for (std::int32_t f = 0; f < part.feature_count; ++f)
    if (std::fabs(fig.feature_rel[f]) > std::fabs(fig.worst_feature_rel)) fig.worst_feature_rel = fig.feature_rel[f];
  // Truth-fed: the same per-scan analysis (measure/scan_analysis.hpp) on the truth-fed map.
  if (builder->finish() != status::ok) return fig;
  static depth_segmenter<65536, 8192> seg;
  const result<scan_volume_result> rt =
      analyse_scan_map(*map_t, analysis_config(cfg), seg, regs.data(), regs.size(), mask.data(), mask.size());
  if (!rt) return fig;
  for (std::size_t k = 0; k < rt->regions_written; ++k) fig.truth_v_volume_mm3 += regs[k].volume_with_rim_mm3;
  feature_errors(part, setup, regs.data(), rt->regions_written, fig.feature_truth_v_rel);
  fig.profile_us = chain_s * 1e6 / height;
  fig.frames = static_cast<std::size_t>(height);
  fig.heap = heap;
  fig.ok = true;
  return fig;
}

// A scene of `w` x `h` px (focal length scaled with the width, as default_calib_scene does)
// whose camera looks at the laser from the other side (+Y) at `tilt_deg` from the vertical: the
// stripe rises the other way along the columns, and the substrate's reflection lies before it.
sim::calib_scene across_scene(std::int32_t w, std::int32_t h, double tilt_deg) {
  sim::calib_scene s = sim::default_calib_scene(w, h);
  const double cx_w = s.board_origin_x_mm + 0.5 * (s.board.cols - 1) * s.board.pitch_mm;
  const double cy_w = s.board_origin_y_mm + 0.5 * (s.board.rows - 1) * s.board.pitch_mm;
  const double tilt = tilt_deg * 3.14159265358979323846 / 180.0;
  const double dist = (150.0 - 7.0) / std::cos(tilt);
  s.world_to_camera = sim::look_at_pose(Eigen::Vector3d(cx_w, cy_w + dist * std::sin(tilt), 150.0),
                                        Eigen::Vector3d(cx_w, cy_w, 7.0));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt =
      bench::parse_options(argc, argv, "[--quick] [--json FILE] [--section main|reflection|transparent|cost]");
  if (!opt.ok) return 2;
  const int scans = opt.quick ? 1 : 20;
  const double pitch_mm = opt.quick ? 0.3 : 0.1;
  const std::int32_t cell_um = 100;
  const part_case parts[] = {{"straight bead", sim::make_straight_bead_part()},
                             {"curved bead", sim::make_curved_bead_part()},
                             {"annular bead", sim::make_annular_bead_part()},
                             {"dots (5)", sim::make_dots_part()}};
  bench::json_rows json;
  // Runs of the chain that failed (a row says "failed"): the benchmark then exits with 1, so that
  // its --quick run under CTest fails instead of printing tables without figures.
  int failed_runs = 0;
  struct scene_case {
    const char* name;
    sim::calib_scene scene;
    std::int32_t cell_um;
    double reflection = 0.0;                          // its intensity; 0: off
    reflection_side correction = reflection_side::none;
  };
  // The default calibration scene (640 x 480 over about 90 mm: ~0.14 mm/px across, ~0.45 mm/px
  // in Z) is coarse for millimetre beads; a profiler's resolution is closer to the second one:
  // 1280 x 960 with twice the focal length (about 0.06 mm/px across, 0.11 mm/px in Z).
  std::vector<scene_case> scenes = {{"640x480 default", sim::default_calib_scene(640, 480), cell_um}};
  sim::calib_scene fine = sim::default_calib_scene(1280, 960);
  fine.camera.fx_px *= 2.0;
  fine.camera.fy_px *= 2.0;
  if (!opt.quick) {
    scenes.push_back({"1280x960 fx x2", fine, cell_um / 2});
    // The same with the transparent bead's reflection at 0.35 of the stripe's peak, corrected
    // by extract/reflection.hpp (the last tables compare the methods by intensity).
    scenes.push_back({"1280x960 fx x2, reflection 0.35 + correct_reflection", fine, cell_um / 2, 0.35,
                      reflection_side::after});
  }
  const scan_volume_config defaults{};
  std::printf("Volume through the whole chain: %d scans per part with new noise, pitch %.2f mm, true calibration,\n"
              "reflection off unless named, rim margin %d cells, local datum ring %d cells. 'truth-v' feeds the same chain the\n"
              "true stripe centres.\nchain memory: scan_volume<u8, 2048, 2048, 4096, 65536, 8192> = %zu B (static)\n",
              scans, pitch_mm, defaults.rim_margin_cells, defaults.datum_ring_cells, sizeof(chain_type));
  for (const scene_case& sc : scenes) {
    if (!opt.runs("main")) break;
    std::printf("\nscene %s, cells %d um\n\n", sc.name, sc.cell_um);
    std::printf("| part | true mm3 | measured mm3 | rel error %% | worst feature, any scan %% | repeatability (sd) mm3 "
                "| sd %% | truth-v rel error %% | frames | us/profile | ms/scan analysis | heap |\n");
    std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    double dot_rel[max_features] = {}, dot_truth_rel[max_features] = {}, dot_worst[max_features] = {};
    int dot_ok = 0;
    for (const part_case& pc : parts) {
      const double truth = sim::part_volume_mm3(pc.part);
      double sum = 0.0, sum2 = 0.0, tsum = 0.0, prof_us = 0.0, an_ms = 0.0, worst = 0.0;
      long long heap = 0;
      std::size_t frames = 0;
      int ok = 0;
      for (int s = 0; s < scans; ++s) {
        const scan_figures f = run_scan(pc.part, pitch_mm, sc.cell_um, 100u + static_cast<std::uint64_t>(s), sc.scene,
                                        sc.reflection, 0, sc.correction);
        if (!f.ok) { ++failed_runs; continue; }
        ++ok;
        sum += f.volume_mm3;
        sum2 += f.volume_mm3 * f.volume_mm3;
        tsum += f.truth_v_volume_mm3;
        if (std::fabs(f.worst_feature_rel) > std::fabs(worst)) worst = f.worst_feature_rel;
        prof_us += f.profile_us;
        an_ms += f.analysis_ms;
        heap += f.heap;
        frames = f.frames;
        if (pc.part.feature_count > 1) {
          ++dot_ok;
          for (std::int32_t k = 0; k < pc.part.feature_count; ++k) {
            dot_rel[k] += f.feature_rel[k];
            dot_truth_rel[k] += f.feature_truth_v_rel[k];
            if (std::fabs(f.feature_rel[k]) > std::fabs(dot_worst[k])) dot_worst[k] = f.feature_rel[k];
          }
        }
      }
      if (ok == 0) {
        std::printf("| %s | %.4f | failed | | | | | | | | | |\n", pc.name, truth);
        continue;
      }
      const double mean = sum / ok;
      const double sd = ok > 1 ? std::sqrt(std::fmax(0.0, (sum2 - ok * mean * mean) / (ok - 1))) : 0.0;
      const double rel = 100.0 * (mean - truth) / truth;
      const double trel = 100.0 * (tsum / ok - truth) / truth;
      std::printf("| %s | %.4f | %.4f | %+.2f | %+.2f | %.4f | %.2f | %+.2f | %zu | %.1f | %.2f | %lld |\n", pc.name, truth,
                  mean, rel, 100.0 * worst, sd, 100.0 * sd / truth, trel, frames, prof_us / ok, an_ms / ok, heap);
      std::fflush(stdout);
      json.begin_row();
      json.add("scene", sc.name);
      json.add("part", pc.name);
      json.add("true_mm3", truth);
      json.add("measured_mm3", mean);
      json.add("relative_error_percent", rel);
      json.add("worst_feature_relative_error_percent", 100.0 * worst);
      json.add("repeatability_sd_mm3", sd);
      json.add("truth_v_relative_error_percent", trel);
      json.add("us_per_profile", prof_us / ok);
      json.add("ms_per_scan_analysis", an_ms / ok);
      json.add("heap_allocations", heap);
    }
    // The dots one by one: the truth-fed column shows what the geometry (occlusion of the
    // hemisphere's far side, bridged by the depth map's gap rule) costs before extraction.
    if (dot_ok > 0) {
      const sim::scan_part& dots = parts[3].part;
      std::printf("\ndots one by one, scene %s (mean over %d scans)\n\n", sc.name, dot_ok);
      std::printf("| dot | base diameter x height mm | true mm3 | rel error %% | worst scan %% | truth-v rel error %% |\n");
      std::printf("| --- | --- | --- | --- | --- | --- |\n");
      for (std::int32_t k = 0; k < dots.feature_count; ++k) {
        const sim::scan_feature& f = dots.features[k];
        std::printf("| %d | %.1f x %.1f | %.4f | %+.2f | %+.2f | %+.2f |\n", k + 1, f.width_mm, f.height_mm,
                    sim::feature_volume_mm3(f), 100.0 * dot_rel[k] / dot_ok, 100.0 * dot_worst[k],
                    100.0 * dot_truth_rel[k] / dot_ok);
        json.begin_row();
        json.add("scene", sc.name);
        json.add("part", "dot");
        json.add("dot", static_cast<long long>(k + 1));
        json.add("true_mm3", sim::feature_volume_mm3(f));
        json.add("relative_error_percent", 100.0 * dot_rel[k] / dot_ok);
        json.add("worst_scan_relative_error_percent", 100.0 * dot_worst[k]);
        json.add("truth_v_relative_error_percent", 100.0 * dot_truth_rel[k] / dot_ok);
      }
    }
  }
  // The transparent-bead reflection by its intensity (what the paper's complementary spectral
  // background optimisation lowers by the choice of substrate colour), three ways: the
  // whole-region centroid (the paper); the brightest pixel +- 2 px
  // (extractor_config::centroid_half_window_px), which keeps a reflection merged into the
  // stripe's region out once it lies more than ~2 sigma from the stripe; and the whole region
  // followed by correct_reflection (extract/reflection.hpp, side after: the method of moments
  // against the substrate's stripe line). Intensity 0 shows what each costs without a
  // reflection.
  if (opt.runs("reflection")) {
    const int rscans = opt.quick ? 1 : 3;
    const double rpitch = opt.quick ? 0.3 : 0.2;
    struct reflection_case {
      const char* name;
      sim::calib_scene scene;
      std::int32_t cell_um;
      std::vector<double> intensities;
    };
    std::vector<reflection_case> rcases = {{"1280x960 fx x2", fine, cell_um / 2, {0.0, 0.05, 0.1, 0.2, 0.35}},
                                           {"640x480 default", sim::default_calib_scene(640, 480), cell_um, {0.0, 0.35}}};
    if (opt.quick) {  // CI runs --quick: one scene, one intensity
      rcases[0].intensities = {0.35};
      rcases.pop_back();
    }
    for (const reflection_case& rc : rcases) {
      std::printf("\nreflection on, by its peak relative to the stripe's on the substrate (the bead's surface gain is\n"
                  "0.8), scene %s, cells %d um, pitch %.2f mm, %d scan(s) each\n\n", rc.name, rc.cell_um, rpitch, rscans);
      std::printf("| part | reflection intensity | whole region: error %% | half window 2 px: error %% "
                  "| whole region + correct_reflection: error %% | us/profile without / with the correction |\n"
                  "| --- | --- | --- | --- | --- | --- |\n");
      for (const part_case& pc : parts) {
        const double truth = sim::part_volume_mm3(pc.part);
        for (double ri : rc.intensities) {
          double v[3] = {0.0, 0.0, 0.0}, us[3] = {0.0, 0.0, 0.0};
          int ok[3] = {0, 0, 0};
          for (int w = 0; w < 3; ++w)
            for (int s2 = 0; s2 < rscans; ++s2) {
              const scan_figures f = run_scan(pc.part, rpitch, rc.cell_um, 200u + static_cast<std::uint64_t>(s2), rc.scene,
                                              ri, w == 1 ? 2 : 0, w == 2 ? reflection_side::after : reflection_side::none);
              if (f.ok) { v[w] += f.volume_mm3; us[w] += f.profile_us; ++ok[w]; }
              else ++failed_runs;
            }
          double e[3];
          for (int w = 0; w < 3; ++w) e[w] = ok[w] ? 100.0 * (v[w] / ok[w] - truth) / truth : 0.0;
          std::printf("| %s | %.2f | %+.2f | %+.2f | %+.2f | %.0f / %.0f |\n", pc.name, ri, e[0], e[1], e[2],
                      ok[0] ? us[0] / ok[0] : 0.0, ok[2] ? us[2] / ok[2] : 0.0);
          std::fflush(stdout);
          json.begin_row();
          json.add("scene", std::string(rc.name) + ", reflection on");
          json.add("part", pc.name);
          json.add("reflection_intensity", ri);
          json.add("whole_region_error_percent", e[0]);
          json.add("half_window_2px_error_percent", e[1]);
          json.add("reflection_corrected_error_percent", e[2]);
          json.add("us_per_profile_whole_region", ok[0] ? us[0] / ok[0] : 0.0);
          json.add("us_per_profile_corrected", ok[2] ? us[2] / ok[2] : 0.0);
        }
      }
    }
  }
  // Transparent parts (issue 12): the reflection at 0.1 .. 0.7 of the substrate's stripe, the
  // bead's own stripe at 0.8 (and 0.5: the reflection then outshines it from 0.5 on) of it, at
  // three geometries: the profiler scene, 1024 x 768 (the default scene's camera, 0.18 mm/px in
  // Z) and 1024 x 768 from the other side of the laser at 45 deg (the reflection on the other
  // side, another triangulation angle). Three chains: today's default (DWMF-SS, no correction),
  // the moments with the side given, and for_transparent_parts() (leading edge, the side found
  // from the calibration, the fit beyond the moments' range).
  if (opt.runs("transparent")) {
    const int tscans = 1;
    const double tpitch = opt.quick ? 0.3 : 0.2;
    struct tcase {
      const char* name;
      sim::calib_scene scene;
      std::int32_t cell_um;
    };
    std::vector<tcase> tcases = {{"1280x960 fx x2", fine, cell_um / 2},
                                 {"1024x768", sim::default_calib_scene(1024, 768), cell_um / 2},
                                 {"1024x768 across at 45 deg", across_scene(1024, 768, 45.0), cell_um / 2}};
    // 0.0: no reflection, the chain's own error at the scene (the truth-fed column says how much
    // of it is the extraction's).
    std::vector<double> intensities = {0.0, 0.1, 0.3, 0.5, 0.7};
    std::vector<double> gains = {0.8, 0.5};
    std::vector<int> part_index = {0, 1, 2, 3};
    if (opt.quick) {  // CI runs --quick: one scene, one intensity, two parts
      tcases.erase(tcases.begin());
      tcases.pop_back();
      intensities = {0.5};
      gains = {0.8};
      part_index = {0, 3};
    }
    for (const tcase& tc : tcases) {
      const result<double> zres = calib::z_resolution_mm_per_px(sim::exact_sensor_calibration(tc.scene));
      std::printf("\ntransparent parts, scene %s (%.3f mm/px in Z), cells %d um, pitch %.2f mm, %d scan(s) each\n\n",
                  tc.name, zres ? *zres : -1.0, tc.cell_um, tpitch, tscans);
      std::printf("| part | reflection | bead gain | default chain %% | moments, side given %% | transparent %% "
                  "| true centres %% | side found (simulator's) | us/profile default / transparent |\n"
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
      for (int pi : part_index) {
        const part_case& pc = parts[pi];
        const double truth = sim::part_volume_mm3(pc.part);
        for (double gain : gains)
          for (double ri : intensities) {
            double e[3] = {0.0, 0.0, 0.0}, us[3] = {0.0, 0.0, 0.0}, truth_fed = 0.0;
            bool okm[3] = {false, false, false};
            reflection_side found = reflection_side::none;
            long after = 0, before = 0;
            for (int m = 0; m < 3; ++m) {
              double v = 0.0, t_us = 0.0;
              int ok = 0;
              for (int s3 = 0; s3 < tscans; ++s3) {
                // The moments get the side the simulator says (a user who knows it).
                const reflection_side given = after >= before ? reflection_side::after : reflection_side::before;
                const scan_figures f = run_scan(pc.part, tpitch, tc.cell_um, 300u + static_cast<std::uint64_t>(s3), tc.scene,
                                                ri, 0, m == 1 ? given : reflection_side::none, m == 2, gain,
                                                m == 1 ? reflection_method::moments : reflection_method::fit);
                if (!f.ok) { ++failed_runs; continue; }
                if (m == 0) { after += f.truth_after; before += f.truth_before; }
                if (m == 2) {
                  found = f.side_used;
                  truth_fed += f.truth_v_volume_mm3;
                }
                v += f.volume_mm3;
                t_us += f.profile_us;
                ++ok;
              }
              okm[m] = ok > 0;
              if (m == 2 && ok) truth_fed = 100.0 * (truth_fed / ok - truth) / truth;
              e[m] = ok ? 100.0 * (v / ok - truth) / truth : 0.0;
              us[m] = ok ? t_us / ok : 0.0;
            }
            const char* truth_side = after == 0 && before == 0 ? "-" : (after >= before ? "after" : "before");
            char cell[3][16];
            for (int m = 0; m < 3; ++m) {
              if (okm[m]) std::snprintf(cell[m], sizeof cell[m], "%+.2f", e[m]);
              else std::snprintf(cell[m], sizeof cell[m], "failed");
            }
            char fed[16];
            if (okm[2]) std::snprintf(fed, sizeof fed, "%+.2f", truth_fed);
            else std::snprintf(fed, sizeof fed, "failed");
            std::printf("| %s | %.1f | %.1f | %s | %s | %s | %s | %s (%s) | %.0f / %.0f |\n", pc.name, ri, gain, cell[0],
                        cell[1], cell[2], fed, to_string(found), truth_side, us[0], us[2]);
            std::fflush(stdout);
            json.begin_row();
            json.add("scene", std::string(tc.name) + ", transparent");
            json.add("part", pc.name);
            json.add("reflection_intensity", ri);
            json.add("surface_gain", gain);
            json.add("default_error_percent", e[0]);
            json.add("moments_side_given_error_percent", e[1]);
            json.add("transparent_error_percent", e[2]);
            json.add("true_centres_error_percent", truth_fed);
            json.add("side_found", to_string(found));
            json.add("side_truth", truth_side);
            json.add("us_per_profile_default", us[0]);
            json.add("us_per_profile_transparent", us[2]);
          }
      }
    }
  }
  // The chain's cost per profile with the fits on: frames of the middle of a straight-bead scan
  // with the reflection at 0.5, rendered once, pushed through a fresh chain per repetition; the
  // fastest of the repetitions (the least disturbed by other work on the machine).
  if (opt.runs("transparent") || opt.runs("cost")) {
    const int reps = opt.quick ? 1 : 15;
    const int nframes = 12;
    struct cost_case {
      const char* name;
      sim::calib_scene scene;
    };
    const cost_case all_cc[] = {{"640x480 default", sim::default_calib_scene(640, 480)},
                                {"1024x768", sim::default_calib_scene(1024, 768)}, {"1280x960 fx x2", fine}};
    const std::size_t cc_count = opt.quick ? 1 : 3;
    std::printf("\nchain cost per profile (extraction, correction, mapping, depth row), straight bead, reflection 0.5,\n"
                "%d frames of mid-scan, fastest of %d repetitions\n\n", nframes, reps);
    std::printf("| scene | default us | transparent (leading edge + fit) us | ratio | moments, side given us "
                "| default with centre two us | ratio |\n"
                "| --- | --- | --- | --- | --- | --- | --- |\n");
    const sim::scan_part part = sim::make_straight_bead_part();
    for (std::size_t ci = 0; ci < cc_count; ++ci) {
      const cost_case& c = all_cc[ci];
      sim::scan_setup setup = sim::default_scan_setup(part, 0.2, c.scene);
      setup.reflection.relative_intensity = 0.5;
      const std::size_t fpx = static_cast<std::size_t>(c.scene.width_px) * static_cast<std::size_t>(c.scene.height_px);
      std::vector<std::uint8_t> frames(fpx * nframes);
      std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(c.scene.width_px));
      auto ws = std::make_unique<sim::scan_workspace>();
      bool ok = true;
      for (int k = 0; k < nframes && ok; ++k) {
        const mutable_image_view<std::uint8_t> v{frames.data() + fpx * static_cast<std::size_t>(k), c.scene.width_px,
                                                 c.scene.height_px, c.scene.width_px, 8};
        ok = sim::render_scan_frame(setup, part, setup.frame_count / 2 - nframes / 2 + k, v, truth.data(), truth.size(),
                                    *ws) == status::ok;
      }
      const calib::sensor_calibration cal = sim::exact_sensor_calibration(c.scene);
      std::vector<std::int32_t> cells(2048 * nframes);
      const result<depth_map> map = depth_map::create(cells.data(), 2048, nframes, 2048, 50, 200, 0, 0);
      double best[4] = {1e300, 1e300, 1e300, 1e300};
      for (int m = 0; m < 4 && ok && map; ++m)
        for (int r = 0; r < reps; ++r) {
          scan_volume_config cfg;
          cfg.extraction.axis = stripe_axis::cols;
          cfg.depth.trigger_pitch_um_q16 = 200ll * 65536;
          if (m == 1) cfg = for_transparent_parts(cfg);
          if (m == 2) {
            cfg.reflection.side = reflection_side::after;
            cfg.reflection.method = reflection_method::moments;
          }
          if (m == 3) cfg.extraction.centre = centre_estimator::two;
          static chain_type chain;
          if (chain.begin(cal, *map, cfg) != status::ok) { ok = false; break; }
          const auto t0 = clock_type::now();
          for (int k = 0; k < nframes; ++k)
            if (chain.push_frame_trigger(image_view<std::uint8_t>::create(frames.data() + fpx * static_cast<std::size_t>(k),
                                                                          c.scene.width_px, c.scene.height_px,
                                                                          c.scene.width_px, 8).value(), k) != status::ok)
              ok = false;
          const double us = std::chrono::duration<double, std::micro>(clock_type::now() - t0).count() / nframes;
          if (us < best[m]) best[m] = us;
        }
      if (!ok || !map) {
        ++failed_runs;
        std::printf("| %s | failed | | | | | |\n", c.name);
        continue;
      }
      std::printf("| %s | %.0f | %.0f | %.2f | %.0f | %.0f | %.2f |\n", c.name, best[0], best[1], best[1] / best[0], best[2],
                  best[3], best[3] / best[0]);
      std::fflush(stdout);
      json.begin_row();
      json.add("scene", std::string(c.name) + ", chain cost");
      json.add("us_per_profile_default", best[0]);
      json.add("us_per_profile_transparent", best[1]);
      json.add("us_per_profile_moments", best[2]);
      json.add("us_per_profile_centre_two", best[3]);
    }
  }
  if (!opt.json_path.empty() && !json.write(opt.json_path, "volume", {})) return 1;
  if (failed_runs > 0) {
    std::fprintf(stderr, "bench_volume: %d run(s) of the chain failed (the rows marked failed)\n", failed_runs);
    return 1;
  }
  return 0;
}
