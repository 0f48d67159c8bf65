// The end-of-scan analysis (measure/scan_analysis.hpp, what scan_volume::finish runs) by phase:
// the robust datum-plane fit, the rectification, the segmentation and the per-region measures
// with the rim volumes, in ns per map cell, on synthetic scans: a tilted datum (0.3 and 0.1
// degrees) with noise and 2 % holes carrying a straight bead or a grid of dots, at the default
// simulator's map size (1056 x 120 cells) and a large one (1920 x 1000). The analysis is the
// default one (scan_analysis_config{}: MAD plane fit, threshold 50 um, rim 6 + ring 4 cells).
// A second table compares the default plane fit (iterating on a lattice of 4096 cells, then
// one pass over the map) with the fit iterating over every cell (lattice_cells = 0): its cost,
// the planes' largest height difference, the rectified cells that differ, the largest relative
// rim-volume difference and region cell-count difference.
//
//   bench_analysis [--quick] [--small] [--no-compare] [--json FILE]
//   (--small: the 1056 x 120 map only; --no-compare: no second table. Instructions per cell,
//   steadier than times on a busy machine: valgrind --tool=callgrind
//   --toggle-collect='*analyse_scan_map*' bench_analysis --quick --small --no-compare, which
//   makes 4 analyses of 126720 cells.)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/measure/scan_analysis.hpp"

using namespace ridgeline;

namespace {

using clock_type = std::chrono::steady_clock;
using segmenter_type = depth_segmenter<262144, 16384>;
constexpr std::size_t max_regions = 4096;

struct lcg {
  std::uint64_t s;
  double uniform() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  }
  double gauss() {
    const double u = uniform() + 1e-300, v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }
};

enum class part_kind { bead, dots };

// Heights of a scan: datum z = 20 mm + tilt, noise sigma 6 um, 2 % holes, the part on top.
void draw_scan(std::vector<std::int32_t>& z, std::int32_t w, std::int32_t h, part_kind part, std::uint64_t seed) {
  lcg rng{seed};
  const double cell = 100.0;
  const double sx = 0.0052, sy = -0.0017;  // about 0.3 degrees
  for (std::int32_t j = 0; j < h; ++j)
    for (std::int32_t i = 0; i < w; ++i) {
      const double x = i * cell, y = j * cell;
      double top = 0.0;
      if (part == part_kind::bead) {
        // A bead 2 mm wide, 0.6 mm high, along a line across the map at a small angle.
        const double d = std::fabs((y - 0.5 * h * cell) - 0.08 * (x - 0.5 * w * cell)) / std::sqrt(1.0064);
        if (d < 1000.0) top = 600.0 * std::sqrt(1.0 - (d / 1000.0) * (d / 1000.0));
        if (x < 0.1 * w * cell || x > 0.9 * w * cell) top = 0.0;
      } else {
        // Spherical caps of 1.2 mm radius footprint, 0.4 mm high, every 4 mm.
        const double px = 4000.0, py = 4000.0;
        const double cx = (std::floor(x / px) + 0.5) * px, cy = (std::floor(y / py) + 0.5) * py;
        const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        const double a = 1200.0, hc = 400.0;
        const double R = (a * a + hc * hc) / (2.0 * hc);
        if (r2 < a * a && cy + 2000.0 <= h * cell && cx + 2000.0 <= w * cell) top = std::sqrt(R * R - r2) - (R - hc);
      }
      const double v = 20000.0 + sx * x + sy * y + top + 6.0 * rng.gauss();
      z[static_cast<std::size_t>(j) * w + i] =
          rng.uniform() < 0.02 ? depth_invalid_um : static_cast<std::int32_t>(std::lround(v));
    }
}

struct phase_ns {
  double fit = 0, rectify = 0, segment = 0, measure = 0, total = 0;
};

struct case_result {
  phase_ns per_cell{};
  double exact_fit_ns = 0.0;     // the fit iterating over every cell (lattice_cells = 0), per cell
  double plane_diff_um = 0.0;    // largest |z difference| of the two planes over the map
  std::size_t height_diff_cells = 0;  // rectified cells whose height differs (by 1 um: rounding)
  double volume_rel_diff = 0.0;  // largest relative difference of a region's rim volume
  bool same_regions = true;      // the same number of regions both ways
  std::int64_t region_cell_diff = 0;  // largest difference of a region's cell count (threshold rounding)
  std::size_t regions = 0;
  double volume_mm3 = 0.0;
  bool ok = true;
};

