// Accuracy of the stripe extractors on simulated frames with ground truth, per scenario:
// dwmf (ridgeline's DWMF-SS, default configuration: equation 9 weights), ggcm (plain centre of
// gravity over the row), steger, dwmf_lin (DWMF-SS with centroid_weight::linear), DWMF-SS
// with each centre estimator of issue 12 (extractor_config::centre): dwmf_peak (the Gaussian
// log fit), dwmf_peak_lin (the same with its speckle weights, centroid_weight::linear),
// dwmf_robust (the half-level crossing midpoint) and dwmf_two (centre_estimator::two: regions
// wider than, or skewed against, the frame's single stripe fitted with two components, the
// brighter reported), and dwmf_auto (DWMF-SS with threshold_mode::automatic: K from each
// frame's noise and contrast; dwmf is the fixed K = 12). Beside the named scenarios, dim, thin stripes with gaps (issue 12,
// sim::make_dim_thin_scenario): dim_thin_30 (peak 30 DN, FWHM 1.5 px, noise 1 DN, background
// 6 DN), dim_thin_20 (20 DN, 1 px, 1 DN, 4 DN) and dim_thin_rand (each frame drawn: peak 20-48 DN,
// FWHM 1-2 px, noise 0.5-1.5 DN, background 2-12 DN; the peaks are modulated by +-25 %).
//
//   bench_extract_accuracy [--quick] [--json FILE]
//
// Columns: bias_px = mean error (px) over the points within 1 px of the truth (the chosen ones);
// RMS error (px) over rows where the stripe is present and a point was reported;
// found = share of present rows with a point; chosen = share of present rows whose point is
// within 1 px of the truth (the true stripe picked); outliers = share of reported points more
// than 1 px off; invented = points reported inside gaps longer than the repair threshold;
// CRB = the Cramer-Rao bound of the scenario's noise model for one row's pixels (rows
// present), where defined. Steger's 2-D kernels also average neighbouring rows, which a per-row
// bound does not cover, so it can fall below it under speckle.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/ggcm.hpp"
#include "ridgeline/extract/steger.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {

constexpr int width_px = 640;
constexpr int height_px = 480;

struct tally {
  double sum_sq = 0;
  double sum_chosen = 0;  // sum of the errors of the chosen points (the bias)
  long present = 0, found = 0, chosen = 0, outliers = 0, reported = 0, invented = 0;
  long long_gap_rows = 0;
  double crb_sum_sq = 0;
  long crb_rows = 0;
};

// Rows of `truth` that lie in a run of absent rows longer than max_gap (no repair allowed there).
std::vector<bool> long_gap_rows(const std::vector<sim::truth_row>& truth, int max_gap) {
  std::vector<bool> out(truth.size(), false);
  std::size_t i = 0;
  while (i < truth.size()) {
    if (truth[i].present) { ++i; continue; }
    std::size_t j = i;
    while (j < truth.size() && !truth[j].present) ++j;
    if (static_cast<int>(j - i) > max_gap)
      for (std::size_t k = i; k < j; ++k) out[k] = true;
    i = j;
  }
  return out;
}

void score(const std::vector<sim::truth_row>& truth, const std::vector<stripe_point>& pts,
           const std::vector<bool>& long_gap, tally& t) {
  for (std::size_t y = 0; y < truth.size(); ++y) {
    const bool has = pts[y].valid();
    if (long_gap[y]) {
      ++t.long_gap_rows;
      t.invented += has ? 1 : 0;
    }
    if (!truth[y].present) continue;
    ++t.present;
    if (!has) continue;
    ++t.found;
    ++t.reported;
    const double e = pts[y].x.px() - truth[y].x_px;
    if (std::fabs(e) > 1.0) {
      ++t.outliers;
    } else {
      ++t.chosen;
      t.sum_chosen += e;
    }
    t.sum_sq += e * e;
  }
}

