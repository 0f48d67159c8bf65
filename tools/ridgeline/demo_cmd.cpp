// ridgeline demo: simulated sequences, extracted in memory, summarised against their truth.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "methods.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "scenes.hpp"

namespace ridgeline::cli {

namespace {

constexpr const char* command = "demo";

struct method_row {
  const char* label;
  method_settings settings;
};

// What one method did on one scenario's sequence.
struct tally {
  std::uint64_t truth_rows = 0;     // rows with the stripe present
  std::uint64_t found = 0;          // of those, rows with a point
  std::uint64_t outliers = 0;       // of those points, |error| > 1 px
  double sum_sq_px = 0.0;           // sum of squared errors of the found points
  std::uint64_t absent_rows = 0;    // rows without the stripe
  std::uint64_t invented = 0;       // measured points on absent rows
  std::uint64_t filled = 0;         // interpolated (gap repair) points on absent rows
  std::vector<double> seconds;      // extraction time of each frame
  std::uint64_t pixels_per_frame = 0;

  // The median frame time: robust against a frame that the OS interrupted.
  double median_seconds() const {
    if (seconds.empty()) return 0.0;
    std::vector<double> v = seconds;
    const std::size_t mid = v.size() / 2;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
    if (v.size() % 2 == 1) return v[mid];
    const double upper = v[mid];
    return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  }

