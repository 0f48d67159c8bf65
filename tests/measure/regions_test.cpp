#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/measure/otsu.hpp"
#include "ridgeline/measure/regions.hpp"
#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/measure/segment.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline_test_regions {

using namespace ridgeline;

constexpr double pi = 3.14159265358979323846;

struct map_store {
  std::vector<std::int32_t> cells;
  depth_map map;
  map_store(std::int32_t w, std::int32_t h, std::int32_t dx, std::int32_t dy)
      : cells(static_cast<std::size_t>(w) * h, 0) {
    map = depth_map::create(cells.data(), w, h, w, dx, dy, 0, 0).value();
  }
};

template <typename F>
void paint(const depth_map& m, F&& f) {
  for (std::int32_t j = 0; j < m.height_cells(); ++j)
    for (std::int32_t i = 0; i < m.width_cells(); ++i)
      m.ref(i, j) = static_cast<std::int32_t>(std::lround(f(static_cast<double>(m.cell_x_um(i)), static_cast<double>(m.cell_y_um(j)))));
}

using segmenter = depth_segmenter<4096, 256>;

region_measure only_region(const depth_map& m, segmenter& seg, std::int32_t threshold_um) {
  REQUIRE(seg.segment(m, threshold_um, segment_config{}) == status::ok);
  REQUIRE(seg.region_count() == 1);
  const result<region_measure> r = measure_region(m, seg, 0);
  REQUIRE(r.has_value());
  return *r;
}

TEST_CASE("regions: a two-step block gives its lowest cell and the height of its volume's centroid") {
  // 10 x 10 cells: the left half 400 um high, the right half 1200 um.
  map_store s(30, 30, 100, 100);
  paint(s.map, [](double x, double y) {
    if (x < 1000 || x >= 2000 || y < 1000 || y >= 2000) return 0.0;
    return x < 1500 ? 400.0 : 1200.0;
  });
  auto seg = std::make_unique<segmenter>();
  const region_measure r = only_region(s.map, *seg, 100);
  CHECK(r.cell_count == 100);
  CHECK(r.min_height_mm == doctest::Approx(0.4));
  CHECK(r.max_height_mm == doctest::Approx(1.2));
  // Columns of 400 and 1200 um, equal footprints: (400^2 + 1200^2) / (2 (400 + 1200)) = 500 um.
  CHECK(r.centroid_z_mm == doctest::Approx(0.5));
  CHECK(r.mean_height_mm == doctest::Approx(0.8));
}

TEST_CASE("regions: a box gives its volume, area, heights, box and axes exactly") {
  // 40 x 10 cells of 50 x 100 um, 1000 um high: 2 mm x 1 mm x 1 mm.
  map_store s(60, 30, 50, 100);
  paint(s.map, [](double x, double y) { return x >= 500 && x < 2500 && y >= 1000 && y < 2000 ? 1000.0 : 0.0; });
  auto seg = std::make_unique<segmenter>();
  const region_measure r = only_region(s.map, *seg, 100);
  CHECK(r.cell_count == 400);
  CHECK(r.volume_mm3 == doctest::Approx(2.0).epsilon(1e-12));  // eq. 16: 400 x 5000 um2 x 1000 um
  CHECK(r.area_mm2 == doctest::Approx(2.0).epsilon(1e-12));
  CHECK(r.max_height_mm == doctest::Approx(1.0));
  CHECK(r.min_height_mm == doctest::Approx(1.0));
  CHECK(r.mean_height_mm == doctest::Approx(1.0));
  CHECK(r.centroid_z_mm == doctest::Approx(0.5));    // a box's volume centroid: half its height
  CHECK(r.centroid_x_mm == doctest::Approx(1.475));  // cell centres 500 .. 2450
  CHECK(r.centroid_y_mm == doctest::Approx(1.45));   // 1000 .. 1900
  CHECK(r.x_first_cell == 10);
  CHECK(r.x_last_cell == 49);
  CHECK(r.x_min_mm == doctest::Approx(0.475));
  CHECK(r.x_max_mm == doctest::Approx(2.475));
  CHECK(r.axis_angle_rad == doctest::Approx(0.0));
  CHECK(r.length_mm == doctest::Approx(2.0));
  CHECK(r.width_mm == doctest::Approx(1.0));
  CHECK(r.width_moment_mm == doctest::Approx(1.0));
  CHECK_FALSE(r.touches_border);
}

