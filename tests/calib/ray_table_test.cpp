// The ray table (calib/ray_table.hpp) against the exact double path (map_profile_um) on random
// sensors, both axes, and its refusals.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "calib_fixture.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/profile_mapping.hpp"
#include "ridgeline/calib/ray_table.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/sim/random_sensor.hpp"
#include "ridgeline/sim/rng.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_ray_table {

using namespace ridgeline;
using namespace ridgeline::calib;

namespace {

// A window of the sensor's image: pixel (u, v) of the window is (u + ox, v + oy) of the full
// image (the lens and the geometry of that part of the image, in a small table).
sensor_calibration window(const sensor_calibration& full, std::int32_t ox, std::int32_t oy, std::int32_t w,
                          std::int32_t h) {
  sensor_calibration c = full;
  c.camera.cx_px -= ox;
  c.camera.cy_px -= oy;
  c.image_width_px = w;
  c.image_height_px = h;
  return c;
}

struct comparison {
  long compared = 0, identical = 0, off_by_one = 0, worse = 0;
  long both_failed = 0, table_only_failed = 0, exact_only_failed = 0;
  long y_compared = 0;
  long far = 0, far_worse = 0;  // exact |Z| beyond the measuring range
  double max_y_error_um = 0.0, max_y_spread_error_um = 0.0;
};

// `passes` profiles over every line of `axis`, each line with a measured point at a random
// position along it (pixel centres and both ends of the line in the first pass), through both
// map_profile_um (the double path) and map_profile_ray_um; the two outputs are matched line by
// line (each path leaves its failures out, which map_to_world and evaluate() tell apart) and
// compared point by point.
void compare(const sensor_calibration& cal, stripe_axis axis, const ray_table& t, std::uint64_t seed,
             std::int32_t passes, double z_limit_mm, comparison& c) {
  const std::int32_t lines = ray_table::lines_for(axis, cal.image_width_px, cal.image_height_px);
  const std::int32_t len = ray_table::length_for(axis, cal.image_width_px, cal.image_height_px);
  sim::rng g(seed);
  std::vector<stripe_point> pts(static_cast<std::size_t>(lines));
  std::vector<profile_point_um> a(pts.size()), b(pts.size());
  for (std::int32_t pass = 0; pass < passes; ++pass) {
    for (std::int32_t line = 0; line < lines; ++line) {
      stripe_point& p = pts[static_cast<std::size_t>(line)];
      p.source = point_source::measured;
      const std::int32_t r = g.uniform_int(0, (len - 1) * 256);
      const std::int32_t first[4] = {0, (len - 1) * 256, (r >> 8) << 8, r};
      p.x = subpixel::from_q8(pass == 0 ? first[line % 4] : r);
    }
    std::size_t na = 0, nb = 0;
    profile_mapping_stats ms;
    ray_mapping_stats rs;
    REQUIRE(map_profile_um(cal, pts.data(), pts.size(), axis, a.data(), a.size(), na, ms) == status::ok);
    REQUIRE(map_profile_ray_um(t, pts.data(), pts.size(), b.data(), b.size(), nb, rs) == status::ok);
    CHECK(rs.lines == ms.lines);
    CHECK(rs.mapped + rs.map_failed + rs.outside_image == static_cast<std::uint32_t>(lines));
    CHECK(rs.outside_image == 0);
    std::size_t ia = 0, ib = 0;
    for (std::int32_t line = 0; line < lines; ++line) {
      const stripe_point& p = pts[static_cast<std::size_t>(line)];
      const double x = p.x.px();
      const double u = axis == stripe_axis::rows ? x : static_cast<double>(line);
      const double v = axis == stripe_axis::rows ? static_cast<double>(line) : x;
      const result<Eigen::Vector3d> w = map_to_world(cal, u, v);
      const bool exact_ok = w && std::fabs(std::round(w->x() * 1000.0)) < 2147483647.0 &&
                            std::fabs(std::round(w->z() * 1000.0)) < 2147483647.0;
      std::int32_t tx = 0, tz = 0;
      const bool table_ok = t.evaluate(line, p.x.q8, tx, tz) == status::ok;
      if (!exact_ok && !table_ok) { ++c.both_failed; continue; }
      if (!exact_ok) { ++c.exact_only_failed; ++ib; continue; }
      if (!table_ok) { ++c.table_only_failed; ++ia; continue; }
      REQUIRE(ia < na);
      REQUIRE(ib < nb);
      const profile_point_um e = a[ia++], r = b[ib++];
      CHECK(r.x_um == tx);
      CHECK(r.z_um == tz);
      const long dx = std::labs(static_cast<long>(e.x_um) - r.x_um), dz = std::labs(static_cast<long>(e.z_um) - r.z_um);
      if (std::fabs(w->z()) > z_limit_mm) {
        ++c.far;
        c.far_worse += dx > 1 || dz > 1;
        continue;
      }
      ++c.compared;
      if (dx == 0 && dz == 0) ++c.identical;
      else if (dx <= 1 && dz <= 1) ++c.off_by_one;
      else {
        if (++c.worse < 5)
          MESSAGE("off by more than 1 um: line " << line << " at " << p.x.q8 << "/256 px: exact " << e.x_um << ", "
                                                 << e.z_um << " table " << r.x_um << ", " << r.z_um);
      }
      if (t.y_known) {
        const double y_table = static_cast<double>(t.y0_um) + static_cast<double>(t.y_linear_q20(r.x_um, r.z_um)) /
                                                                   static_cast<double>(1 << ray_table::y_frac_bits);
        c.max_y_error_um = std::fmax(c.max_y_error_um, std::fabs(y_table - w->y() * 1000.0));
        ++c.y_compared;
      }
    }
    CHECK(ia == na);
    CHECK(ib == nb);
    if (t.y_known && nb > 0 && c.far == 0) c.max_y_spread_error_um = std::fmax(c.max_y_spread_error_um,
                                                               std::fabs(static_cast<double>(rs.y_spread_um()) - ms.y_spread_um()));
  }
}

// map_profile_ray_um's definition point by point: each line's point through evaluate(), with
// the counts and the Y range as its documentation states them.
struct reference_profile {
  std::vector<profile_point_um> points;
  ray_mapping_stats stats;
};
reference_profile map_by_evaluate(const ray_table& t, const std::vector<stripe_point>& pts, bool y_range) {
  reference_profile r;
  r.stats.lines = static_cast<std::uint32_t>(pts.size());
  std::int64_t y_lo = INT64_MAX, y_hi = INT64_MIN;
  for (std::size_t line = 0; line < pts.size(); ++line) {
    const stripe_point& p = pts[line];
    if (p.source == point_source::none) { ++r.stats.no_point; continue; }
    if (p.source != point_source::measured) { ++r.stats.gap_filled; continue; }
    std::int32_t x = 0, z = 0;
    const status s = t.evaluate(static_cast<std::int32_t>(line), p.x.q8, x, z);
    if (s == status::not_found) { ++r.stats.map_failed; continue; }
    if (s != status::ok) { ++r.stats.outside_image; continue; }
    r.points.push_back(profile_point_um{x, z});
    const std::int64_t y = t.y_linear_q20(x, z);
    y_lo = y < y_lo ? y : y_lo;
    y_hi = y > y_hi ? y : y_hi;
  }
  r.stats.mapped = static_cast<std::uint32_t>(r.points.size());
  if (y_range && t.y_known && !r.points.empty()) {
    r.stats.y_min_um = t.y0_um + ray_table::round_shift(y_lo, ray_table::y_frac_bits);
    r.stats.y_max_um = t.y0_um + ray_table::round_shift(y_hi, ray_table::y_frac_bits);
  }
  return r;
}

// The scan path of detail/event_scan.hpp, put back when the test ends.
struct scan_path_guard {
  ridgeline::detail::scan_path saved = ridgeline::detail::active_scan_path();
  ~scan_path_guard() { (void)ridgeline::detail::set_scan_path(saved); }
};

}  // namespace

