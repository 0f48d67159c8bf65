// Fast localisation of laser-grid crossings (grid/flm.hpp, seed section 2.2) on the laser-grid
// simulator's scenes: how many visible crossings FLM finds, how many of its candidates are
// false, and its time per image.
//
//   bench_grid_flm [--quick] [--json FILE]
//
// Scenes: the seed's setup class (seed_grid_setup: 2048 x 2048, f 3500 px, 221 crossings) on a
// plane, a convex and a concave fold, a cylinder, a sphere and a step (occlusion and shadow),
// the plane under dim and no ambient light, and the plane with the 16-bit (12 significant
// bits) frame; then the second preset (compact_grid_setup: 1280 x 1024, stronger distortion,
// rolled grid) on a plane and a step. Left camera, 8-bit unless said. FLM runs with its
// defaults except strip_width_px, which is set from the setup (the projector's sigma at the
// working distance, rounded), as `ridgeline grid` does from its option.
//
// clean: the simulator's clean_left() crossings among the visible (arms clear of any edge).
// "4 arms": the same scene with min_arms = 4 (no T-junctions, fewer near-edge crossings).
// Visible: the simulator's visible_left() (on a surface, inside the image, not occluded; near
// an edge allowed) and at least flm_geometry::border_px + 1 px inside the frame (FLM does not
// search the box filters' border). found: visible crossings with a candidate within 3 px.
// false: candidates farther than 3 px from every visible crossing, or second candidates of one
// crossing, as a share of all candidates. Goal column: the goal for the whole chain
// (>= 99.5 % found, <= 0.2 % false); these are FLM's own figures before RCM and matching.
// Time: steady_clock per image, the best of repeated runs, one core, levels measured in it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/detail/simd.hpp"
#include "ridgeline/grid/flm.hpp"
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"

using namespace ridgeline;
using namespace ridgeline::grid;

namespace {

struct scene_case {
  const char* name;
  bool compact;
  sim::grid_surface surface;
  sim::ambient_level ambient;
  int bit_depth;
  std::int32_t min_arms = 3;
};

struct outcome {
  int visible = 0, found = 0, clean = 0, clean_found = 0, candidates = 0, false_points = 0;
  double ms = 0;
  flm_report report;
};

template <typename F>
double best_seconds(F&& f, int runs) {
  double best = 1e30;
  for (int k = 0; k < runs; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double>(t1 - t0).count());
  }
  return best;
}