TEST_CASE("regions: a triangular prism (bead) gives its volume within the derived error") {
  // Tent across X: z = H (1 - |x - xc| / a), apex on a cell centre, feet on cell edges
  // (a = 10.5 dx), 30 rows long. The midpoint rule of eq. 16 is exact on every cell inside one
  // linear piece; the apex cell counts H dx instead of H dx (1 - dx / (4a)): an excess of
  // H dx^2 dy / (4a) per row. Rounding to whole um adds at most 0.5 um x cell area per cell.
  const double dx = 100.0, dy = 100.0, h = 1000.0, a = 1050.0, xc = 4000.0;
  const int rows = 30;
  map_store s(81, 40, 100, 100);
  paint(s.map, [&](double x, double y) {
    const double t = 1.0 - std::fabs(x - xc) / a;
    return y >= 500 && y < 500 + rows * dy && t > 0.0 ? h * t : 0.0;
  });
  auto seg = std::make_unique<segmenter>();
  const region_measure r = only_region(s.map, *seg, 0);
  const double v_true = a * h * rows * dy * 1e-9;                      // mm3
  const double v_midpoint = v_true + rows * h * dx * dx * dy / (4.0 * a) * 1e-9;
  const double rounding = 0.5 * static_cast<double>(r.cell_count) * dx * dy * 1e-9;
  CHECK(std::fabs(r.volume_mm3 - v_midpoint) <= rounding);
  CHECK(std::fabs(r.volume_mm3 - v_true) <= rows * h * dx * dx * dy / (4.0 * a) * 1e-9 + rounding);
  // A bead along Y: length 3 mm, footprint 21 cells = 2.1 mm wide.
  CHECK(r.axis_angle_rad == doctest::Approx(pi / 2));
  CHECK(r.length_mm == doctest::Approx(3.0));
  CHECK(r.width_mm == doctest::Approx(2.1));
  MESSAGE("prism: volume " << r.volume_mm3 << " mm3, true " << v_true << " mm3 (error "
                           << (r.volume_mm3 - v_true) / v_true * 100.0 << " %), predicted midpoint sum "
                           << v_midpoint << " mm3, rounding bound " << rounding << " mm3");
}

TEST_CASE("regions: a hemisphere gives its volume within the per-cell oscillation bound") {
  // z = sqrt(R^2 - r^2). For each cell, both the true integral over the cell and eq. 16's
  // f(centre) dx dy lie in [min f, max f] dx dy over the cell, so
  // |V_eq16 - V| <= sum over cells of dx dy (max f - min f) (f = 0 outside the disc; f is
  // radial and decreasing, so max and min are at the cell's nearest and farthest points from
  // the centre), plus rounding 0.5 um x cell area per cell counted.
  const double R = 2000.0, cx = 5013.0, cy = 3981.0, dx = 50.0, dy = 50.0;
  map_store s(200, 160, 50, 50);
  auto f = [&](double r) { return r < R ? std::sqrt(R * R - r * r) : 0.0; };
  paint(s.map, [&](double x, double y) { return f(std::hypot(x - cx, y - cy)); });
  auto seg = std::make_unique<segmenter>();
  const region_measure r = only_region(s.map, *seg, 0);
  double bound = 0.0;
  for (std::int32_t j = 0; j < 160; ++j)
    for (std::int32_t i = 0; i < 200; ++i) {
      const double x0 = i * dx - dx / 2, x1 = x0 + dx, y0 = j * dy - dy / 2, y1 = y0 + dy;
      const double ex = std::max({x0 - cx, 0.0, cx - x1}), ey = std::max({y0 - cy, 0.0, cy - y1});
      const double fx = std::max(std::fabs(x0 - cx), std::fabs(x1 - cx));
      const double fy = std::max(std::fabs(y0 - cy), std::fabs(y1 - cy));
      bound += dx * dy * (f(std::hypot(ex, ey)) - f(std::hypot(fx, fy)));
    }
  bound = bound * 1e-9 + 0.5 * static_cast<double>(r.cell_count) * dx * dy * 1e-9;
  const double v_true = 2.0 / 3.0 * pi * R * R * R * 1e-9;
  CHECK(std::fabs(r.volume_mm3 - v_true) <= bound);
  CHECK(std::fabs(r.volume_mm3 - v_true) / v_true < 1e-3);  // what it actually achieves
  CHECK(r.max_height_mm == doctest::Approx(R * 1e-3).epsilon(1e-3));
  CHECK(r.centroid_x_mm == doctest::Approx(cx * 1e-3).epsilon(1e-3));
  CHECK(r.centroid_y_mm == doctest::Approx(cy * 1e-3).epsilon(1e-3));
  CHECK(r.area_mm2 == doctest::Approx(pi * R * R * 1e-6).epsilon(5e-3));
  MESSAGE("hemisphere R 2 mm on 50 um cells: volume " << r.volume_mm3 << " mm3, true " << v_true
                                                      << " mm3, error " << (r.volume_mm3 - v_true) / v_true * 100.0
                                                      << " %, rigorous bound " << bound / v_true * 100.0 << " %");
}

