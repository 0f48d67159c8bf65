#include <doctest/doctest.h>

#include <cstdint>
#include <map>
#include <random>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"

namespace ridgeline_test_depth_map {

using namespace ridgeline;

struct map_store {
  std::vector<std::int32_t> cells;
  depth_map map;
  map_store(std::int32_t w, std::int32_t h, std::int32_t dx, std::int32_t dy, std::int32_t x0 = 0, std::int32_t y0 = 0)
      : cells(static_cast<std::size_t>(w) * h, 0) {
    map = depth_map::create(cells.data(), w, h, w, dx, dy, x0, y0).value();
  }
};

// A flat profile: points every `step` um from x_first to x_last, all at height z.
std::vector<profile_point_um> flat(std::int32_t x_first, std::int32_t x_last, std::int32_t step, std::int32_t z) {
  std::vector<profile_point_um> p;
  for (std::int32_t x = x_first; x <= x_last; x += step) p.push_back(profile_point_um{x, z});
  return p;
}

void check_balance(const depth_build_stats& s) {
  CHECK(s.profiles_received == s.profiles_accepted + s.profiles_backward + s.profiles_outside_y);
  CHECK(s.points_received == s.points_in_dropped_profiles + s.points_binned + s.points_invalid +
                                 s.points_out_of_range_z + s.points_out_of_order + s.points_outside_x);
}

TEST_CASE("depth map: checked construction") {
  std::int32_t buf[12];
  CHECK(depth_map::create(buf, 4, 3, 4, 100, 100).has_value());
  CHECK(depth_map::create(buf, 4, 3, 3, 100, 100).error() == status::invalid_argument);  // stride < width
  CHECK(depth_map::create(buf, 4, 3, 4, 0, 100).error() == status::invalid_argument);
  CHECK(depth_map::create(nullptr, 4, 3, 4, 100, 100).error() == status::invalid_argument);
  CHECK(depth_map::create(buf, 40000, 1, 40000, 100, 100).error() == status::invalid_argument);
  const depth_map m = depth_map::create(buf, 4, 3, 4, 50, 100, -100, 1000).value();
  CHECK(m.cell_x_um(3) == 50);
  CHECK(m.cell_y_um(2) == 1200);
  CHECK(m.cell_area_um2() == 5000);
  m.fill(depth_invalid_um);
  CHECK(m.valid_count() == 0);
  m.ref(1, 2) = 7;
  CHECK(m.valid_count() == 1);
  CHECK(m.at(1, 2) == 7);
}

TEST_CASE("depth builder: begin validates and calls out of order are refused") {
  map_store s(8, 4, 100, 100);
  depth_map_builder<8> b;
  const profile_point_um p[1] = {{0, 5}};
  CHECK(b.push_profile_um(0, p, 1).error() == status::out_of_order);
  depth_builder_config c;
  c.max_gap_um = -1;
  CHECK(b.begin(s.map, c) == status::invalid_argument);
  c = depth_builder_config{};
  c.encoder_um_per_count_q16 = 0;
  CHECK(b.begin(s.map, c) == status::invalid_argument);
  map_store wide(9, 4, 100, 100);
  CHECK(b.begin(wide.map, depth_builder_config{}) == status::too_large);
  REQUIRE(b.begin(s.map, depth_builder_config{}) == status::ok);
  CHECK(s.map.valid_count() == 0);  // cleared to invalid
  CHECK(b.push_profile_um(0, nullptr, 3).error() == status::invalid_argument);
  CHECK(b.finish() == status::ok);
  CHECK(b.finish() == status::out_of_order);
}

TEST_CASE("depth builder: one floor division gives div_round, floor_div and the ceiling") {
  // The builder bins and interpolates with one division per point (detail::floor_divmod);
  // against the definitions, on values around every multiple and half of b, both signs.
  std::uint64_t x = 0x2545F4914F6CDD1Dull;
  auto next = [&x]() {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    return x;
  };
  std::size_t checked = 0;
  for (int i = 0; i < 8000; ++i) {
    const std::int64_t b = i < 100 ? 1 + i : 1 + static_cast<std::int64_t>(next() % (i % 2 ? 1000 : 2000000000));
    const std::int64_t m = static_cast<std::int64_t>(next() % 4000001) - 2000000;
    const std::int64_t base = i % 3 == 0 ? static_cast<std::int64_t>(next() % 8000000001ull) - 4000000000 : m * b;
    for (std::int64_t a : {base, base + b / 2, base - b / 2, base + b / 2 + 1, base - b / 2 - 1, base + (b + 1) / 2,
                           base - (b + 1) / 2, base + 1, base - 1}) {
      const detail::floor_quotient f = detail::floor_divmod(a, b);
      CHECK(f.q == detail::floor_div(a, b));
      CHECK(f.rounded(a < 0, b) == detail::div_round(a, b));
      CHECK(f.ceil() == -detail::floor_div(-a, b));
      CHECK(f.r >= 0);
      CHECK(f.r < b);
      ++checked;
    }
  }
  CHECK(checked == 72000);
}

TEST_CASE("depth builder: sparse points are interpolated exactly on a linear profile") {
  // z = 1000 + 3 x / 10 (um); points every 300 um, cells every 100 um, max gap 300.
  map_store s(31, 1, 100, 100);
  depth_map_builder<64> b;
  depth_builder_config c;
  c.max_gap_um = 300;
  REQUIRE(b.begin(s.map, c) == status::ok);
  std::vector<profile_point_um> p;
  for (std::int32_t x = 0; x <= 3000; x += 300) p.push_back({x, 1000 + 3 * x / 10});
  REQUIRE(b.push_profile_um(0, p.data(), p.size()).value() == profile_fate::accepted);
  REQUIRE(b.finish() == status::ok);
  for (std::int32_t i = 0; i <= 30; ++i) CHECK(s.map.at(i, 0) == 1000 + 3 * (100 * i) / 10);
  CHECK(b.stats().points_binned == 11);
  CHECK(b.stats().cells_interpolated_x == 20);
  check_balance(b.stats());
}

TEST_CASE("depth builder: dense points are binned (averaged) into their nearest cell") {
  // Points every 25 um, cell pitch 100: each point goes to cell round(x / 100) (halves away
  // from zero), and a cell holds the mean of its points.
  map_store s(10, 1, 100, 100);
  depth_map_builder<16> b;
  REQUIRE(b.begin(s.map, depth_builder_config{}) == status::ok);
  std::vector<profile_point_um> p;
  for (std::int32_t x = 0; x <= 1000; x += 25) p.push_back({x, 2 * x});
  REQUIRE(b.push_profile_um(0, p.data(), p.size()).has_value());
  REQUIRE(b.finish() == status::ok);
  // Cell 3 (centre 300): x = 250 (2.5 -> 3), 275, 300, 325 -> mean 287.5 * 2 = 575.
  CHECK(s.map.at(3, 0) == 575);
  // Cell 0: x = 0, 25 (0.25 -> 0); 50 rounds to 1 -> mean z = 25.
  CHECK(s.map.at(0, 0) == 25);
  CHECK(b.stats().cells_interpolated_x == 0);
  // 950 (9.5 -> 10), 975 and 1000 round to cell 10: outside the 10-cell map, counted.
  CHECK(b.stats().points_outside_x == 3);
  check_balance(b.stats());
}

TEST_CASE("depth builder: X gaps are filled up to max_gap_um and not beyond") {
  for (const std::int32_t gap_um : {500, 600}) {
    map_store s(30, 1, 100, 100);
    depth_map_builder<32> b;
    depth_builder_config c;
    c.max_gap_um = 500;
    REQUIRE(b.begin(s.map, c) == status::ok);
    // Points every 100 um to 1000, then the next at 1000 + gap_um and on to 2900.
    std::vector<profile_point_um> p = flat(0, 1000, 100, 40);
    const std::vector<profile_point_um> tail = flat(1000 + gap_um, 2900, 100, 40);
    p.insert(p.end(), tail.begin(), tail.end());
    REQUIRE(b.push_profile_um(0, p.data(), p.size()).has_value());
    REQUIRE(b.finish() == status::ok);
    const std::int32_t hole_cells = gap_um / 100 - 1;
    for (std::int32_t i = 11; i < 11 + hole_cells; ++i) {
      if (gap_um <= c.max_gap_um) {
        CHECK(s.map.at(i, 0) == 40);
      } else {
        CHECK(s.map.at(i, 0) == depth_invalid_um);
      }
    }
    CHECK(b.stats().cells_interpolated_x == (gap_um <= c.max_gap_um ? static_cast<std::uint64_t>(hole_cells) : 0u));
    CHECK(s.map.valid_count() == 30 - (gap_um <= c.max_gap_um ? 0 : hole_cells));
  }
}

TEST_CASE("depth builder: Y gaps are filled up to max_gap_rows and not beyond") {
  map_store s(4, 12, 100, 100);
  depth_map_builder<4> b;
  depth_builder_config c;
  c.max_gap_rows = 2;
  c.trigger_pitch_um_q16 = 100 * 65536;  // one trigger = one row
  REQUIRE(b.begin(s.map, c) == status::ok);
  // Triggers 0, 1, 2, then 5 (2 rows skipped: filled), then 9 (3 rows skipped: left empty).
  const std::int64_t triggers[] = {0, 1, 2, 5, 9};
  for (const std::int64_t t : triggers) {
    const std::vector<profile_point_um> p = flat(0, 300, 100, static_cast<std::int32_t>(1000 + 300 * t));
    REQUIRE(b.push_profile_trigger(t, p.data(), p.size()).value() == profile_fate::accepted);
  }
  REQUIRE(b.finish() == status::ok);
  // Rows 3, 4 between z(2) = 1600 and z(5) = 2500: 1900, 2200 (linear).
  CHECK(s.map.at(0, 3) == 1900);
  CHECK(s.map.at(3, 4) == 2200);
  for (std::int32_t j = 6; j <= 8; ++j) CHECK(s.map.at(1, j) == depth_invalid_um);
  CHECK(s.map.at(2, 9) == 1000 + 300 * 9);
  CHECK(b.stats().rows_filled_y == 2);
  CHECK(b.stats().cells_filled_y == 8);
  CHECK(b.stats().rows_left_empty == 3);
  // A hole in X is not invented by Y filling: only cells valid at both ends are filled.
  check_balance(b.stats());
}

TEST_CASE("depth builder: a profile without points (a dropped frame) leaves a gap that Y filling bridges") {
  // Rows 0..4; profiles at rows 0, 1 (no points), 2, 3 (every point invalid), 4. Heights 100 at
  // row 0, 300 at row 2, 700 at row 4: rows 1 and 3 are filled halfway, as a skipped row would.
  map_store s(3, 5, 100, 100);
  depth_map_builder<3> b;
  depth_builder_config c;
  c.max_gap_rows = 1;
  REQUIRE(b.begin(s.map, c) == status::ok);
  s.map.fill(depth_invalid_um);
  const std::vector<profile_point_um> r0 = flat(0, 200, 100, 100), r2 = flat(0, 200, 100, 300), r4 = flat(0, 200, 100, 700);
  const std::vector<profile_point_um> bad = flat(0, 200, 100, depth_invalid_um);
  REQUIRE(b.push_profile_trigger(0, r0.data(), r0.size()).value() == profile_fate::accepted);
  REQUIRE(b.push_profile_trigger(1, nullptr, 0).value() == profile_fate::accepted);
  REQUIRE(b.push_profile_trigger(2, r2.data(), r2.size()).value() == profile_fate::accepted);
  REQUIRE(b.push_profile_trigger(3, bad.data(), bad.size()).value() == profile_fate::accepted);
  REQUIRE(b.push_profile_trigger(4, r4.data(), r4.size()).value() == profile_fate::accepted);
  REQUIRE(b.finish() == status::ok);
  for (std::int32_t i = 0; i < 3; ++i) {
    CHECK(s.map.at(i, 0) == 100);
    CHECK(s.map.at(i, 1) == 200);
    CHECK(s.map.at(i, 2) == 300);
    CHECK(s.map.at(i, 3) == 500);
    CHECK(s.map.at(i, 4) == 700);
  }
  CHECK(b.stats().rows_written == 3);
  CHECK(b.stats().rows_without_data == 2);
  CHECK(b.stats().rows_filled_y == 2);
  CHECK(b.stats().points_invalid == 3);
  check_balance(b.stats());
}

TEST_CASE("depth builder: jitter quantises to the nearest row and averages profiles there") {
  map_store s(3, 5, 100, 100);
  depth_map_builder<3> b;
  depth_builder_config c;
  c.encoder_um_per_count_q16 = 32768;  // 0.5 um per count
  REQUIRE(b.begin(s.map, c) == status::ok);
  // Counts 0, 60, 130 -> 0, 30, 65 um -> rows 0, 0, 1; then 190, 420 -> 95, 210 um -> rows 1, 2.
  const std::int64_t counts[] = {0, 60, 130, 190, 420};
  const std::int32_t z[] = {100, 201, 500, 700, 900};
  for (int k = 0; k < 5; ++k) {
    const std::vector<profile_point_um> p = flat(0, 200, 100, z[k]);
    REQUIRE(b.push_profile_encoder(counts[k], p.data(), p.size()).value() == profile_fate::accepted);
  }
  REQUIRE(b.finish() == status::ok);
  CHECK(s.map.at(0, 0) == 151);  // (100 + 201) / 2 = 150.5, rounded half away from zero
  CHECK(s.map.at(1, 1) == 600);
  CHECK(s.map.at(2, 2) == 900);
  CHECK(b.stats().profiles_averaged == 2);
  CHECK(b.stats().rows_written == 3);
  check_balance(b.stats());
}

// Positions (um) of a forward move, a reversal and a return: 0 100 200 | 150 100 | 150 200 300.
// Profile k has height 1000 (k + 1) everywhere.
struct motion_case {
  map_store s{2, 4, 100, 100};
  depth_map_builder<2> b;
  std::vector<profile_fate> fates;
  explicit motion_case(scan_direction_mode mode) {
    depth_builder_config c;
    c.direction = mode;
    c.max_gap_rows = 0;
    REQUIRE(b.begin(s.map, c) == status::ok);
    const std::int64_t y[] = {0, 100, 200, 140, 90, 140, 210, 300};
    for (int k = 0; k < 8; ++k) {
      const std::vector<profile_point_um> p = flat(0, 100, 100, 1000 * (k + 1));
      fates.push_back(b.push_profile_um(y[k], p.data(), p.size()).value());
    }
    REQUIRE(b.finish() == status::ok);
    check_balance(b.stats());
  }
};

TEST_CASE("depth builder: profiles touching parts of a wide map: each cell gets exactly its own profiles") {
  // The builder works on the cells a profile touches only; here profiles cover disjoint and
  // overlapping parts of a 1000-cell map, in one row and across rows, and every cell is checked
  // against its mean computed here.
  map_store m(1000, 3, 10, 100);
  depth_map_builder<1000> b;
  depth_builder_config cfg;
  cfg.max_gap_um = 10;
  cfg.max_gap_rows = 0;
  REQUIRE(b.begin(m.map, cfg) == status::ok);
  const std::vector<profile_point_um> right = flat(9000, 9500, 10, 300);  // cells 900..950
  const std::vector<profile_point_um> left = flat(100, 300, 10, 100);     // cells 10..30
  const std::vector<profile_point_um> mid = flat(200, 600, 10, 200);      // cells 20..60
  REQUIRE(b.push_profile_um(0, right.data(), right.size()));
  REQUIRE(b.push_profile_um(10, left.data(), left.size()));   // same row 0
  REQUIRE(b.push_profile_um(20, mid.data(), mid.size()));     // same row 0: averaged with left on 20..30
  REQUIRE(b.push_profile_um(100, left.data(), left.size()));  // row 1: left alone
  REQUIRE(b.push_profile_um(200, right.data(), 1));           // row 2: one point, cell 900
  REQUIRE(b.finish() == status::ok);
  for (std::int32_t i = 0; i < 1000; ++i) {
    std::int32_t e0 = depth_invalid_um, e1 = depth_invalid_um, e2 = depth_invalid_um;
    if (i >= 900 && i <= 950) e0 = 300;
    if (i >= 10 && i < 20) e0 = 100;
    if (i >= 20 && i <= 30) e0 = 150;
    if (i > 30 && i <= 60) e0 = 200;
    if (i >= 10 && i <= 30) e1 = 100;
    if (i == 900) e2 = 300;
    CHECK(m.map.at(i, 0) == e0);
    CHECK(m.map.at(i, 1) == e1);
    CHECK(m.map.at(i, 2) == e2);
  }
  check_balance(b.stats());
}

TEST_CASE("depth builder: track_backward writes re-scanned ground once") {
  motion_case m(scan_direction_mode::track_backward);
  // 140, 90, 140 and 210? 210 > 200 is accepted; only 140, 90, 140 are behind the maximum 200.
  const profile_fate a = profile_fate::accepted, d = profile_fate::dropped_backward;
  CHECK(m.fates == std::vector<profile_fate>{a, a, a, d, d, d, a, a});
  CHECK(m.b.stats().profiles_backward == 3);
  CHECK(m.s.map.at(0, 0) == 1000);
  CHECK(m.s.map.at(0, 1) == 2000);
  CHECK(m.s.map.at(0, 2) == 5000);  // profiles 2 (200) and 6 (210) averaged: (3000 + 7000) / 2
  CHECK(m.s.map.at(1, 3) == 8000);
  CHECK(m.b.stats().rows_rewritten == 0);
}

TEST_CASE("depth builder: ignore_backward drops the backward move, then rewrites") {
  motion_case m(scan_direction_mode::ignore_backward);
  // 140 < 200 and 90 < 140 are backward; 140 >= 90 is forward again and accepted.
  const profile_fate a = profile_fate::accepted, d = profile_fate::dropped_backward;
  CHECK(m.fates == std::vector<profile_fate>{a, a, a, d, d, a, a, a});
  CHECK(m.b.stats().profiles_backward == 2);
  CHECK(m.s.map.at(0, 1) == 6000);  // 140 -> row 1, the later pass wins over profile 1
  CHECK(m.s.map.at(0, 2) == 7000);  // 210 -> row 2, later pass wins over profile 2
  CHECK(m.s.map.at(0, 3) == 8000);
  CHECK(m.b.stats().rows_rewritten == 2);
}

TEST_CASE("depth builder: bidirectional writes every profile at its position") {
  motion_case m(scan_direction_mode::bidirectional);
  for (const profile_fate f : m.fates) CHECK(f == profile_fate::accepted);
  CHECK(m.b.stats().profiles_backward == 0);
  // Rows visited: 0, 1, 2, 1 (140), 1 (90: same visit, averaged with 140), 1 (140), 2, 3.
  CHECK(m.s.map.at(0, 1) == (4000 + 5000 + 6000) / 3);
  CHECK(m.s.map.at(0, 2) == 7000);
  CHECK(m.b.stats().profiles_averaged == 2);
  CHECK(m.b.stats().rows_rewritten == 2);
}

TEST_CASE("depth builder: every dropped point and profile is counted") {
  map_store s(10, 3, 100, 100, 0, 1000);
  depth_map_builder<10> b;
  depth_builder_config c;
  c.z_min_um = -500;
  c.z_max_um = 5000;
  c.direction = scan_direction_mode::bidirectional;  // so that position 500 is judged by the map
  REQUIRE(b.begin(s.map, c) == status::ok);
  const profile_point_um p[] = {
      {-300, 10},               // nearest cell -3: outside X
      {0, 10},
      {100, depth_invalid_um},  // missing
      {200, 9000},              // above z_max
      {300, -600},              // below z_min
      {250, 10},                // kept (250 >= 0, the previous kept X)
      {150, 10},                // below 250: out of order
      {400, 10},
  };
  REQUIRE(b.push_profile_um(1000, p, 8).value() == profile_fate::accepted);
  REQUIRE(b.push_profile_um(500, p, 8).value() == profile_fate::dropped_outside_map);  // row -5
  REQUIRE(b.push_profile_um(5000, p, 8).value() == profile_fate::dropped_outside_map);  // row 40
  REQUIRE(b.finish() == status::ok);
  const depth_build_stats& st = b.stats();
  CHECK(st.profiles_received == 3);
  CHECK(st.profiles_outside_y == 2);
  CHECK(st.points_outside_x == 1);
  CHECK(st.points_invalid == 1);
  CHECK(st.points_out_of_range_z == 2);
  CHECK(st.points_out_of_order == 1);
  CHECK(st.points_binned == 3);
  CHECK(st.points_in_dropped_profiles == 16);
  check_balance(st);
  // The missing and rejected points leave a gap 0 .. 250 wider than max_gap_um (200): not filled.
  CHECK(s.map.at(0, 0) == 10);
  CHECK(s.map.at(1, 0) == depth_invalid_um);
  CHECK(s.map.at(3, 0) == 10);  // 250 rounds to cell 3 (2.5 -> 3); 250 .. 400 is interpolated
  CHECK(s.map.at(4, 0) == 10);
}

// The builder's rule written out plainly (the file comment of depth_map_builder): a profile's
// usable points (Z valid and in range, X not below the previous kept point's), each averaged
// into its nearest cell; the cells strictly between two consecutive kept points at most
// max_gap_um apart that no point fell into take the straight line between them; the profiles
// of one row visit are averaged cell by cell. Two passes over maps, no shortcut.
struct reference_row {
  std::map<std::int64_t, std::int64_t> sum;
  std::map<std::int64_t, std::int64_t> count;
  std::uint64_t binned = 0, interpolated = 0, invalid = 0, out_of_range = 0, out_of_order = 0, outside = 0;
  static std::int64_t round_div(std::int64_t a, std::int64_t b) { return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b); }
  static std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
  void add(const std::vector<profile_point_um>& pts, const depth_map& m, const depth_builder_config& c) {
    std::vector<profile_point_um> kept;
    for (const profile_point_um& p : pts) {
      if (p.z_um == depth_invalid_um) { ++invalid; continue; }
      if (p.z_um < c.z_min_um || p.z_um > c.z_max_um) { ++out_of_range; continue; }
      if (!kept.empty() && p.x_um < kept.back().x_um) { ++out_of_order; continue; }
      kept.push_back(p);
    }
    std::map<std::int64_t, std::int64_t> bsum, bcount, value;
    for (const profile_point_um& p : kept) {
      const std::int64_t cell = round_div(std::int64_t{p.x_um} - m.x0_um(), m.dx_um());
      if (cell < 0 || cell >= m.width_cells()) { ++outside; continue; }
      bsum[cell] += p.z_um;
      ++bcount[cell];
      ++binned;
    }
    for (const auto& kv : bsum) value[kv.first] = round_div(kv.second, bcount[kv.first]);
    for (std::size_t k = 1; k < kept.size(); ++k) {
      const profile_point_um a = kept[k - 1], b = kept[k];
      const std::int64_t step = std::int64_t{b.x_um} - a.x_um;
      if (step <= 0 || step > c.max_gap_um) continue;
      for (std::int64_t i = floor_div(std::int64_t{a.x_um} - m.x0_um(), m.dx_um()); i * m.dx_um() + m.x0_um() < b.x_um; ++i) {
        const std::int64_t xc = m.x0_um() + i * m.dx_um();
        if (xc <= a.x_um || i < 0 || i >= m.width_cells() || bcount.count(i) != 0 || value.count(i) != 0) continue;
        value[i] = a.z_um + round_div((std::int64_t{b.z_um} - a.z_um) * (xc - a.x_um), step);
        ++interpolated;
      }
    }
    for (const auto& kv : value) {
      sum[kv.first] += kv.second;
      ++count[kv.first];
    }
  }
  std::int32_t cell(std::int64_t i) const {
    const auto it = count.find(i);
    return it == count.end() ? depth_invalid_um : static_cast<std::int32_t>(round_div(sum.at(i), it->second));
  }
};