// The vector mapping (detail::map_ray_avx2, four lines at a time where the CPU has AVX2) and
// the scalar loop, each forced through set_scan_path, against evaluate() point by point: every
// point, count and Y range the same, on random sensors with profiles that mix the usual points
// with everything that leaves the four-at-a-time case (no point, gap-filled points, positions
// on a node, at and beyond the image's ends, invalid nodes around the point), line counts that
// are not a multiple of four, and both the full and a coarser pitch.
TEST_CASE("ray table: the vector and the scalar mapping give evaluate()'s points, counts and Y range") {
  using ridgeline::detail::scan_path;
  scan_path_guard guard;
  static sim::random_sensor s;
  long usual_groups = 0, paths_run = 0;
  for (std::uint64_t seed = 11; seed <= 16; ++seed) {
    REQUIRE(sim::draw_random_sensor(seed, s) == status::ok);
    sim::rng g(seed * 31);
    const std::int32_t w = g.uniform_int(40, 130), h = g.uniform_int(30, 90);
    const sensor_calibration cal = window(s.truth, g.uniform_int(0, s.truth.image_width_px - w),
                                          g.uniform_int(0, s.truth.image_height_px - h), w, h);
    const stripe_axis axis = seed % 2 ? stripe_axis::cols : stripe_axis::rows;
    const std::int32_t shift = seed == 16 ? 1 : 0;
    std::vector<std::int32_t> storage(ray_table::values_for(axis, w, h, shift));
    ray_table t;
    REQUIRE(build_ray_table(cal, axis, shift, storage.data(), storage.size(), t) == status::ok);
    const std::int32_t lines = t.lines(), len = t.length_px();
    // A few invalid nodes at random (pixels that do not map).
    for (int k = 0; k < 6; ++k) {
      const std::int32_t line = g.uniform_int(0, lines - 1), node = g.uniform_int(0, t.nodes_per_line - 1);
      std::int32_t* n = storage.data() + 2 * (static_cast<std::ptrdiff_t>(line) * t.nodes_per_line + node);
      n[0] = n[1] = ray_table::invalid_node;
    }
    for (int pass = 0; pass < 6; ++pass) {
      const std::size_t count = static_cast<std::size_t>(lines - g.uniform_int(0, 3));
      std::vector<stripe_point> pts(count);
      for (std::size_t line = 0; line < count; ++line) {
        stripe_point& p = pts[line];
        const std::int32_t kind = g.uniform_int(0, 39);  // 6 in 40 away from the usual case
        p.source = kind == 0 ? point_source::none : kind == 1 ? point_source::interpolated : point_source::measured;
        const std::int32_t r = g.uniform_int(0, (len - 1) * 256);
        p.x = subpixel::from_q8(kind == 2   ? (r >> 8) << 8            // on a node
                                : kind == 3 ? (len - 1) * 256         // the last pixel
                                : kind == 4 ? (len - 1) * 256 + 1     // past it
                                : kind == 5 ? -1 - g.uniform_int(0, 300)  // before the first
                                            : r);
      }
      for (std::size_t line = 0; line + 4 <= count; line += 4) {
        bool usual = true;
        for (std::size_t k = line; k < line + 4; ++k)
          usual = usual && pts[k].source == point_source::measured && pts[k].x.q8 % 256 != 0 && pts[k].x.q8 > 0 &&
                  pts[k].x.q8 < (len - 1) * 256;
        usual_groups += usual;
      }
      for (const bool y_range : {true, false}) {
        const reference_profile ref = map_by_evaluate(t, pts, y_range);
        for (const scan_path path : {scan_path::scalar, scan_path::avx2, scan_path::avx512}) {
          if (!ridgeline::detail::set_scan_path(path)) continue;
          ++paths_run;
          std::vector<profile_point_um> out(count + 3);
          std::size_t n = 0;
          ray_mapping_stats st;
          REQUIRE(map_profile_ray_um(t, pts.data(), count, out.data(), count, n, st, y_range) == status::ok);
          INFO("seed " << seed << ", pass " << pass << ", path " << ridgeline::detail::scan_path_name(path)
                       << ", y range " << y_range);
          REQUIRE(n == ref.points.size());
          long differing = 0;
          for (std::size_t i = 0; i < n; ++i)
            differing += out[i].x_um != ref.points[i].x_um || out[i].z_um != ref.points[i].z_um;
          CHECK(differing == 0);
          CHECK(st.lines == ref.stats.lines);
          CHECK(st.mapped == ref.stats.mapped);
          CHECK(st.no_point == ref.stats.no_point);
          CHECK(st.gap_filled == ref.stats.gap_filled);
          CHECK(st.map_failed == ref.stats.map_failed);
          CHECK(st.outside_image == ref.stats.outside_image);
          CHECK(st.y_min_um == ref.stats.y_min_um);
          CHECK(st.y_max_um == ref.stats.y_max_um);
        }
      }
    }
  }
  MESSAGE("groups of four in the usual case: " << usual_groups << "; profiles mapped by a forced path: " << paths_run
                                                << " (AVX2 here: "
                                                << ridgeline::detail::scan_path_available(scan_path::avx2) << ")");
  CHECK(usual_groups > 100);  // the four-at-a-time case is exercised, not only the fallbacks
  CHECK(paths_run >= 6 * 6 * 2);
}