TEST_CASE("regions: an oblique elliptic bead: axis, length and mean width") {
  // Semi-axes 1500 x 300 um, major axis at 30 degrees, 25 um cells, 200 um high.
  const double a = 1500.0, b = 300.0, th = pi / 6, cx = 2500.0, cy = 2000.0;
  map_store s(200, 160, 25, 25);
  paint(s.map, [&](double x, double y) {
    const double u = (x - cx) * std::cos(th) + (y - cy) * std::sin(th);
    const double v = -(x - cx) * std::sin(th) + (y - cy) * std::cos(th);
    return (u * u) / (a * a) + (v * v) / (b * b) < 1.0 ? 200.0 : 0.0;
  });
  auto seg = std::make_unique<segmenter>();
  const region_measure r = only_region(s.map, *seg, 100);
  CHECK(r.axis_angle_rad == doctest::Approx(th).epsilon(0.01));
  CHECK(std::fabs(r.length_mm - 2.0 * a * 1e-3) <= 2.0 * 25.0 * 1e-3);
  CHECK(r.area_mm2 == doctest::Approx(pi * a * b * 1e-6).epsilon(0.01));
  CHECK(r.width_mm == doctest::Approx(pi * b / 2.0 * 1e-3).epsilon(0.03));  // area / length of an ellipse
  // Second-moment width of an ellipse: sqrt(12 b^2 / 4) = sqrt(3) b.
  CHECK(r.width_moment_mm == doctest::Approx(std::sqrt(3.0) * b * 1e-3).epsilon(0.02));
  CHECK(r.volume_mm3 == doctest::Approx(r.area_mm2 * 0.2).epsilon(1e-12));
  MESSAGE("elliptic bead: angle " << r.axis_angle_rad * 180.0 / pi << " deg (30), length " << r.length_mm
                                  << " mm (3.0), mean width " << r.width_mm << " mm (" << pi * b / 2e3 << ")");
}

TEST_CASE("regions: failures and measure_regions capacity") {
  map_store s(10, 10, 100, 100);
  paint(s.map, [](double x, double) { return x < 300 || x > 700 ? 500.0 : 0.0; });
  auto seg = std::make_unique<segmenter>();
  REQUIRE(seg->segment(s.map, 100, segment_config{}) == status::ok);
  REQUIRE(seg->region_count() == 2);
  CHECK(measure_region(s.map, *seg, 2).error() == status::invalid_argument);
  CHECK(measure_region(s.map, seg->runs(), seg->run_count(), 7).error() == status::not_found);
  region_measure out[2];
  CHECK(measure_regions(s.map, *seg, out, 1).error() == status::buffer_full);
  const result<std::size_t> n = measure_regions(s.map, *seg, out, 2);
  REQUIRE(n.has_value());
  CHECK(*n == 2);
  CHECK(out[0].cell_count == 30);
  CHECK(out[1].cell_count == 20);
  CHECK(out[0].touches_border);
}