  void add(const std::vector<sim::truth_row>& truth, const std::vector<stripe_point>& pts) {
    for (std::size_t i = 0; i < truth.size() && i < pts.size(); ++i) {
      const stripe_point& p = pts[i];
      if (truth[i].present) {
        ++truth_rows;
        if (!p.valid()) continue;
        ++found;
        const double e = p.x.px() - truth[i].x_px;
        sum_sq_px += e * e;
        if (std::fabs(e) > 1.0) ++outliers;
      } else {
        ++absent_rows;
        if (p.source == point_source::measured) ++invented;
        if (p.source == point_source::interpolated) ++filled;
      }
    }
  }
};

std::string percent(std::uint64_t part, std::uint64_t whole) {
  if (whole == 0) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", 100.0 * static_cast<double>(part) / static_cast<double>(whole));
  return b;
}

}  // namespace

int run_demo(int argc, char** argv) {
  const std::vector<option_spec> specs = {
      {"frames", true}, {"scenario", true}, {"width", true}, {"height", true}, {"seed", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;

  std::int64_t frames = 0, width = 640, height = 480, seed = 1;
  if (const io::outcome r = parse_int_options(a, {int_option{"frames", 1, 10000, &frames}, int_option{"width", 1, tool_max_line_px, &width},
                           int_option{"height", 1, tool_max_line_px, &height},
                           int_option{"seed", 0, INT64_MAX, &seed}}); !r.ok()) return usage_error(command, r.error);

  std::vector<sim::scenario_id> scenarios;
  for (const std::string& list : a.all("scenario")) {
    std::size_t start = 0;
    while (start <= list.size()) {
      std::size_t comma = list.find(',', start);
      if (comma == std::string::npos) comma = list.size();
      const std::string name = list.substr(start, comma - start);
      sim::scenario_id id{};
      if (!parse_scenario(name, id))
        return usage_error(command, "unknown scenario '" + name + "' (one of " + scenario_names() + ")");
      scenarios.push_back(id);
      start = comma + 1;
    }
  }
  if (scenarios.empty()) scenarios.assign(sim::all_scenarios.begin(), sim::all_scenarios.end());
  for (sim::scenario_id id : scenarios)
    if (sim::validate(sim::make_scenario(id, static_cast<int>(width), static_cast<int>(height))) != status::ok)
      return usage_error(command, std::string("scenario '") + sim::to_string(id) + "' cannot be rendered at " +
                                      std::to_string(width) + " x " + std::to_string(height) + " px");

  // ggcm twice: the textbook form (T = 0, what `extract --method ggcm` runs) and with the
  // background cut off (T = 64 DN at 8 bits, a quarter of full scale), its fairer use.
  std::vector<method_row> methods(4);
  methods[0] = {"dwmf", method_settings{}};
  methods[1] = {"ggcm", method_settings{}};
  methods[1].settings.method = method_id::ggcm;
  methods[2] = {"ggcm-t", method_settings{}};
  methods[2].settings.method = method_id::ggcm;
  methods[3] = {"steger", method_settings{}};
  methods[3].settings.method = method_id::steger;

  using clock = std::chrono::steady_clock;
  const clock::time_point start_all = clock::now();
  std::uint64_t total_frames = 0;
  for (sim::scenario_id id : scenarios)
    total_frames += static_cast<std::uint64_t>(frames > 0 ? frames : (id == sim::scenario_id::clean ? 50 : 20));
  std::printf("ridgeline demo: %lld x %lld px, %zu scenario%s, %llu frame%s, seed %lld\n",
              static_cast<long long>(width), static_cast<long long>(height), scenarios.size(),
              scenarios.size() == 1 ? "" : "s", static_cast<unsigned long long>(total_frames),
              total_frames == 1 ? "" : "s", static_cast<long long>(seed));
#if !defined(__OPTIMIZE__)
  std::printf("note: an unoptimised build; the times are not representative\n");
#endif
  std::printf("\n%-15s %-7s %7s %8s %6s %8s %6s %8s %8s %7s\n", "scenario", "method", "found%", "rms px",
              "outl%", "invented", "filled", "ms/frame", "Mpx/s", "crb px");
  std::fflush(stdout);

  frame_runner runner;
  sim_frame f;
  std::vector<stripe_point> points;
  bool invented_by_dwmf = false;
  for (sim::scenario_id id : scenarios) {
    const sim::stripe_scenario s = sim::make_scenario(id, static_cast<int>(width), static_cast<int>(height));
    const std::int64_t n_frames = frames > 0 ? frames : (id == sim::scenario_id::clean ? 50 : 20);
    std::vector<tally> t(methods.size());
    methods[2].settings.ggcm_threshold_dn = 64 << (s.bit_depth > 8 ? s.bit_depth - 8 : 0);
    const bool have_crb = sim::crb_defined(s);
    double crb_sum_sq = 0.0;
    std::uint64_t crb_rows = 0;
    for (std::int64_t n = 0; n < n_frames; ++n) {
      if (f.render(s, static_cast<std::uint64_t>(seed) + static_cast<std::uint64_t>(n)) != status::ok)
        return usage_error(command, std::string("scenario '") + sim::to_string(id) + "' cannot be rendered");
      if (have_crb)
        for (const sim::truth_row& row : f.truth) {
          const result<double> b = sim::crb_row_std_px(s, row);
          if (!b) continue;
          crb_sum_sq += b.value() * b.value();
          ++crb_rows;
        }
      for (std::size_t m = 0; m < methods.size(); ++m) {
        const clock::time_point t0 = clock::now();
        const io::outcome o = f.wide() ? runner.run(methods[m].settings, f.view16(), points)
                                         : runner.run(methods[m].settings, f.view8(), points);
        const clock::time_point t1 = clock::now();
        if (!o.ok()) {
          std::fflush(stdout);
          std::fprintf(stderr, "ridgeline %s: %s on '%s': %s\n", command, methods[m].label,
                       sim::to_string(id), o.error.c_str());
          return exit_bad_input;
        }
        t[m].seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
        t[m].pixels_per_frame = static_cast<std::uint64_t>(f.width_px) * static_cast<std::uint64_t>(f.height_px);
        t[m].add(f.truth, points);
      }
    }
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const tally& r = t[m];
      char rms[32] = "-";
      if (r.found > 0) std::snprintf(rms, sizeof rms, "%.4f", std::sqrt(r.sum_sq_px / static_cast<double>(r.found)));
      char crb[32] = "";
      if (m == 0) std::snprintf(crb, sizeof crb, "%s", "-");
      if (m == 0 && have_crb && crb_rows > 0)
        std::snprintf(crb, sizeof crb, "%.4f", std::sqrt(crb_sum_sq / static_cast<double>(crb_rows)));
      const std::string invented = r.absent_rows == 0 ? "-" : std::to_string(r.invented);
      const std::string filled = r.absent_rows == 0 ? "-" : std::to_string(r.filled);
      const double sec = r.median_seconds();
      const double ms = 1e3 * sec;
      const double mpx = sec > 0.0 ? static_cast<double>(r.pixels_per_frame) / sec * 1e-6 : 0.0;
      char line[256];
      std::snprintf(line, sizeof line, "%-15s %-7s %7s %8s %6s %8s %6s %8.3f %8.1f %7s",
                    m == 0 ? sim::to_string(id) : "", methods[m].label,
                    percent(r.found, r.truth_rows).c_str(), rms, percent(r.outliers, r.found).c_str(),
                    invented.c_str(), filled.c_str(), ms, mpx, crb);
      std::string text = line;
      while (!text.empty() && text.back() == ' ') text.pop_back();
      std::printf("%s\n", text.c_str());
      if (m == 0 && r.invented > 0) invented_by_dwmf = true;
    }
    std::fflush(stdout);
  }

  const double total_s = std::chrono::duration<double>(clock::now() - start_all).count();
  std::printf(
      "\nfound%%: rows with a stripe where a point was reported; rms px and outl%% (error > 1 px)\n"
      "over those points; invented / filled: measured / gap-repair points on rows without a\n"
      "stripe ('-': the scenario has none); crb px: Cramer-Rao bound on the RMS error (noise-only\n"
      "scenarios). ggcm: textbook centre of gravity of the whole row (T = 0); ggcm-t: the same\n"
      "above T = 64 DN (8-bit scale). Times: median per frame, extraction alone, one thread.\n"
      "Run time %.1f s.\n",
      total_s);
  if (invented_by_dwmf) std::printf("warning: dwmf reported measured points on rows without a stripe\n");
  return exit_ok;
}

}  // namespace ridgeline::cli