// Values exactly half-way between two micrometres round away from zero on every path: a
// hand-made table whose four nodes around each point are equal (the cubic then gives that value
// at any position, since its weights sum to 1) and hold an odd number of 1/512 um, positive and
// negative (the sums such rounding meets are too rare to come up at random).
TEST_CASE("ray table: halves of a micrometre round away from zero on the vector and the scalar path") {
  using ridgeline::detail::scan_path;
  scan_path_guard guard;
  constexpr std::int32_t lines = 16, length = 8;
  const std::int32_t per_line = ray_table::nodes_per_line_for(length, 0);
  std::vector<std::int32_t> nodes(static_cast<std::size_t>(2 * lines * per_line));
  ray_table t;
  t.axis = stripe_axis::cols;
  t.width_px = lines;
  t.height_px = length;
  t.pitch_shift = 0;
  t.nodes_per_line = per_line;
  t.nodes = nodes.data();
  std::vector<stripe_point> pts(static_cast<std::size_t>(lines));
  std::vector<std::int32_t> want_x(pts.size()), want_z(pts.size());
  for (std::int32_t line = 0; line < lines; ++line) {
    // X = (2 line - 15) / 2 um - 3 um (odd halves from -10.5 to 4.5 um); Z its negative minus 40 um.
    const std::int32_t x_q8 = (2 * line - 15) * 128 - 3 * 256, z_q8 = -x_q8 - 40 * 256;
    for (std::int32_t k = 0; k < per_line; ++k) {
      nodes[static_cast<std::size_t>(2 * (line * per_line + k))] = x_q8;
      nodes[static_cast<std::size_t>(2 * (line * per_line + k) + 1)] = z_q8;
    }
    const auto away = [](std::int32_t v_q8) { return v_q8 >= 0 ? (v_q8 + 128) / 256 : -((-v_q8 + 128) / 256); };
    want_x[static_cast<std::size_t>(line)] = away(x_q8);
    want_z[static_cast<std::size_t>(line)] = away(z_q8);
    pts[static_cast<std::size_t>(line)].source = point_source::measured;
    pts[static_cast<std::size_t>(line)].x = subpixel::from_q8(256 * (1 + line % 5) + 1 + 13 * line);
  }
  long paths_run = 0;
  for (const scan_path path : {scan_path::scalar, scan_path::avx2, scan_path::avx512}) {
    if (!ridgeline::detail::set_scan_path(path)) continue;
    ++paths_run;
    std::vector<profile_point_um> out(pts.size());
    std::size_t n = 0;
    ray_mapping_stats st;
    REQUIRE(map_profile_ray_um(t, pts.data(), pts.size(), out.data(), out.size(), n, st, false) == status::ok);
    REQUIRE(n == pts.size());
    for (std::size_t i = 0; i < n; ++i) {
      INFO("path " << ridgeline::detail::scan_path_name(path) << ", line " << i);
      CHECK(out[i].x_um == want_x[i]);
      CHECK(out[i].z_um == want_z[i]);
    }
  }
  CHECK(paths_run >= 1);
}