TEST_CASE("regions: the rim volume over a local datum ring removes a ground offset and skips other parts") {
  // 100 x 40 cells of 50 x 100 um. The ground is 8 um high left of x = 3000 um (cells 0..59)
  // and 0 beyond. Part A: cells i 20..39, j 15..24, 1000 um above that ground. Part B: cells
  // i 47..49, j 15..24, 500 um: inside A's datum ring, but no ground.
  map_store s(100, 40, 50, 100);
  for (std::int32_t j = 0; j < 40; ++j)
    for (std::int32_t i = 0; i < 100; ++i) {
      std::int32_t z = i < 60 ? 8 : 0;
      if (i >= 20 && i <= 39 && j >= 15 && j <= 24) z += 1000;
      if (i >= 47 && i <= 49 && j >= 15 && j <= 24) z = 500;
      s.map.ref(i, j) = z;
    }
  auto seg = std::make_unique<segmenter>();
  REQUIRE(seg->segment(s.map, 100, segment_config{}) == status::ok);
  REQUIRE(seg->region_count() == 2);
  const std::size_t a = measure_region(s.map, *seg, 0)->centroid_x_mm < measure_region(s.map, *seg, 1)->centroid_x_mm ? 0 : 1;
  const std::int32_t blob = seg->region_blob(a);
  std::vector<std::uint8_t> mask(100 * 40);
  // Margin 3: the volume cells are (20 + 6) x (10 + 6) = 416, 200 of them A's. The ring of 6
  // beyond: (20 + 18) x (10 + 18) = 1064 cells less those 416, less the 2 x 10 cells of B
  // inside it (i 47, 48): 628 ground cells, all 8 um.
  const result<local_datum_volume> v =
      region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, 6, 100, mask.data(), mask.size());
  REQUIRE(v.has_value());
  CHECK(v->volume_cells == 416);
  CHECK(v->ring_cells == 628);
  CHECK(v->datum_um == doctest::Approx(8.0).epsilon(1e-12));
  CHECK(v->volume_mm3 == doctest::Approx(200 * 5000.0 * 1000.0 * 1e-9).epsilon(1e-12));  // 1 mm3, the part alone
  CHECK(mask[static_cast<std::size_t>(15) * 100 + 20] == 2);
  CHECK(mask[static_cast<std::size_t>(15) * 100 + 45] == 1);
  CHECK(mask[static_cast<std::size_t>(15) * 100 + 49] == 0);
  // Over the levelled plane (no ring) the offset counts on all 416 cells.
  const result<double> plain = region_volume_with_rim_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, mask.data(), mask.size());
  REQUIRE(plain.has_value());
  CHECK(*plain == doctest::Approx((200 * 1008.0 + 216 * 8.0) * 5000.0 * 1e-9).epsilon(1e-12));
  // An invalid ring cell is skipped; a ring with no valid ground leaves the plane as datum.
  s.map.ref(15, 20) = depth_invalid_um;
  const result<local_datum_volume> v2 =
      region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, 6, 100, mask.data(), mask.size());
  REQUIRE(v2.has_value());
  CHECK(v2->ring_cells == 627);
  const result<local_datum_volume> v3 =
      region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, 6, 5, mask.data(), mask.size());
  REQUIRE(v3.has_value());
  CHECK(v3->ring_cells == 0);
  CHECK(v3->datum_um == 0.0);
  CHECK(v3->volume_mm3 == doctest::Approx(*plain).epsilon(1e-12));
  CHECK(region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, -1, 100, mask.data(), mask.size()).error() ==
        status::invalid_argument);
  CHECK(region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, 6, -1, mask.data(), mask.size()).error() ==
        status::invalid_argument);
  CHECK(region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), 99, 3, 6, 100, mask.data(), mask.size()).error() ==
        status::not_found);
  CHECK(region_volume_local_datum_mm3(s.map, seg->runs(), seg->run_count(), blob, 3, 6, 100, mask.data(), mask.size() - 1).error() ==
        status::invalid_argument);
}

