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

}  // namespace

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