// The measuring range of a random sensor: world points within its stand-off of the platform
// (|Z| <= stand-off); beyond that the rays meet the laser plane near its horizon, metres away,
// where neither path measures anything (counted and reported apart).
TEST_CASE("ray table: the double path's integer micrometres on random sensors, both axes") {
  // 8 random sensors, a 192 x 160 window at a random place in each, axis cols and rows in turn.
  static sim::random_sensor s;
  comparison total;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    REQUIRE(sim::draw_random_sensor(seed, s) == status::ok);
    const sensor_calibration& full = s.truth;
    sim::rng g(seed * 77);
    const std::int32_t w = 192, h = 160;
    const std::int32_t ox = g.uniform_int(0, full.image_width_px - w);
    const std::int32_t oy = g.uniform_int(0, full.image_height_px - h);
    const sensor_calibration cal = window(full, ox, oy, w, h);
    const stripe_axis axis = seed % 2 ? stripe_axis::cols : stripe_axis::rows;
    std::vector<std::int32_t> storage(ray_table::values_for(axis, w, h, 0));
    ray_table t;
    REQUIRE(build_ray_table(cal, axis, 0, storage.data(), storage.size(), t) == status::ok);
    comparison c;
    compare(cal, axis, t, seed, 24, s.standoff_mm, c);
    MESSAGE("sensor " << seed << " (" << full.image_width_px << " x " << full.image_height_px << ", window at " << ox
                      << ", " << oy << ", axis " << (axis == stripe_axis::cols ? "cols" : "rows") << "): " << c.compared
                      << " points, " << c.identical << " identical, " << c.off_by_one << " 1 um off, " << c.worse
                      << " worse; beyond the range " << c.far << " (" << c.far_worse << " worse); failed: both "
                      << c.both_failed << ", table only " << c.table_only_failed << ", exact only "
                      << c.exact_only_failed << "; Y max error " << c.max_y_error_um << " um, spread "
                      << c.max_y_spread_error_um << " um");
    total.compared += c.compared;
    total.identical += c.identical;
    total.off_by_one += c.off_by_one;
    total.worse += c.worse;
    total.far += c.far;
    total.table_only_failed += c.table_only_failed;
    total.exact_only_failed += c.exact_only_failed;
    // Y = y0 + yx X + yz Z from the rounded X and Z: within 0.5 (|yx| + |yz|) um (+ the slopes' 2^-20).
    if (t.y_known) {
      const double bound = 0.5 * (std::fabs(static_cast<double>(t.yx_q20)) + std::fabs(static_cast<double>(t.yz_q20))) /
                               static_cast<double>(1 << ray_table::y_frac_bits) + 0.6;
      CHECK(c.max_y_error_um <= bound);
      CHECK(c.max_y_spread_error_um <= 2.0 * bound);
    }
  }
  const double share = static_cast<double>(total.identical) / static_cast<double>(total.compared);
  MESSAGE("all: " << total.compared << " points in the measuring range, identical " << 100.0 * share << " %, "
                  << total.off_by_one << " 1 um off, " << total.worse << " worse; beyond it " << total.far
                  << "; only the table failed: " << total.table_only_failed << ", only the double path: "
                  << total.exact_only_failed);
  // Measured (seeds 1..8): 99.8 % identical, the rest 1 um off, none worse; the table fails
  // nowhere the double path maps. Asserted with a margin.
  CHECK(total.compared > 8 * 3000);
  CHECK(total.worse == 0);
  CHECK(share >= 0.995);
  CHECK(total.exact_only_failed == 0);
}

