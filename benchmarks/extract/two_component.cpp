// The two-component fit (extract/two_component.hpp, centre_estimator::two) against the
// Cramer-Rao bound of its model, and what it costs inside the extractor.
//
//   bench_two_component [--quick] [--json FILE]
//
// Part 1, the mixture sweep: one line with two pixel-integrated Gaussians of std sigma (2 px)
// at separations 0.25 to 6 sigma, the second's height a ratio 0.1 to 0.9 of the first's (160 DN),
// background 10 DN, additive noise 2 DN, 8-bit, random sub-pixel phase per trial; the fit over
// the pixels within 3 sigma of either centre, with the true spread (s^2 = sigma^2 + 1/12) and the
// moment of a lone stripe over the same kind of window as its reference. Columns: two% = share
// of trials resolved into two components; bias and RMS of each centre over those (px); crb =
// the Cramer-Rao bound of the five-parameter model (sim::crb_two_component); cog = the centre of
// gravity's bias against the brighter line (what the extractor's cog gives on the merged region);
// each fitted centre is compared with the true line on its side, and swap% is the share of
// resolved trials where the fit's brighter component is the dimmer line (near-equal heights).
//
// Part 2, the cost: the extractor on the reflection55 scenario and on two merged variants with
// centre cog, with centre two, and with two and the kurtosis pre-test
// (two.one_line_kurtosis_permille = 150, "two+k"): time per line (profile), regions fitted
// per frame, and the RMS error against the truth.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/two_component.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {

constexpr int line_px = 96;

struct sweep_cell {
  long trials = 0, resolved = 0, swapped = 0;
  double e1 = 0, e1sq = 0, e2 = 0, e2sq = 0, cog = 0;
  double crb1 = NAN, crb2 = NAN;
};