case_result run_case(std::int32_t w, std::int32_t h, part_kind part, int reps, bool compare) {
  std::vector<std::int32_t> original(static_cast<std::size_t>(w) * h), work(original.size());
  draw_scan(original, w, h, part, 12345u + static_cast<std::uint64_t>(w) * 7 + static_cast<std::uint64_t>(part));
  std::unique_ptr<segmenter_type> seg(new segmenter_type());
  std::vector<scan_region> regions(max_regions);
  std::vector<std::uint8_t> mask(original.size());
  const scan_analysis_config cfg{};
  case_result out;
  std::vector<phase_ns> all;
  for (int rep = 0; rep < reps; ++rep) {
    std::copy(original.begin(), original.end(), work.begin());
    const depth_map map = *depth_map::create(work.data(), w, h, w, 100, 100);
    const auto t0 = clock_type::now();
    const result<plane_fit_result> pf = fit_datum_plane(map, whole_map(map), cfg.plane);
    const auto t1 = clock_type::now();
    if (!pf) { out.ok = false; return out; }
    const result<rectify_stats> rs = rectify_to_plane(map, pf->plane, cfg.rectify);
    const auto t2 = clock_type::now();
    if (!rs) { out.ok = false; return out; }
    const status ss = seg->segment(map, cfg.threshold_um, cfg.segment);
    const auto t3 = clock_type::now();
    if (ss != status::ok) { out.ok = false; return out; }
    const result<std::size_t> n =
        measure_scan_regions(map, *seg, cfg, regions.data(), regions.size(), mask.data(), mask.size());
    const auto t4 = clock_type::now();
    if (!n) { out.ok = false; return out; }
    // The whole of analyse_scan_map on a fresh copy, timed as one (and checked to agree).
    std::copy(original.begin(), original.end(), work.begin());
    const auto t5 = clock_type::now();
    const result<scan_volume_result> whole =
        analyse_scan_map(map, cfg, *seg, regions.data(), regions.size(), mask.data(), mask.size());
    const auto t6 = clock_type::now();
    if (!whole || whole->regions_written != *n) { out.ok = false; return out; }
    auto ns = [](clock_type::time_point a, clock_type::time_point b) {
      return std::chrono::duration<double, std::nano>(b - a).count();
    };
    const double cells = static_cast<double>(w) * h;
    all.push_back(phase_ns{ns(t0, t1) / cells, ns(t1, t2) / cells, ns(t2, t3) / cells, ns(t3, t4) / cells,
                           ns(t5, t6) / cells});
    out.regions = *n;
    out.volume_mm3 = 0.0;
    for (std::size_t k = 0; k < *n; ++k) out.volume_mm3 += regions[k].volume_with_rim_mm3;
  }
  // The same analysis with the plane fit iterating over every cell (the fit of the definition,
  // and the cost of the fit before the lattice): the differences the lattice makes.
  if (compare) {
    std::vector<std::int32_t> exact_map(original);
    std::copy(original.begin(), original.end(), work.begin());
    const depth_map lat = *depth_map::create(work.data(), w, h, w, 100, 100);
    const depth_map ex = *depth_map::create(exact_map.data(), w, h, w, 100, 100);
    scan_analysis_config exact_cfg = cfg;
    exact_cfg.plane.lattice_cells = 0;
    std::unique_ptr<segmenter_type> seg2(new segmenter_type());
    std::vector<scan_region> regions2(max_regions);
    const auto t0 = clock_type::now();
    const result<plane_fit_result> pf = fit_datum_plane(ex, whole_map(ex), exact_cfg.plane);
    const auto t1 = clock_type::now();
    out.exact_fit_ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / (static_cast<double>(w) * h);
    std::copy(original.begin(), original.end(), exact_map.begin());
    const result<scan_volume_result> a = analyse_scan_map(lat, cfg, *seg, regions.data(), regions.size(), mask.data(), mask.size());
    const result<scan_volume_result> b =
        analyse_scan_map(ex, exact_cfg, *seg2, regions2.data(), regions2.size(), mask.data(), mask.size());
    if (!pf || !a || !b) { out.ok = false; return out; }
    for (std::int32_t j : {0, h - 1})
      for (std::int32_t i : {0, w - 1}) {
        const double x = static_cast<double>(lat.cell_x_um(i)), y = static_cast<double>(lat.cell_y_um(j));
        out.plane_diff_um = std::max(out.plane_diff_um, std::fabs(a->plane.plane.z_at_um(x, y) - b->plane.plane.z_at_um(x, y)));
      }
    for (std::size_t c = 0; c < work.size(); ++c) out.height_diff_cells += work[c] != exact_map[c] ? 1 : 0;
    out.same_regions = a->regions_written == b->regions_written;
    for (std::size_t k = 0; out.same_regions && k < a->regions_written; ++k) {
      out.region_cell_diff = std::max<std::int64_t>(
          out.region_cell_diff, std::llabs(regions[k].measure.cell_count - regions2[k].measure.cell_count));
      const double d = std::fabs(regions[k].volume_with_rim_mm3 - regions2[k].volume_with_rim_mm3) /
                       std::fabs(regions2[k].volume_with_rim_mm3);
      out.volume_rel_diff = std::max(out.volume_rel_diff, d);
    }
  }
  // The median of each phase over the repetitions (a shared machine: the median is steadier).
  auto median = [&](double phase_ns::*f) {
    std::vector<double> v;
    for (const phase_ns& p : all) v.push_back(p.*f);
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  out.per_cell = phase_ns{median(&phase_ns::fit), median(&phase_ns::rectify), median(&phase_ns::segment),
                          median(&phase_ns::measure), median(&phase_ns::total)};
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  bool small = false;  // the 1056 x 120 map only (e.g. under valgrind --tool=callgrind)
  bool compare = true;  // the second table (the fit over every cell)
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (std::strcmp(argv[i], "--small") == 0) small = true;
    else if (std::strcmp(argv[i], "--no-compare") == 0) compare = false;
    else if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) json_path = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_analysis [--quick] [--small] [--no-compare] [--json FILE]\n");
      return 2;
    }
  }
  struct size_case { std::int32_t w, h; int reps; };
  const size_case sizes[] = {{1056, 120, quick ? 2 : 15}, {1920, 1000, quick ? 1 : 5}};
  const part_kind parts[] = {part_kind::bead, part_kind::dots};
  bench::json_rows json;
  std::printf("End-of-scan analysis (analyse_scan_map, default config), ns per map cell (median of the repetitions)\n\n");
  std::printf("%-12s %-5s %8s %8s %8s %8s %8s %9s %8s %10s\n", "map", "part", "fit", "rectify", "segment",
              "measure", "total", "total ms", "regions", "volume mm3");
  bool ok = true;
  struct diff_row { char map[32]; char part[8]; char cells[16]; case_result r; };
  std::vector<diff_row> diffs;
  for (const size_case& sc : sizes)
    for (part_kind p : parts) {
      if (small && sc.w != 1056) continue;
      const case_result r = run_case(sc.w, sc.h, p, sc.reps, compare);
      ok = ok && r.ok;
      char map_name[32];
      std::snprintf(map_name, sizeof map_name, "%d x %d", sc.w, sc.h);
      const char* part_name = p == part_kind::bead ? "bead" : "dots";
      const double ms = r.per_cell.total * sc.w * sc.h * 1e-6;
      std::printf("%-12s %-5s %8.1f %8.1f %8.1f %8.1f %8.1f %9.2f %8zu %10.3f%s\n", map_name, part_name, r.per_cell.fit,
                  r.per_cell.rectify, r.per_cell.segment, r.per_cell.measure, r.per_cell.total, ms, r.regions,
                  r.volume_mm3, r.ok ? "" : "  FAILED");
      json.begin_row();
      json.add("map", map_name);
      json.add("part", part_name);
      json.add("fit_ns_per_cell", r.per_cell.fit);
      json.add("rectify_ns_per_cell", r.per_cell.rectify);
      json.add("segment_ns_per_cell", r.per_cell.segment);
      json.add("measure_ns_per_cell", r.per_cell.measure);
      json.add("total_ns_per_cell", r.per_cell.total);
      json.add("total_ms", ms);
      json.add("regions", static_cast<long long>(r.regions));
      json.add("volume_mm3", r.volume_mm3);
      json.add("ok", r.ok);
      json.add("exact_fit_ns_per_cell", r.exact_fit_ns);
      json.add("plane_diff_um", r.plane_diff_um);
      json.add("height_diff_cells", static_cast<long long>(r.height_diff_cells));
      json.add("volume_rel_diff", r.volume_rel_diff);
      json.add("same_regions", r.same_regions);
      json.add("region_cell_diff", static_cast<long long>(r.region_cell_diff));
      diff_row d{"", "", "", r};
      std::snprintf(d.map, sizeof d.map, "%s", map_name);
      std::snprintf(d.part, sizeof d.part, "%s", part_name);
      std::snprintf(d.cells, sizeof d.cells, "%.3gM", sc.w * sc.h * 1e-6);
      diffs.push_back(d);
      ok = ok && r.same_regions;
    }
  if (compare) std::printf("\nThe lattice plane fit (plane_fit_config::lattice_cells, default 4096) against the fit over every cell\n\n");
  if (compare) std::printf("%-12s %-5s %14s %14s %12s %14s %14s %8s %6s\n", "map", "part", "fit every cell", "fit lattice", "plane diff",
              "cells differ", "max vol diff", "regions", "cells");
  for (const diff_row& d : diffs)
    if (compare) std::printf("%-12s %-5s %11.1f ns %11.1f ns %9.4f um %7zu of %-5s %13.2e %8s %6lld\n", d.map, d.part,
                d.r.exact_fit_ns, d.r.per_cell.fit, d.r.plane_diff_um, d.r.height_diff_cells, d.cells,
                d.r.volume_rel_diff, d.r.same_regions ? "same" : "DIFFER", static_cast<long long>(d.r.region_cell_diff));
  if (!json_path.empty() && !json.write(json_path, "bench_analysis", {{"quick", quick ? "true" : "false"}})) {
    std::fprintf(stderr, "bench_analysis: cannot write %s\n", json_path.c_str());
    return 1;
  }
  return ok ? 0 : 1;
}