TEST_CASE("ray table: coarser node pitches, the default sensor, and their error") {
  // The calib tests' default sensor (640 x 480, k1 = -0.08), whole image, axis cols: the memory
  // and the error of nodes every 1, 2, 4, 8 and 16 px.
  const sensor_calibration cal = calib_fixture::default_sensor();
  double identical_at_1 = 0.0;
  for (std::int32_t shift = 0; shift <= ray_table::max_pitch_shift; ++shift) {
    std::vector<std::int32_t> storage(ray_table::values_for(stripe_axis::cols, 640, 480, shift));
    ray_table t;
    REQUIRE(build_ray_table(cal, stripe_axis::cols, shift, storage.data(), storage.size(), t) == status::ok);
    CHECK(t.nodes_per_line == ((480 - 1) >> shift) + 4);
    comparison c;
    compare(cal, stripe_axis::cols, t, 5, 4, 1e9, c);
    MESSAGE("pitch " << (1 << shift) << " px: " << storage.size() * 4 / 1024 << " KiB, " << c.compared << " points, "
                     << 100.0 * static_cast<double>(c.identical) / static_cast<double>(c.compared) << " % identical, "
                     << c.off_by_one << " 1 um off, " << c.worse << " worse");
    CHECK(c.compared == 4 * 640);
    // Measured: 1 px 99.9 % identical, 2 px 99.5 %, 4 px 94.9 %, none of them more than 1 um
    // off; 8 px up to 41 um off, 16 px more.
    if (shift <= 2) CHECK(c.worse == 0);
    if (shift == 0) identical_at_1 = static_cast<double>(c.identical) / static_cast<double>(c.compared);
  }
  CHECK(identical_at_1 >= 0.995);
}