// The line's pixels: background + two pixel-integrated Gaussians + noise, rounded and clipped.
void render(double m1, double a1, double m2, double a2, double sigma, double noise, sim::rng& g,
            std::uint8_t* px) {
  for (int x = 0; x < line_px; ++x) {
    double v = 10.0 + a1 * sim::pixel_gaussian(x, m1, sigma) + a2 * sim::pixel_gaussian(x, m2, sigma);
    if (noise > 0) v += noise * g.normal();
    v = std::floor(v + 0.5);
    px[x] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

sweep_cell run_cell(double sep_sigma, double ratio, double sigma, int trials, std::uint64_t seed) {
  sweep_cell c;
  sim::rng g(seed);
  const double a1 = 160.0, a2 = ratio * a1, noise = 2.0;
  const float s = static_cast<float>(std::sqrt(sigma * sigma + 1.0 / 12.0));
  // The reference: a lone stripe's moment over a window of +-3 sigma, noise-free.
  std::uint8_t px[line_px];
  render(48.3, a1, 48.3, 0.0, sigma, 0.0, g, px);
  region_shape single{};
  (void)measure_region_shape(px, line_px, static_cast<int>(std::floor(48.3 - 3 * sigma)),
                             static_cast<int>(std::ceil(48.3 + 3 * sigma)), single);
  double crb1_sq = 0, crb2_sq = 0;
  long crb_n = 0;
  for (int t = 0; t < trials; ++t) {
    const double m1 = 40.0 + g.uniform(0.0, 1.0);
    const double m2 = m1 + sep_sigma * sigma;
    render(m1, a1, m2, a2, sigma, noise, g, px);
    const int first = static_cast<int>(std::floor(m1 - 3 * sigma));
    const int last = static_cast<int>(std::ceil(m2 + 3 * sigma));
    region_shape sh{};
    if (!measure_region_shape(px, line_px, first, last, sh)) continue;
    ++c.trials;
    c.cog += first + sh.mean_offset_px - m1;
    const two_fit f = fit_two_components(px, line_px, first, last, s, sh, single.spread_px2, 0.5f, 8.0f, 3.0f);
    const result<sim::two_component_crb> b = sim::crb_two_component(m1, a1, m2, a2, sigma, noise, first, last);
    if (b) {
      crb1_sq += b.value().m1_px * b.value().m1_px;
      crb2_sq += b.value().m2_px * b.value().m2_px;
      ++crb_n;
    }
    if (!f.resolved()) continue;
    ++c.resolved;
    // Each fitted centre against the true line on its side (m1 < m2); the fit's brighter is
    // component 1, and a swap (it is the one at m2) is counted apart.
    const double f1 = f.m1.px(), f2 = f.m2.px();
    const double lo = f1 < f2 ? f1 : f2, hi = f1 < f2 ? f2 : f1;
    c.swapped += f1 > f2 ? 1 : 0;
    const double d1 = lo - m1, d2 = hi - m2;
    c.e1 += d1;
    c.e1sq += d1 * d1;
    c.e2 += d2;
    c.e2sq += d2 * d2;
  }
  if (crb_n) {
    c.crb1 = std::sqrt(crb1_sq / crb_n);
    c.crb2 = std::sqrt(crb2_sq / crb_n);
  }
  return c;
}

struct cost_row {
  double ns_per_line = 0, rms_px = 0, second_rms_px = NAN;
  double fitted_per_frame = 0, resolved_per_frame = 0;
  long points = 0;
};

// The extractor over `frames` pre-rendered frames of scenario sc, with the estimator `e`: time
// per line (the best of three passes), RMS error of the reported centre against the truth, and
// of second_x against the reflection's centre where a region was resolved.
cost_row run_cost(const sim::stripe_scenario& sc, centre_estimator e, int kurtosis_permille, int frames) {
  const std::size_t px = static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px);
  std::vector<std::uint8_t> img(px * static_cast<std::size_t>(frames));
  std::vector<sim::truth_row> truth(static_cast<std::size_t>(sc.height_px) * static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    mutable_image_view<std::uint8_t> out{img.data() + px * f, sc.width_px, sc.height_px, sc.width_px, sc.bit_depth};
    if (sim::render_stripe_frame(sc, 500u + static_cast<unsigned>(f), out, truth.data() + sc.height_px * f,
                                 static_cast<std::size_t>(sc.height_px)) != status::ok)
      std::exit(1);
  }
  static frame_extractor<std::uint8_t, 4096> fx;
  extractor_config cfg;
  cfg.centre = e;
  cfg.two.one_line_kurtosis_permille = kurtosis_permille;
  (void)fx.configure(cfg);
  std::vector<stripe_point> pts(static_cast<std::size_t>(sc.height_px));
  cost_row r;
  double best = 1e30;
  for (int pass = 0; pass < 3; ++pass) {
    double sq = 0, sq2 = 0, fitted = 0, resolved = 0;
    long n = 0, n2 = 0;
    double seconds = 0;
    for (int f = 0; f < frames; ++f) {
      const image_view<std::uint8_t> v(img.data() + px * f, sc.width_px, sc.height_px, sc.width_px, sc.bit_depth);
      const auto t0 = std::chrono::steady_clock::now();
      if (fx.extract(v, pts.data(), pts.size()) != status::ok) std::exit(1);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fitted += fx.stats().two_fitted_regions;
      resolved += fx.stats().two_resolved_regions;
      for (int y = 0; y < sc.height_px; ++y) {
        const sim::truth_row& t = truth[static_cast<std::size_t>(sc.height_px * f + y)];
        if (!t.present || !pts[static_cast<std::size_t>(y)].valid()) continue;
        const double d = pts[static_cast<std::size_t>(y)].x.px() - t.x_px;
        sq += d * d;
        ++n;
        if (pts[static_cast<std::size_t>(y)].second_amplitude_dn > 0) {
          const double d2 = pts[static_cast<std::size_t>(y)].second_x.px() - (t.x_px + sc.reflection_offset_px);
          sq2 += d2 * d2;
          ++n2;
        }
      }
    }
    const double ns = 1e9 * seconds / (static_cast<double>(frames) * sc.height_px);
    if (ns < best) best = ns;
    r.rms_px = n ? std::sqrt(sq / n) : NAN;
    r.second_rms_px = n2 ? std::sqrt(sq2 / n2) : NAN;
    r.fitted_per_frame = fitted / frames;
    r.resolved_per_frame = resolved / frames;
    r.points = n;
  }
  r.ns_per_line = best;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int trials = opt.quick ? 20 : 400;
  bench::json_rows json;
  const double sigma = 2.0;
  std::printf("Two-component fit, mixture sweep: sigma %.1f px, first line 160 DN, background 10 DN, noise 2 DN, "
              "%d trials per cell\n\n", sigma, trials);
  std::printf("%6s %6s %6s %6s | %8s %8s %8s %6s | %8s %8s %8s %6s | %8s\n", "sep/s", "ratio", "two%", "swap%",
              "bias1", "rms1", "crb1", "r/crb", "bias2", "rms2", "crb2", "r/crb", "cog_bias");
  std::uint64_t seed = 1;
  for (double sep : {0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0})
    for (double ratio : {0.1, 0.3, 0.5, 0.7, 0.9}) {
      const sweep_cell c = run_cell(sep, ratio, sigma, trials, seed++);
      const double n = static_cast<double>(c.resolved);
      const double b1 = n ? c.e1 / n : NAN, r1 = n ? std::sqrt(c.e1sq / n) : NAN;
      const double b2 = n ? c.e2 / n : NAN, r2 = n ? std::sqrt(c.e2sq / n) : NAN;
      std::printf("%6.2f %6.1f %6.1f %6.1f | %8.4f %8.4f %8.4f %6.2f | %8.4f %8.4f %8.4f %6.2f | %8.4f\n", sep, ratio,
                  100.0 * c.resolved / (c.trials ? c.trials : 1), n ? 100.0 * c.swapped / n : NAN, b1, r1, c.crb1, r1 / c.crb1, b2, r2, c.crb2,
                  r2 / c.crb2, c.cog / (c.trials ? c.trials : 1));
      json.begin_row();
      json.add("part", "sweep");
      json.add("separation_sigma", sep);
      json.add("ratio", ratio);
      json.add("resolved_share", c.resolved / static_cast<double>(c.trials ? c.trials : 1));
      json.add("swapped_share", n ? c.swapped / n : NAN);
      json.add("bias1_px", b1);
      json.add("rms1_px", r1);
      json.add("crb1_px", c.crb1);
      json.add("bias2_px", b2);
      json.add("rms2_px", r2);
      json.add("crb2_px", c.crb2);
      json.add("cog_bias_px", c.cog / (c.trials ? c.trials : 1));
    }
  // Part 2: the cost.
  const int frames = opt.quick ? 2 : 20;
  std::printf("\nCost of the fit in the extractor (frame_extractor, rows, 640x480, 8-bit, %d frames; best of 3 passes)\n\n",
              frames);
  std::printf("%-26s %-7s %10s %12s %12s %9s %12s\n", "scenario", "centre", "ns/line", "fitted/frame",
              "resolved/fr", "rms_px", "second_rms");
  struct named {
    const char* name;
    sim::stripe_scenario sc;
  };
  named cases[3] = {{"reflection55 (12 px, 2.5)", sim::make_scenario(sim::scenario_id::reflection55, 640, 480)},
                    {"merged (5 px, 40 %, 2.0)", sim::make_scenario(sim::scenario_id::clean, 640, 480)},
                    {"merged (4 px, 55 %, 2.5)", sim::make_scenario(sim::scenario_id::clean, 640, 480)}};
  cases[1].sc.reflection_ratio = 0.4;
  cases[1].sc.reflection_offset_px = 5.0;
  cases[1].sc.reflection_sigma_px = 2.0;
  cases[2].sc.reflection_ratio = 0.55;
  cases[2].sc.reflection_offset_px = 4.0;
  cases[2].sc.reflection_sigma_px = 2.5;
  for (const named& c : cases)
    for (int variant = 0; variant < 3; ++variant) {
      // cog; two (defaults); two with the kurtosis pre-test (one_line_kurtosis_permille 150).
      const centre_estimator e = variant == 0 ? centre_estimator::cog : centre_estimator::two;
      const cost_row r = run_cost(c.sc, e, variant == 2 ? 150 : 0, frames);
      std::printf("%-26s %-7s %10.1f %12.1f %12.1f %9.4f %12.4f\n", c.name, variant == 2 ? "two+k" : to_string(e), r.ns_per_line,
                  r.fitted_per_frame, r.resolved_per_frame, r.rms_px, r.second_rms_px);
      json.begin_row();
      json.add("part", "cost");
      json.add("scenario", c.name);
      json.add("centre", variant == 2 ? "two+kurtosis150" : to_string(e));
      json.add("ns_per_line", r.ns_per_line);
      json.add("fitted_per_frame", r.fitted_per_frame);
      json.add("resolved_per_frame", r.resolved_per_frame);
      json.add("rms_px", r.rms_px);
      json.add("second_rms_px", r.second_rms_px);
    }
  if (!opt.json_path.empty() && !json.write(opt.json_path, "two_component", {{"sigma_px", "2.0"}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return 0;
}