// The DWMF-SS rows after the first (the default): the variants' names and configurations.
struct dwmf_variant {
  const char* name;
  centroid_weight weight;
  centre_estimator centre;
  threshold_mode k_mode;
};
constexpr dwmf_variant variants[] = {
    {"dwmf_lin", centroid_weight::linear, centre_estimator::cog, threshold_mode::fixed},
    {"dwmf_peak", centroid_weight::density, centre_estimator::peak, threshold_mode::fixed},
    {"dwmf_peak_lin", centroid_weight::linear, centre_estimator::peak, threshold_mode::fixed},
    {"dwmf_robust", centroid_weight::density, centre_estimator::robust, threshold_mode::fixed},
    {"dwmf_two", centroid_weight::density, centre_estimator::two, threshold_mode::fixed},
    {"dwmf_auto", centroid_weight::density, centre_estimator::cog, threshold_mode::automatic},
};
constexpr int variant_count = static_cast<int>(sizeof variants / sizeof variants[0]);
constexpr int method_count = 3 + variant_count;
constexpr int auto_method = method_count - 1;  // dwmf_auto

// The scenarios of the table: the named ones, then the dim thin ones (dim < 0: named).
struct row_scenario {
  const char* name;
  sim::scenario_id id;
  int dim;  // -1 named; 0 dim_thin_30, 1 dim_thin_20, 2 dim_thin_rand
};

sim::stripe_scenario scenario_of(const row_scenario& r, int frame) {
  if (r.dim < 0) return sim::make_scenario(r.id, width_px, height_px);
  if (r.dim == 0) return sim::make_dim_thin_scenario(width_px, height_px, 30.0, 1.5, 1.0, 6.0);
  if (r.dim == 1) return sim::make_dim_thin_scenario(width_px, height_px, 20.0, 1.0, 1.0, 4.0);
  sim::rng g(4242u + static_cast<unsigned>(frame));
  sim::stripe_scenario sc = sim::make_dim_thin_scenario(width_px, height_px, g.uniform(20.0, 48.0), g.uniform(1.0, 2.0),
                                                        g.uniform(0.5, 1.5), g.uniform(2.0, 12.0));
  sc.phase_rad = g.uniform(0.0, 6.283);
  return sc;
}

