// Laser separation (sweep/separation.hpp, seed section 3.3; laser_off.hpp; spectral_unmix.hpp)
// and extraction on the separated image, on the sweep simulator (sim/sweep_scene.hpp): centre
// RMS against the truth, rows found, outliers beyond 1 px, invented rows, per mode and scene,
// and the time per frame of the separation and of separation + extraction (one core).
//
//   bench_sweep_separation [--quick] [--json FILE]
//
// Full: the default 1024 x 768, 48-frame sweep over the shell, and the steps scene (the second
// scene). --quick: the compact 320 x 240, 16-frame scenes and one random scene (CTest).
#include <ctime>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"
#include "ridgeline/sweep/laser_off.hpp"
#include "ridgeline/sweep/separation.hpp"
#include "ridgeline/sweep/spectral_unmix.hpp"

namespace {

using namespace ridgeline;
// Thread CPU time: the machine is shared, and wall time would count the other processes' turns.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

struct scores {
  long long truth_rows = 0, found = 0, outliers = 0, invented = 0;
  long long at_cut = 0;  // rows with a centre where the truth has no crossing but laser light shows
  double se = 0.0;
  long long inliers = 0;
  double sep_ms = 0.0, sep_extract_ms = 0.0;
  long long frames = 0;
  long long no_clean_rows = 0;
};

struct rendered {
  sim::sweep_scene scene;
  std::vector<std::vector<std::uint8_t>> on, off;  // per laser position
  std::vector<std::vector<sim::sweep_row_truth>> truth;
  // Per laser position and row: the brightest noise-free laser light on the row (DN, summed
  // over the channels). A row without a true crossing can still show laser light: the sheet's
  // tail on the top edge of a wall whose crossing the camera does not see. A centre there is a
  // point of a cut stripe, not an invented one; "invented" counts rows without laser light.
  std::vector<std::vector<float>> light_dn;
};

// Laser light below this (DN, noise-free, summed over the channels) counts as none.
constexpr float no_light_dn = 3.0f;

bool render(const sim::sweep_scene& s, bool with_off, rendered& r) {
  r = rendered{};
  r.scene = s;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> rp(n);
  std::vector<sim::sweep_truth_pixel> tp(n);
  const sim::sweep_static st{rp.data(), tp.data(), n};
  if (sim::precompute_sweep(s, st) != status::ok) return false;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  for (std::int32_t f = 0; f < s.laser.frame_count; ++f) {
    for (int pass = 0; pass < (with_off ? 2 : 1); ++pass) {
      std::vector<std::uint8_t> img(3 * n);
      sim::sweep_frame_options o;
      o.laser_on = pass == 0;
      if (sim::render_sweep_frame(s, st, f, o, mutable_rgb_view<std::uint8_t>{img.data(), w, h, 3 * w, 8}) != status::ok)
        return false;
      (pass == 0 ? r.on : r.off).push_back(std::move(img));
    }
    std::vector<sim::sweep_row_truth> t(static_cast<std::size_t>(h));
    if (sim::sweep_truth_centres(s, st, f, t.data(), h) != status::ok) return false;
    r.truth.push_back(std::move(t));
    const sweep::frame_plane pl = sim::sweep_plane(s, f);
    std::vector<float> light(static_cast<std::size_t>(h), 0.0f);
    for (std::int32_t v = 0; v < h; ++v)
      for (std::int32_t u = 0; u < w; ++u) {
        const sim::sweep_render_pixel& p = rp[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + u];
        const float sum = p.laser_dn[0] + p.laser_dn[1] + p.laser_dn[2];
        if (!(sum > 0.0f)) continue;
        const double dist = pl.n[0] * p.point_mm[0] + pl.n[1] * p.point_mm[1] + pl.n[2] * p.point_mm[2] - pl.d_mm;
        const float lit = sum * sim::sweep_sheet(static_cast<float>(dist), static_cast<float>(s.laser.sigma_mm));
        if (lit > light[static_cast<std::size_t>(v)]) light[static_cast<std::size_t>(v)] = lit;
      }
    r.light_dn.push_back(std::move(light));
  }
  return true;
}

void score(const std::vector<sim::sweep_row_truth>& truth, const std::vector<float>& light_dn,
           const std::vector<stripe_point>& pts, scores& sc) {
  for (std::size_t y = 0; y < truth.size(); ++y) {
    const bool has = std::isfinite(truth[y].x_px);
    const bool got = pts[y].valid();
    if (has) ++sc.truth_rows;
    if (!has && got) ++(light_dn[y] < no_light_dn ? sc.invented : sc.at_cut);
    if (has && got) {
      ++sc.found;
      const double e = pts[y].x.px() - truth[y].x_px;
      if (std::fabs(e) > 1.0) {
        ++sc.outliers;
      } else {
        sc.se += e * e;
        ++sc.inliers;
      }
    }
  }
}

// Each timing is the fastest of this many runs over the sweep (the machine is shared).
int repeats = 3;

using key_t = sweep::keyframe_separator<std::uint8_t, 8, 4096, 4>;
using ex_t = frame_extractor<std::uint8_t, 2048>;

sweep::laser_weights weights_of(const sim::sweep_scene& s) {
  sweep::laser_weights w;
  (void)sweep::weights_for_colour(s.laser.gain[0], s.laser.gain[1], s.laser.gain[2], w);
  return w;
}

// The albedo normalisation with the scene's backscatter as the background's constant part.
sweep::albedo_normalisation normalisation_of(const sim::sweep_scene& s) {
  sweep::albedo_normalisation a;
  for (int c = 0; c < 3; ++c) a.offset_dn[c] = static_cast<std::int32_t>(std::lround(s.lights.lights[c].backscatter_dn));
  return a;
}

// The keyframe ring: timed once without extraction and once with it.
scores run_keyframe(const rendered& r) {
  const sim::sweep_scene& s = r.scene;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  const sweep::separation_sizes z = key_t::sizes_for(w, h);
  std::vector<std::uint8_t> frames(z.frames), ref(z.reference), bg(z.background), laser(z.laser);
  std::vector<sweep::row_span> spans(z.spans);
  std::vector<std::uint8_t> counts(z.span_counts);
  std::vector<sweep::row_outcome> rows(z.rows);
  const sweep::separation_buffers<std::uint8_t> b{frames.data(), frames.size(), ref.data(), ref.size(),
                                                  spans.data(), spans.size(), counts.data(), counts.size(),
                                                  bg.data(), bg.size(), laser.data(), laser.size(),
                                                  rows.data(), rows.size()};
  sweep::keyframe_config cfg;
  cfg.weights = weights_of(s);
  cfg.normalisation = normalisation_of(s);
  cfg.thresholds.laser_channels = 1 | 2;  // the laser shows in red and green
  auto sep = std::make_unique<key_t>();
  auto ex = std::make_unique<ex_t>();
  (void)ex->configure(sweep::separated_extractor_config(stripe_axis::rows, 8));
  std::vector<stripe_point> pts(static_cast<std::size_t>(h));
  scores sc;
  const std::int32_t n = static_cast<std::int32_t>(r.on.size());
  for (int pass = 0; pass < 2 * repeats; ++pass) {
    const bool extracting = pass % 2 == 1, scoring = pass == 2 * repeats - 1;
    if (sep->configure(cfg, w, h, 8, b) != status::ok) return sc;
    auto sink = [&](const sweep::separated_frame<std::uint8_t>& f) {
      if (extracting) (void)sweep::extract_separated(*ex, f, pts.data(), pts.size());
      if (scoring) {
        score(r.truth[static_cast<std::size_t>(f.frame)], r.light_dn[static_cast<std::size_t>(f.frame)], pts, sc);
        sc.no_clean_rows += f.rows_without_clean;
      }
    };
    const double t0 = cpu_ms();
    for (std::int32_t i = 0; i < n; ++i)
      (void)sep->push(rgb_view<std::uint8_t>(r.on[static_cast<std::size_t>(i)].data(), w, h, 3 * w, 8), sink);
    (void)sep->flush(sink);
    const double ms = (cpu_ms() - t0) / n;
    double& best = extracting ? sc.sep_extract_ms : sc.sep_ms;
    best = pass < 2 || ms < best ? ms : best;
  }
  sc.frames = n;
  return sc;
}

// Alternating exposures: off(0), on(0), off(1), on(1), ..., off(n).
scores run_laser_off(const rendered& r) {
  const sim::sweep_scene& s = r.scene;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  const std::size_t n3 = 3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<std::uint8_t> frames(3 * n3), bg(n3), laser(n3 / 3);
  sweep::laser_off_separator<std::uint8_t> sep;
  auto ex = std::make_unique<ex_t>();
  (void)ex->configure(sweep::separated_extractor_config(stripe_axis::rows, 8));
  std::vector<stripe_point> pts(static_cast<std::size_t>(h));
  scores sc;
  const std::int32_t n = static_cast<std::int32_t>(r.on.size());
  for (int pass = 0; pass < 2 * repeats; ++pass) {
    const bool extracting = pass % 2 == 1, scoring = pass == 2 * repeats - 1;
    if (sep.configure(weights_of(s), w, h, 8, {frames.data(), frames.size(), bg.data(), bg.size(), laser.data(), laser.size()},
                      normalisation_of(s)) != status::ok)
      return sc;
    auto sink = [&](const sweep::separated_frame<std::uint8_t>& f) {
      if (extracting) (void)sweep::extract_separated(*ex, f, pts.data(), pts.size());
      if (scoring) score(r.truth[static_cast<std::size_t>(f.frame / 2)], r.light_dn[static_cast<std::size_t>(f.frame / 2)], pts, sc);
    };
    const double t0 = cpu_ms();
    for (std::int32_t i = 0; i < n; ++i) {
      (void)sep.push(rgb_view<std::uint8_t>(r.off[static_cast<std::size_t>(i)].data(), w, h, 3 * w, 8), false, sink);
      (void)sep.push(rgb_view<std::uint8_t>(r.on[static_cast<std::size_t>(i)].data(), w, h, 3 * w, 8), true, sink);
    }
    (void)sep.push(rgb_view<std::uint8_t>(r.off[0].data(), w, h, 3 * w, 8), false, sink);  // a last off frame
    (void)sep.flush(sink);
    const double ms = (cpu_ms() - t0) / n;
    double& best = extracting ? sc.sep_extract_ms : sc.sep_ms;
    best = pass < 2 || ms < best ? ms : best;
  }
  sc.frames = n;
  return sc;
}

// Spectral unmixing on the unmix variant (green and blue scene lights, red laser).
scores run_unmix(const rendered& r) {
  const sim::sweep_scene& s = r.scene;
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  sweep::unmix_setup u;
  for (int c = 0; c < 3; ++c) {
    u.laser[c] = s.laser.gain[c];
    u.scene[0][c] = s.lights.crosstalk[c][1];
    u.scene[1][c] = s.lights.crosstalk[c][2];
    u.offset_dn[c] = static_cast<std::int32_t>(std::lround(s.lights.lights[c].backscatter_dn));
  }
  u.scene_count = 2;
  sweep::spectral_unmixer<std::uint8_t> um;
  scores sc;
  if (um.configure(u) != status::ok) return sc;
  std::vector<std::uint8_t> bg(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h)),
      laser(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  auto ex = std::make_unique<ex_t>();
  (void)ex->configure(sweep::separated_extractor_config(stripe_axis::rows, 8));
  std::vector<stripe_point> pts(static_cast<std::size_t>(h));
  const std::int32_t n = static_cast<std::int32_t>(r.on.size());
  for (int pass = 0; pass < 2 * repeats; ++pass) {
    const bool extracting = pass % 2 == 1, scoring = pass == 2 * repeats - 1;
    const double t0 = cpu_ms();
    for (std::int32_t i = 0; i < n; ++i) {
      const mutable_image_view<std::uint8_t> lo{laser.data(), w, h, w, 8};
      (void)um.separate(rgb_view<std::uint8_t>(r.on[static_cast<std::size_t>(i)].data(), w, h, 3 * w, 8), lo,
                        mutable_rgb_view<std::uint8_t>{bg.data(), w, h, 3 * w, 8});
      if (extracting) {
        sweep::separated_frame<std::uint8_t> f;
        f.laser = lo.view();
        (void)sweep::extract_separated(*ex, f, pts.data(), pts.size());
      }
      if (scoring) score(r.truth[static_cast<std::size_t>(i)], r.light_dn[static_cast<std::size_t>(i)], pts, sc);
    }
    const double ms = (cpu_ms() - t0) / n;
    double& best = extracting ? sc.sep_extract_ms : sc.sep_ms;
    best = pass < 2 || ms < best ? ms : best;
  }
  sc.frames = n;
  return sc;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  if (opt.quick) repeats = 1;
  struct named {
    std::string name;
    sim::sweep_scene scene;
  };
  std::vector<named> scenes;
  if (opt.quick) {
    scenes.push_back({"compact shell", sim::compact_sweep_scene(sim::sweep_object_kind::shell)});
    scenes.push_back({"compact steps", sim::compact_sweep_scene(sim::sweep_object_kind::steps)});
    scenes.push_back({"random 160x120", sim::random_sweep_scene(15, 160, 120, 12)});
  } else {
    scenes.push_back({"default shell", sim::default_sweep_scene(sim::sweep_object_kind::shell)});
    scenes.push_back({"default steps", sim::default_sweep_scene(sim::sweep_object_kind::steps)});
  }
  bench::json_rows json;
  std::printf("Laser separation + extraction against the simulator's truth (8 bit, one core)\n");
  std::printf("%-16s %-9s %6s %9s %8s %8s %9s %7s %8s %9s %11s\n", "scene", "mode", "frames", "RMS px", "found %",
              "outl. %", "invented", "at cut", "no-clean", "sep ms", "sep+ext ms");
  bool ok = true;
  for (const named& sn : scenes) {
    rendered r;
    for (int mode = 0; mode < 3; ++mode) {
      sim::sweep_scene s = sn.scene;
      if (mode == 2) sim::sweep_make_unmix(s);
      if ((mode == 0 || mode == 2) && !render(s, mode == 0, r)) {
        std::fprintf(stderr, "rendering %s failed\n", sn.name.c_str());
        ok = false;
        break;
      }
      const char* mname = mode == 0 ? "keyframe" : (mode == 1 ? "laser-off" : "unmix");
      const scores sc = mode == 0 ? run_keyframe(r) : (mode == 1 ? run_laser_off(r) : run_unmix(r));
      const double rms = sc.inliers > 0 ? std::sqrt(sc.se / sc.inliers) : NAN;
      const double found = sc.truth_rows > 0 ? 100.0 * sc.found / sc.truth_rows : NAN;
      const double outl = sc.found > 0 ? 100.0 * sc.outliers / sc.found : NAN;
      std::printf("%-16s %-9s %6lld %9.4f %8.2f %8.3f %9lld %7lld %8lld %9.3f %11.3f\n", sn.name.c_str(), mname, sc.frames,
                  rms, found, outl, sc.invented, sc.at_cut, sc.no_clean_rows, sc.sep_ms, sc.sep_extract_ms);
      json.begin_row();
      json.add("scene", sn.name);
      json.add("mode", mname);
      json.add("width_px", static_cast<long long>(s.camera.width_px));
      json.add("height_px", static_cast<long long>(s.camera.height_px));
      json.add("frames", sc.frames);
      json.add("truth_rows", sc.truth_rows);
      json.add("rms_px", rms);
      json.add("found_percent", found);
      json.add("outlier_percent", outl);
      json.add("invented_rows", sc.invented);
      json.add("rows_at_a_cut", sc.at_cut);
      json.add("rows_without_clean_neighbour", sc.no_clean_rows);
      json.add("separation_ms_per_frame", sc.sep_ms);
      json.add("separation_extraction_ms_per_frame", sc.sep_extract_ms);
    }
  }
  std::printf("RMS over the rows found within 1 px of the truth; outliers: found rows beyond 1 px, of the found;\n"
              "invented: rows with a centre where the truth has none and no laser light shows (below %.0f DN noise-free);\n"
              "at cut: rows with a centre where the truth has no crossing but the sheet's tail lights a wall's edge; goals: RMS <= 0.1 px, found >= 98 %%,\n"
              "outliers <= 0.5 %%, none invented, <= 5 ms per 1024 x 768 frame. Times: thread CPU time, the fastest of %d runs;\n"
              "laser-off: per laser position (two exposures).\n", static_cast<double>(no_light_dn), repeats);
  if (!opt.json_path.empty() &&
      !json.write(opt.json_path, "bench_sweep_separation", {{"quick", opt.quick ? "true" : "false"}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return ok ? 0 : 1;
}