TEST_CASE("ray table: refusals, invalid nodes and points outside the image") {
  const sensor_calibration cal = window(calib_fixture::default_sensor(), 0, 0, 64, 48);
  std::vector<std::int32_t> storage(ray_table::values_for(stripe_axis::cols, 64, 48, 0));
  CHECK(storage.size() == 2u * 64u * 51u);
  ray_table t;
  // Bad arguments: nothing written.
  CHECK(t.nodes == nullptr);
  CHECK(build_ray_table(cal, stripe_axis::cols, -1, storage.data(), storage.size(), t) == status::invalid_argument);
  CHECK(build_ray_table(cal, stripe_axis::cols, ray_table::max_pitch_shift + 1, storage.data(), storage.size(), t) ==
        status::invalid_argument);
  CHECK(build_ray_table(cal, stripe_axis::cols, 0, nullptr, storage.size(), t) == status::too_large);
  CHECK(build_ray_table(cal, stripe_axis::cols, 0, storage.data(), storage.size() - 1, t) == status::too_large);
  CHECK(build_ray_table(cal, stripe_axis::rows, 0, storage.data(), ray_table::values_for(stripe_axis::rows, 64, 48, 0) - 1,
                        t) == status::too_large);
  sensor_calibration empty = cal;
  empty.image_width_px = 0;
  CHECK(build_ray_table(empty, stripe_axis::cols, 0, storage.data(), storage.size(), t) == status::invalid_argument);
  CHECK(ray_table::values_for(stripe_axis::cols, 0, 48, 0) == 0u);
  REQUIRE(build_ray_table(cal, stripe_axis::cols, 0, storage.data(), storage.size(), t) == status::ok);

  std::int32_t x = 0, z = 0;
  // Points outside the image.
  CHECK(t.evaluate(-1, 0, x, z) == status::invalid_argument);
  CHECK(t.evaluate(64, 0, x, z) == status::invalid_argument);
  CHECK(t.evaluate(0, -1, x, z) == status::invalid_argument);
  CHECK(t.evaluate(0, 47 * 256 + 1, x, z) == status::invalid_argument);
  CHECK(t.evaluate(63, 47 * 256, x, z) == status::ok);
  ray_table unset;
  CHECK(unset.evaluate(0, 0, x, z) == status::invalid_argument);

  // A profile: refusals (nothing written) and the counts of every point.
  stripe_point pts[64] = {};
  profile_point_um out[64];
  std::size_t n = 99;
  ray_mapping_stats st;
  CHECK(map_profile_ray_um(unset, pts, 64, out, 64, n, st) == status::invalid_argument);
  CHECK(n == 0);
  CHECK(map_profile_ray_um(t, nullptr, 64, out, 64, n, st) == status::invalid_argument);
  CHECK(map_profile_ray_um(t, pts, 64, nullptr, 64, n, st) == status::invalid_argument);
  CHECK(map_profile_ray_um(t, pts, 64, out, 63, n, st) == status::invalid_argument);
  stripe_point more[65] = {};
  profile_point_um more_out[65];
  CHECK(map_profile_ray_um(t, more, 65, more_out, 65, n, st) == status::invalid_argument);  // more lines than the image
  for (int i = 0; i < 64; ++i) {
    pts[i].source = point_source::measured;
    pts[i].x = subpixel::from_q8(i * 180);
  }
  pts[3].source = point_source::none;
  pts[4].source = point_source::interpolated;
  pts[5].x = subpixel::from_q8(48 * 256);  // past the last row
  pts[6].x = subpixel::from_q8(-3);
  // An invalid node (a pixel that does not map) on line 7 at row 10: positions on it or
  // in the intervals beside it fail; one node further the interpolation is linear.
  std::int32_t* node7 = storage.data() + 2 * (7 * t.nodes_per_line + 10 + 1);
  node7[0] = node7[1] = ray_table::invalid_node;
  pts[7].x = subpixel::from_q8(9 * 256 + 100);
  pts[8].x = subpixel::from_q8(8 * 256 + 100);
  REQUIRE(map_profile_ray_um(t, pts, 64, out, 64, n, st) == status::ok);
  CHECK(st.lines == 64);
  CHECK(st.no_point == 1);
  CHECK(st.gap_filled == 1);
  CHECK(st.outside_image == 2);
  CHECK(st.map_failed == 1);
  CHECK(st.mapped == 59);
  CHECK(n == 59);
  CHECK(st.lines == st.mapped + st.no_point + st.gap_filled + st.map_failed + st.outside_image);
  CHECK(t.evaluate(7, 10 * 256, x, z) == status::not_found);
  CHECK(t.evaluate(7, 10 * 256 + 1, x, z) == status::not_found);
  CHECK(t.evaluate(7, 11 * 256, x, z) == status::ok);
  // Line 7 at 8 + 100/256 px: linear between rows 8 and 9 (row 10, its cubic's fourth node, is
  // invalid): within a few um of the exact point (the cubic's error there is the linear one).
  std::int32_t lx = 0, lz = 0;
  REQUIRE(t.evaluate(7, 8 * 256 + 100, lx, lz) == status::ok);
  const result<Eigen::Vector3d> e = map_to_world(cal, 7.0, 8.0 + 100.0 / 256.0);
  REQUIRE(e);
  CHECK(std::fabs(e->x() * 1000.0 - lx) < 3.0);
  CHECK(std::fabs(e->z() * 1000.0 - lz) < 3.0);
  // The Y range: that of the exact points of the lines mapped (within the bound of Y's rounding).
  CHECK(t.y_known);
  double y_lo = 1e300, y_hi = -1e300;
  for (int i = 0; i < 64; ++i) {
    if (i >= 3 && i <= 7) continue;  // not mapped
    const result<Eigen::Vector3d> p = map_to_world(cal, i, pts[i].x.px());
    REQUIRE(p);
    y_lo = std::fmin(y_lo, p->y() * 1000.0);
    y_hi = std::fmax(y_hi, p->y() * 1000.0);
  }
  CHECK(std::fabs(static_cast<double>(st.y_min_um) - y_lo) < 1.0);
  CHECK(std::fabs(static_cast<double>(st.y_max_um) - y_hi) < 1.0);
  CHECK(st.y_spread_um() == st.y_max_um - st.y_min_um);
  CHECK(st.y_spread_um() > 0);
  // Without the Y range: the same points and counts, no range.
  profile_point_um out2[64];
  std::size_t n2 = 0;
  ray_mapping_stats st2;
  REQUIRE(map_profile_ray_um(t, pts, 64, out2, 64, n2, st2, false) == status::ok);
  REQUIRE(n2 == n);
  bool same = true;
  for (std::size_t i = 0; i < n; ++i) same = same && out2[i].x_um == out[i].x_um && out2[i].z_um == out[i].z_um;
  CHECK(same);
  CHECK(st2.mapped == st.mapped);
  CHECK(st2.map_failed == st.map_failed);
  CHECK(st2.outside_image == st.outside_image);
  CHECK(st2.y_min_um == 0);
  CHECK(st2.y_max_um == 0);
  CHECK(st2.y_spread_um() == 0);
}

}  // namespace ridgeline_test_ray_table