template <typename Pixel>
outcome run_case(const sim::grid_setup& g, const sim::grid_scene& s, int bit_depth, std::uint64_t seed, int runs,
                 std::int32_t band_rows, std::int32_t min_arms) {
  outcome o;
  const std::int32_t w = g.rig.left.width_px, h = g.rig.left.height_px;
  std::vector<Pixel> px(static_cast<std::size_t>(w) * h);
  mutable_image_view<Pixel> mv{px.data(), w, h, w, bit_depth};
  if (sim::render_grid_image(g, s, sim::grid_camera::left, seed, mv) != status::ok) {
    std::fprintf(stderr, "render failed\n");
    return o;
  }
  std::vector<sim::crossing_truth> truth(4096);
  sim::grid_truth_summary sum;
  (void)sim::grid_truth(g, s, truth.data(), truth.size(), sum);
  truth.resize(static_cast<std::size_t>(sum.stored));

  flm_config c;
  // The strips' FWHM in pixels at the working distance.
  c.strip_width_px = static_cast<std::int32_t>(
      std::lround(2.3548 * g.projector.sigma_rad * g.rig.left.camera.fx_px));
  c.strip_width_px = std::max(flm_min_strip_width_px, std::min(flm_max_strip_width_px, c.strip_width_px));
  c.min_arms = min_arms;
  std::vector<std::uint32_t> words(flm_workspace_words(w, band_rows, c));
  std::vector<flm_peak> peaks(16384);
  std::vector<crossing_candidate> cand(8192);
  const flm_workspace ws{words.data(), words.size(), peaks.data(), static_cast<std::int32_t>(peaks.size())};
  const image_view<Pixel> img = mv.view();
  status st = status::ok;
  o.ms = 1e3 * best_seconds([&] { st = find_crossings(img, c, ws, cand.data(), 8192, o.report); }, runs);
  if (st != status::ok) std::fprintf(stderr, "find_crossings: %s\n", to_string(st));
  cand.resize(static_cast<std::size_t>(o.report.candidates));
  o.candidates = o.report.candidates;

  const double border = flm_geometry_of(c).border_px + 1;
  std::vector<int> hits(truth.size(), 0);
  std::vector<bool> vis(truth.size(), false);
  for (std::size_t t = 0; t < truth.size(); ++t) {
    const sim::crossing_truth& ct = truth[t];
    vis[t] = ct.visible_left() && ct.u_left_px >= border && ct.v_left_px >= border &&
             ct.u_left_px <= w - 1 - border && ct.v_left_px <= h - 1 - border;
  }
  for (const crossing_candidate& k : cand) {
    int best = -1;
    double bd = 1e30;
    for (std::size_t t = 0; t < truth.size(); ++t) {
      if (!truth[t].visible_left()) continue;
      const double d = std::hypot(k.u_px - truth[t].u_left_px, k.v_px - truth[t].v_left_px);
      if (d < bd) { bd = d; best = static_cast<int>(t); }
    }
    if (best < 0 || bd > 3.0 || hits[static_cast<std::size_t>(best)]++ > 0) ++o.false_points;
  }
  for (std::size_t t = 0; t < truth.size(); ++t) {
    if (!vis[t]) continue;
    ++o.visible;
    if (hits[t] > 0) ++o.found;
    if (truth[t].clean_left()) {
      ++o.clean;
      if (hits[t] > 0) ++o.clean_found;
    }
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  using sim::ambient_level;
  using sim::grid_surface;
  std::vector<scene_case> cases = {
      {"plane", false, grid_surface::plane, ambient_level::normal, 8},
      {"fold_convex", false, grid_surface::fold_convex, ambient_level::normal, 8},
      {"fold_concave", false, grid_surface::fold_concave, ambient_level::normal, 8},
      {"cylinder", false, grid_surface::cylinder, ambient_level::normal, 8},
      {"sphere", false, grid_surface::sphere, ambient_level::normal, 8},
      {"step", false, grid_surface::step, ambient_level::normal, 8},
      {"plane dim", false, grid_surface::plane, ambient_level::dim, 8},
      {"plane no light", false, grid_surface::plane, ambient_level::none, 8},
      {"plane 12-bit", false, grid_surface::plane, ambient_level::normal, 12},
      {"compact plane", true, grid_surface::plane, ambient_level::normal, 8},
      {"compact step", true, grid_surface::step, ambient_level::normal, 8},
      {"step, 4 arms", false, grid_surface::step, ambient_level::normal, 8, 4},
      {"sphere, 4 arms", false, grid_surface::sphere, ambient_level::normal, 8, 4},
  };
  if (opt.quick) cases = {{"compact plane", true, grid_surface::plane, ambient_level::normal, 8},
                          {"compact step", true, grid_surface::step, ambient_level::normal, 8}};
  const int runs = opt.quick ? 2 : 7;
  const std::int32_t band_rows = 256;

  std::printf("FLM (grid/flm.hpp) on the laser-grid simulator, left camera; vector path: %s; band %d rows\n",
              ridgeline::detail::simd_path(), band_rows);
  std::printf("%-16s %9s %8s %6s %7s %6s %8s %6s %8s %9s %7s  %s\n", "scene", "size", "visible", "found", "rate %",
              "clean", "found %", "cands", "false %", "ms/image", "Mpx/s", "goal (chain): >= 99.5 % found, <= 0.2 % false");
  bench::json_rows json;
  std::uint64_t seed = 1000;
  for (const scene_case& sc : cases) {
    const sim::grid_setup g = sc.compact ? sim::compact_grid_setup() : sim::seed_grid_setup();
    sim::grid_scene s = sim::make_grid_scene(sc.surface, g.working_distance_mm);
    s.ambient_dn = sim::ambient_dn(sc.ambient);
    const outcome o = sc.bit_depth > 8 ? run_case<std::uint16_t>(g, s, sc.bit_depth, ++seed, runs, band_rows, sc.min_arms)
                                       : run_case<std::uint8_t>(g, s, sc.bit_depth, ++seed, runs, band_rows, sc.min_arms);
    const double rate = o.visible > 0 ? 100.0 * o.found / o.visible : 0.0;
    const double fp = o.candidates > 0 ? 100.0 * o.false_points / o.candidates : 0.0;
    const double mpx = g.rig.left.width_px * static_cast<double>(g.rig.left.height_px) / (o.ms * 1e3);
    const bool goal = rate >= 99.5 && fp <= 0.2;
    char size[32];
    std::snprintf(size, sizeof size, "%dx%d", g.rig.left.width_px, g.rig.left.height_px);
    const double clean_rate = o.clean > 0 ? 100.0 * o.clean_found / o.clean : 0.0;
    std::printf("%-16s %9s %8d %6d %7.2f %6d %8.2f %6d %8.2f %9.2f %7.0f  %s\n", sc.name, size, o.visible, o.found, rate,
                o.clean, clean_rate, o.candidates, fp, o.ms, mpx, goal ? "met" : "NOT met");
    json.begin_row();
    json.add("scene", sc.name);
    json.add("width_px", static_cast<long long>(g.rig.left.width_px));
    json.add("height_px", static_cast<long long>(g.rig.left.height_px));
    json.add("bit_depth", static_cast<long long>(sc.bit_depth));
    json.add("visible", static_cast<long long>(o.visible));
    json.add("found", static_cast<long long>(o.found));
    json.add("found_percent", rate);
    json.add("clean", static_cast<long long>(o.clean));
    json.add("clean_found_percent", clean_rate);
    json.add("min_arms", static_cast<long long>(sc.min_arms));
    json.add("candidates", static_cast<long long>(o.candidates));
    json.add("false_percent", fp);
    json.add("ms_per_image", o.ms);
    json.add("raw_detections", static_cast<long long>(o.report.raw_detections));
    json.add("maxima", static_cast<long long>(o.report.maxima));
    json.add("rejected_arms", static_cast<long long>(o.report.rejected_arms));
    json.add("rejected_gradient", static_cast<long long>(o.report.rejected_gradient));
    json.add("hessian_evaluations", static_cast<long long>(o.report.hessian_evaluations));
    json.add("goal_met", goal);
  }
  if (!opt.json_path.empty() &&
      !json.write(opt.json_path, "bench_grid_flm", {{"simd", ridgeline::detail::simd_path()}, {"quick", opt.quick ? "1" : "0"}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return 0;
}