TEST_CASE("regions: scan to volume, end to end (profiles, tilt, fit, Otsu, segment, eq. 16)") {
  // 10 x 6 mm at 50 um; a base plane tilted ~0.8 degree; a 2 x 1 x 0.8 mm box (edges on cell
  // edges) and a hemisphere of radius 1.5 mm stand on it (heights vertical). Profiles every
  // 50 um along Y (trigger pitch), points every 37 um along X.
  const double sx = 0.012, sy = -0.008, base = 500.0, R = 1500.0, hx = 7000.0, hy = 3000.0;
  auto surface = [&](double x, double y) {
    double z = base + sx * x + sy * y;
    if (x >= 975 && x < 2975 && y >= 975 && y < 1975) z += 800.0;
    const double r = std::hypot(x - hx, y - hy);
    if (r < R) z += std::sqrt(R * R - r * r);
    return z;
  };
  map_store s(200, 120, 50, 50);
  auto builder = std::make_unique<depth_map_builder<256>>();
  depth_builder_config bc;
  bc.trigger_pitch_um_q16 = 50 * 65536;
  bc.max_gap_um = 100;
  REQUIRE(builder->begin(s.map, bc) == status::ok);
  std::vector<profile_point_um> pts;
  for (std::int64_t t = 0; t < 120; ++t) {
    pts.clear();
    for (std::int32_t x = 0; x < 10000; x += 37)
      pts.push_back({x, static_cast<std::int32_t>(std::lround(surface(x, 50.0 * static_cast<double>(t))))});
    REQUIRE(builder->push_profile_trigger(t, pts.data(), pts.size()).value() == profile_fate::accepted);
  }
  REQUIRE(builder->finish() == status::ok);
  CHECK(s.map.valid_count() == 200 * 120);

  const result<plane_fit_result> fit = fit_datum_plane(s.map, whole_map(s.map));
  REQUIRE(fit.has_value());
  REQUIRE(rectify_to_plane(s.map, fit->plane, rectify_height::vertical_offset).has_value());

  std::uint32_t bins[256];
  const result<std::int32_t> otsu = otsu_height_threshold_um(s.map, -100, 10, bins, 256);
  REQUIRE(otsu.has_value());
  CHECK(*otsu > 20);
  CHECK(*otsu < 800);

  // Segment just above the ground noise: a high threshold (Otsu's) cuts the hemisphere's rim,
  // losing (2 pi / 3) T^3 of it (T = threshold); at T = 20 um that is 1.7e-5 mm3.
  auto seg = std::make_unique<segmenter>();
  segment_config sc;
  sc.min_area_mm2 = 0.1;
  REQUIRE(seg->segment(s.map, 20, sc) == status::ok);
  REQUIRE(seg->region_count() == 2);
  const region_measure box = measure_region(s.map, *seg, 0).value();
  const region_measure dome = measure_region(s.map, *seg, 1).value();
  const double v_box = 1.6, v_dome = 2.0 / 3.0 * pi * 1.5 * 1.5 * 1.5;
  CHECK(box.volume_mm3 == doctest::Approx(v_box).epsilon(2e-3));
  CHECK(dome.volume_mm3 == doctest::Approx(v_dome).epsilon(3e-3));
  CHECK(box.length_mm == doctest::Approx(2.0).epsilon(0.03));
  CHECK(box.width_mm == doctest::Approx(1.0).epsilon(0.03));
  CHECK(dome.max_height_mm == doctest::Approx(1.5).epsilon(3e-3));
  // With Otsu's threshold the dome loses its rim: (2 pi / 3) T^3.
  REQUIRE(seg->segment(s.map, *otsu, sc) == status::ok);
  const region_measure dome_otsu = measure_region(s.map, *seg, 1).value();
  const double rim = 2.0 / 3.0 * pi * std::pow(*otsu * 1e-3, 3.0);
  CHECK(dome_otsu.volume_mm3 < dome.volume_mm3);
  CHECK(dome.volume_mm3 - dome_otsu.volume_mm3 == doctest::Approx(rim).epsilon(0.1));
  MESSAGE("end to end: tilt " << fit->plane.tilt_rad() * 180.0 / pi << " deg, fit RMS " << fit->rms_residual_um
                              << " um; box " << box.volume_mm3 << " mm3 (1.6, error "
                              << (box.volume_mm3 - v_box) / v_box * 100.0 << " %), hemisphere " << dome.volume_mm3
                              << " mm3 (" << v_dome << ", error " << (dome.volume_mm3 - v_dome) / v_dome * 100.0
                              << " %); Otsu threshold " << *otsu << " um cuts " << dome.volume_mm3 - dome_otsu.volume_mm3
                              << " mm3 of the hemisphere (predicted " << rim << ")");
}