TEST_CASE("depth builder: random profiles give the plainly written rule's cells and counts") {
  // Profiles of random density (points 0.2 to 3 cells apart, so cells with several points and
  // gaps of several cells), noise in X that puts points out of order, invalid and out-of-range
  // points, profiles running past both map edges, one to three profiles per row, random cell
  // pitch, origin and gap limit.
  std::mt19937 rng(20261224u);
  for (int trial = 0; trial < 60; ++trial) {
    const std::int32_t dx = std::uniform_int_distribution<std::int32_t>(7, 400)(rng);
    const std::int32_t w = std::uniform_int_distribution<std::int32_t>(20, 700)(rng);
    const std::int32_t x0 = std::uniform_int_distribution<std::int32_t>(-50000, 50000)(rng);
    const std::int32_t rows = 6;
    map_store s(w, rows, dx, 100, x0, 0);
    depth_builder_config c;
    c.max_gap_um = std::uniform_int_distribution<std::int32_t>(0, 6 * dx)(rng);
    c.max_gap_rows = 0;
    c.z_min_um = -400000;
    c.z_max_um = 400000;
    c.direction = scan_direction_mode::bidirectional;
    depth_map_builder<700> b;
    REQUIRE(b.begin(s.map, c) == status::ok);
    std::vector<reference_row> ref(rows);
    for (std::int32_t r = 0; r < rows; ++r) {
      const int visits = std::uniform_int_distribution<int>(1, 3)(rng);
      for (int v = 0; v < visits; ++v) {
        const double spacing = std::uniform_real_distribution<double>(0.2, 3.0)(rng) * dx;
        const std::int32_t first = x0 - std::uniform_int_distribution<std::int32_t>(-w * dx / 2, 3 * dx)(rng);
        const std::int32_t z0 = std::uniform_int_distribution<std::int32_t>(-300000, 300000)(rng);
        std::vector<profile_point_um> p;
        double x = first;
        while (x < static_cast<double>(x0) + (w + 3.0) * dx && p.size() < 2000) {
          const std::int32_t jitter = std::uniform_int_distribution<std::int32_t>(-dx / 3, dx / 3)(rng);
          std::int32_t z = z0 + std::uniform_int_distribution<std::int32_t>(-90000, 90000)(rng);
          const int kind = std::uniform_int_distribution<int>(0, 39)(rng);
          if (kind == 0) z = depth_invalid_um;
          if (kind == 1) z = 500000;
          p.push_back({static_cast<std::int32_t>(x) + (kind == 2 ? jitter : 0), z});
          x += spacing;
        }
        REQUIRE(b.push_profile_um(r * 100 + v * 10, p.data(), p.size()).value() == profile_fate::accepted);
        ref[static_cast<std::size_t>(r)].add(p, s.map, c);
      }
    }
    REQUIRE(b.finish() == status::ok);
    std::uint64_t binned = 0, interpolated = 0, invalid = 0, out_of_range = 0, out_of_order = 0, outside = 0;
    int wrong = 0;
    for (std::int32_t r = 0; r < rows; ++r) {
      const reference_row& e = ref[static_cast<std::size_t>(r)];
      for (std::int32_t i = 0; i < w; ++i) wrong += s.map.at(i, r) == e.cell(i) ? 0 : 1;
      binned += e.binned, interpolated += e.interpolated, invalid += e.invalid;
      out_of_range += e.out_of_range, out_of_order += e.out_of_order, outside += e.outside;
    }
    CAPTURE(trial);
    CHECK(wrong == 0);
    const depth_build_stats& st = b.stats();
    CHECK(st.points_binned == binned);
    CHECK(st.cells_interpolated_x == interpolated);
    CHECK(st.points_invalid == invalid);
    CHECK(st.points_out_of_range_z == out_of_range);
    CHECK(st.points_out_of_order == out_of_order);
    CHECK(st.points_outside_x == outside);
    CHECK(st.rows_written == static_cast<std::uint32_t>(rows));
    check_balance(st);
  }
}

}  // namespace ridgeline_test_depth_map