template <typename Pixel>
void run_scenario(const row_scenario& row, int frames, tally (&t)[method_count]) {
  const sim::stripe_scenario sc0 = scenario_of(row, 0);
  std::vector<Pixel> img(static_cast<std::size_t>(width_px * height_px));
  std::vector<sim::truth_row> truth(height_px);
  std::vector<stripe_point> pts(height_px);
  static frame_extractor<Pixel, 4096> dwmf, dwmf_var[variant_count];
  (void)dwmf.configure(default_config_for_bit_depth(sc0.bit_depth));
  for (int v = 0; v < variant_count; ++v) {
    extractor_config c = default_config_for_bit_depth(sc0.bit_depth);
    c.weight = variants[v].weight;
    c.centre = variants[v].centre;
    c.k_mode = variants[v].k_mode;
    (void)dwmf_var[v].configure(c);
  }
  const int max_gap = dwmf.config().max_gap_lines;
  static steger_scratch<4096> scratch;
  for (int f = 0; f < frames; ++f) {
    const sim::stripe_scenario sc = scenario_of(row, f);
    ggcm_config gc;
    gc.threshold_dn = static_cast<std::uint16_t>(sc.background_dn + 3 * sc.noise_sigma_dn);
    const std::int32_t curvature_q8 = 256 << (sc.bit_depth > 8 ? sc.bit_depth - 8 : 0);
    const steger_config stc =
        steger_config::create(std::max<std::int32_t>(steger_min_sigma_q8, static_cast<std::int32_t>(std::lround(sc.sigma_px * 256))),
                              curvature_q8)
            .value();  // dim_thin_20's sigma 0.42 px is below steger's least: it runs at its least
    mutable_image_view<Pixel> out{img.data(), width_px, height_px, width_px, sc.bit_depth};
    if (sim::render_stripe_frame(sc, 1000u + static_cast<unsigned>(f), out, truth.data(), truth.size()) != status::ok) {
      std::fprintf(stderr, "render failed for %s\n", row.name);
      std::exit(1);
    }
    const image_view<Pixel> view = out.view();
    const std::vector<bool> long_gap = long_gap_rows(truth, max_gap);
    if (dwmf.extract(view, pts.data(), pts.size()) != status::ok) std::exit(1);
    score(truth, pts, long_gap, t[0]);
    if (ggcm_frame(view, stripe_axis::rows, gc, pts.data(), pts.size()) != status::ok) std::exit(1);
    score(truth, pts, long_gap, t[1]);
    if (steger_frame(view, stripe_axis::rows, stc, scratch, pts.data(), pts.size()) != status::ok) std::exit(1);
    score(truth, pts, long_gap, t[2]);
    for (int v = 0; v < variant_count; ++v) {
      if (dwmf_var[v].extract(view, pts.data(), pts.size()) != status::ok) std::exit(1);
      score(truth, pts, long_gap, t[3 + v]);
    }
    const result<double> crb = sim::crb_rms_px(sc, truth.data(), truth.size());
    if (crb) {
      long n = 0;
      for (const auto& r : truth) n += r.present ? 1 : 0;
      for (auto& m : t) {
        m.crb_sum_sq += crb.value() * crb.value() * static_cast<double>(n);
        m.crb_rows += n;
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int frames = opt.quick ? 4 : 40;
  const char* methods[method_count] = {"dwmf", "ggcm", "steger"};
  for (int v = 0; v < variant_count; ++v) methods[3 + v] = variants[v].name;
  bench::json_rows json;
  std::printf("Stripe extraction accuracy, %d frames of %dx%d per scenario (ggcm threshold = background + 3 noise sd)\n\n",
              frames, width_px, height_px);
  std::printf("%-15s %-13s %8s %9s %9s %8s %8s %8s %8s %9s %7s\n", "scenario", "method", "bias_px", "rms_px", "crb_px",
              "rms/crb", "found%", "chosen%", "outlier%", "invented", "of_rows");
  std::string crb_misses, invented_where, auto_invented_where, dim_missed;
  double reflection_chosen = NAN;
  std::vector<row_scenario> rows;
  for (sim::scenario_id id : sim::all_scenarios) rows.push_back({sim::to_string(id), id, -1});
  rows.push_back({"dim_thin_30", sim::scenario_id::clean, 0});
  rows.push_back({"dim_thin_20", sim::scenario_id::clean, 1});
  rows.push_back({"dim_thin_rand", sim::scenario_id::clean, 2});
  double clean_rms_change = 0;  // the largest rms auto / rms fixed - 1 over the named scenarios
  long auto_new_outliers = 0;   // auto's outliers beyond fixed's, over the named scenarios
  for (const row_scenario& row : rows) {
    const sim::scenario_id id = row.id;
    tally t[method_count];
    if (row.dim < 0 && id == sim::scenario_id::bit12) run_scenario<std::uint16_t>(row, frames, t);
    else run_scenario<std::uint8_t>(row, frames, t);
    for (int m = 0; m < method_count; ++m) {
      const tally& a = t[m];
      const double bias = a.chosen ? a.sum_chosen / static_cast<double>(a.chosen) : NAN;
      const double rms = a.reported ? std::sqrt(a.sum_sq / static_cast<double>(a.reported)) : NAN;
      // RMS over the points near the truth too, so that one outlier does not hide the precision.
      const double crb = a.crb_rows ? std::sqrt(a.crb_sum_sq / static_cast<double>(a.crb_rows)) : NAN;
      const double found = a.present ? 100.0 * a.found / a.present : NAN;
      const double chosen = a.present ? 100.0 * a.chosen / a.present : NAN;
      const double outl = a.reported ? 100.0 * a.outliers / a.reported : NAN;
      char crb_s[16] = "-", ratio_s[16] = "-";
      if (crb == crb) {
        std::snprintf(crb_s, sizeof crb_s, "%.4f", crb);
        std::snprintf(ratio_s, sizeof ratio_s, "%.2f", rms / crb);
      }
      std::printf("%-15s %-13s %+8.4f %9.4f %9s %8s %8.2f %8.2f %8.3f %9ld %7ld\n", row.name, methods[m], bias, rms,
                  crb_s, ratio_s, found, chosen, outl, a.invented, a.long_gap_rows);
      json.begin_row();
      json.add("scenario", row.name);
      json.add("method", methods[m]);
      json.add("frames", static_cast<long long>(frames));
      json.add("bias_px", bias);
      json.add("rms_px", rms);
      json.add("crb_px", crb);
      json.add("found_share", found / 100);
      json.add("chosen_share", chosen / 100);
      json.add("outlier_share", outl / 100);
      json.add("invented_points", static_cast<long long>(a.invented));
      json.add("long_gap_rows", static_cast<long long>(a.long_gap_rows));
      if (m == 0 && row.dim < 0) {
        if (crb == crb && rms > 1.5 * crb) crb_misses += std::string(crb_misses.empty() ? "" : ", ") + row.name;
        if (id == sim::scenario_id::reflection55) reflection_chosen = chosen;
        if (a.invented != 0) invented_where += std::string(invented_where.empty() ? "" : ", ") + row.name;
      }
      if (m == auto_method) {
        if (a.invented != 0) auto_invented_where += std::string(auto_invented_where.empty() ? "" : ", ") + row.name;
        if (row.dim >= 0 && !(found >= 99.0)) dim_missed += std::string(dim_missed.empty() ? "" : ", ") + row.name;
        if (row.dim < 0) {
          const double fixed_rms = t[0].reported ? std::sqrt(t[0].sum_sq / static_cast<double>(t[0].reported)) : NAN;
          clean_rms_change = std::max(clean_rms_change, rms / fixed_rms - 1.0);
          auto_new_outliers += std::max(0L, a.outliers - t[0].outliers);
        }
      }
    }
  }
  std::printf("\nGoals for dwmf (default configuration):\n");
  std::printf("  rms <= 1.5 x CRB wherever the bound is defined:     %s%s%s\n", crb_misses.empty() ? "met" : "NOT MET in ",
              crb_misses.c_str(), "");
  std::printf("  true stripe chosen >= 99.8%% beside the reflection:  %s (%.2f%%)\n",
              reflection_chosen >= 99.8 ? "met" : "NOT MET", reflection_chosen);
  std::printf("  no invented points in long gaps:                    %s%s\n", invented_where.empty() ? "met" : "NOT MET in ",
              invented_where.c_str());
  std::printf("Goals for dwmf_auto (issue 12):\n");
  std::printf("  dim thin stripes found >= 99%%:                      %s%s\n", dim_missed.empty() ? "met" : "NOT MET in ",
              dim_missed.c_str());
  std::printf("  no invented points in long gaps (all scenarios):     %s%s\n",
              auto_invented_where.empty() ? "met" : "NOT MET in ", auto_invented_where.c_str());
  std::printf("  named scenarios: no new outliers, rms <= 5%% worse:  %s (%ld new outliers, rms at most %+.1f%%)\n",
              auto_new_outliers == 0 && clean_rms_change <= 0.05 ? "met" : "NOT MET", auto_new_outliers,
              100.0 * clean_rms_change);
  if (!opt.json_path.empty() &&
      !json.write(opt.json_path, "extract_accuracy", {{"width_px", std::to_string(width_px)},
                                                      {"height_px", std::to_string(height_px)},
                                                      {"frames", std::to_string(frames)}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return 0;
}