// measure_scan_regions measures each region over the runs of its rows and the box of its rim
// and ring only: the measures must equal measure_region over the whole run table, and the rim
// volumes a brute-force Chebyshev-distance computation over the whole map, on random maps of
// many dots (some at the border, noise, holes, random margins and rings).
TEST_CASE("regions: measure_scan_regions equals whole-table measures and brute-force rim volumes") {
  sim::rng rng(0x16a11u);
  for (int trial = 0; trial < 6; ++trial) {
    const std::int32_t w = rng.uniform_int(40, 120), h = rng.uniform_int(30, 80);
    map_store s(w, h, 100, rng.uniform_int(50, 150));
    const int dots = rng.uniform_int(3, 12);
    double cx[12], cy[12], rad[12], top[12];
    for (int d = 0; d < dots; ++d) {
      cx[d] = rng.uniform(-2.0, w + 2.0);
      cy[d] = rng.uniform(-2.0, h + 2.0);
      rad[d] = rng.uniform(2.0, 8.0);
      top[d] = rng.uniform(100.0, 900.0);
    }
    for (std::int32_t j = 0; j < h; ++j)
      for (std::int32_t i = 0; i < w; ++i) {
        double z = 8.0 * rng.normal();
        for (int d = 0; d < dots; ++d) {
          const double q = ((i - cx[d]) * (i - cx[d]) + (j - cy[d]) * (j - cy[d])) / (rad[d] * rad[d]);
          if (q < 1.0) z += top[d] * std::sqrt(1.0 - q);
        }
        s.map.ref(i, j) = rng.uniform01() < 0.05 ? depth_invalid_um : static_cast<std::int32_t>(std::lround(z));
      }
    scan_analysis_config cfg{};
    cfg.datum = datum_source::none;
    cfg.segment.min_area_mm2 = 0.0;
    cfg.rim_margin_cells = rng.uniform_int(0, 5);
    cfg.datum_ring_cells = rng.uniform_int(0, 4);
    auto seg = std::make_unique<segmenter>();
    std::vector<scan_region> out(64);
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(w) * h);
    const result<scan_volume_result> r = analyse_scan_map(s.map, cfg, *seg, out.data(), out.size(), mask.data(), mask.size());
    REQUIRE(r.has_value());
    REQUIRE(r->regions_written == seg->region_count());
    CHECK(r->regions_written > 0);
    CAPTURE(trial);
    for (std::size_t k = 0; k < r->regions_written; ++k) {
      const std::int32_t blob = seg->region_blob(k);
      const result<region_measure> m = measure_region(s.map, seg->runs(), seg->run_count(), blob);
      REQUIRE(m.has_value());
      const region_measure& g = out[k].measure;
      CHECK(g.cell_count == m->cell_count);
      CHECK(g.height_sum_um == m->height_sum_um);
      CHECK(g.max_height_mm == m->max_height_mm);
      CHECK(g.min_height_mm == m->min_height_mm);
      CHECK(g.centroid_z_mm == m->centroid_z_mm);
      CHECK(g.centroid_x_mm == m->centroid_x_mm);
      CHECK(g.centroid_y_mm == m->centroid_y_mm);
      CHECK(g.x_first_cell == m->x_first_cell);
      CHECK(g.y_last_cell == m->y_last_cell);
      CHECK(g.axis_angle_rad == m->axis_angle_rad);
      CHECK(g.length_mm == m->length_mm);
      CHECK(g.width_moment_mm == m->width_moment_mm);
      CHECK(g.touches_border == m->touches_border);
      // Brute force: each valid cell within Chebyshev margin of the region sums, within
      // margin + ring it is ring ground if |z| <= threshold.
      std::int64_t sum = 0, ring_sum = 0, vol_cells = 0, ring_cells = 0;
      for (std::int32_t j = 0; j < h; ++j)
        for (std::int32_t i = 0; i < w; ++i) {
          if (!s.map.valid(i, j)) continue;
          std::int32_t dist = 1 << 30;
          for (std::size_t q = 0; q < seg->run_count(); ++q) {
            const pixel_run& run = seg->runs()[q];
            if (run.blob != blob) continue;
            const std::int32_t dxc = i < run.x_first ? run.x_first - i : (i > run.x_last ? i - run.x_last : 0);
            const std::int32_t dyc = std::abs(j - run.row);
            dist = std::min(dist, std::max(dxc, dyc));
          }
          const std::int32_t z = s.map.at(i, j);
          if (dist <= cfg.rim_margin_cells) {
            sum += z;
            ++vol_cells;
          } else if (cfg.datum_ring_cells > 0 && dist <= cfg.rim_margin_cells + cfg.datum_ring_cells &&
                     std::abs(z) <= cfg.threshold_um) {
            ring_sum += z;
            ++ring_cells;
          }
        }
      const double datum = ring_cells > 0 ? static_cast<double>(ring_sum) / static_cast<double>(ring_cells) : 0.0;
      const double volume = (static_cast<double>(sum) - datum * static_cast<double>(vol_cells)) * s.map.dx_um() *
                            s.map.dy_um() * 1e-9;
      CHECK(out[k].datum_ring_cells == static_cast<std::size_t>(ring_cells));
      CHECK(out[k].local_datum_um == datum);
      CHECK(out[k].volume_with_rim_mm3 == volume);
    }
  }
}

}  // namespace ridgeline_test_regions
