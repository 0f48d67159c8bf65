#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/measure/otsu.hpp"

namespace ridgeline_test_otsu {

using namespace ridgeline;

struct map_store {
  std::vector<std::int32_t> cells;
  depth_map map;
  map_store(std::int32_t w, std::int32_t h) : cells(static_cast<std::size_t>(w) * h, 0) {
    map = depth_map::create(cells.data(), w, h, w, 100, 100).value();
  }
};

TEST_CASE("otsu 1D: a bimodal histogram splits between the modes") {
  // Two Gaussian-shaped modes at bins 20 (sigma 4, 3000 counts) and 70 (sigma 6, 1000 counts).
  std::uint32_t bins[100] = {};
  for (int b = 0; b < 100; ++b) {
    bins[b] = static_cast<std::uint32_t>(std::lround(3000.0 / (4.0 * 2.5066) * std::exp(-0.5 * (b - 20) * (b - 20) / 16.0) +
                                                     1000.0 / (6.0 * 2.5066) * std::exp(-0.5 * (b - 70) * (b - 70) / 36.0)));
  }
  const result<otsu_result> r = otsu_threshold_1d(bins, 100);
  REQUIRE(r.has_value());
  CHECK(r->threshold_bin > 32);  // beyond 3 sigma of the lower mode
  CHECK(r->threshold_bin < 52);  // and of the upper
  CHECK(r->separability > 0.9);
  MESSAGE("bimodal histogram (modes 20, 70): Otsu threshold bin " << r->threshold_bin << ", separability "
                                                                  << r->separability);
}

TEST_CASE("otsu 1D: two spikes give the middle of the gap and separability 1") {
  std::uint32_t bins[40] = {};
  bins[10] = 500;
  bins[30] = 200;
  const result<otsu_result> r = otsu_threshold_1d(bins, 40);
  REQUIRE(r.has_value());
  CHECK(r->threshold_bin == 19);  // splits 10..29 all give the same variance; middle = 19
  CHECK(r->separability == doctest::Approx(1.0));
  CHECK(otsu_bin_to_threshold_um(-1000, 50, r->threshold_bin) == -1000 + 20 * 50 - 1);
}

TEST_CASE("otsu 1D: failures") {
  std::uint32_t bins[8] = {0, 0, 5, 0, 0, 0, 0, 0};
  CHECK(otsu_threshold_1d(bins, 8).error() == status::not_found);
  CHECK(otsu_threshold_1d(bins, 1).error() == status::invalid_argument);
  CHECK(otsu_threshold_1d(nullptr, 8).error() == status::invalid_argument);
}

TEST_CASE("otsu 1D: height threshold of a map, clamped heights counted") {
  map_store s(40, 30);
  for (std::int32_t j = 0; j < 30; ++j)
    for (std::int32_t i = 0; i < 40; ++i) s.map.ref(i, j) = ((i * 7 + j * 13) % 11) - 5;  // ground +-5 um
  for (std::int32_t j = 10; j < 20; ++j)
    for (std::int32_t i = 10; i < 25; ++i) s.map.ref(i, j) = 300 + ((i + j) % 5);
  s.map.ref(0, 0) = -900;  // below the histogram range
  s.map.ref(1, 0) = depth_invalid_um;
  std::uint32_t bins[64];
  const result<height_histogram_stats> h = fill_height_histogram(s.map, -100, 10, bins, 64);
  REQUIRE(h.has_value());
  CHECK(h->cells_counted == 40 * 30 - 1);
  CHECK(h->below_range == 1);
  CHECK(h->above_range == 0);
  const result<std::int32_t> t = otsu_height_threshold_um(s.map, -100, 10, bins, 64);
  REQUIRE(t.has_value());
  CHECK(*t >= 5);
  CHECK(*t < 300);
  MESSAGE("map with ground +-5 um and a 300 um block: 1D Otsu threshold " << *t << " um");
}

TEST_CASE("otsu 3D: quantiser thresholds are consistent") {
  const otsu3d_quantiser q{-37, 1001, 16};
  for (std::int32_t lvl = 0; lvl < 16; ++lvl)
    for (std::int64_t z = -37; z < -37 + 1001; ++z) CHECK((q.level(z) > lvl) == (z > q.level_top_um(lvl)));
}

TEST_CASE("otsu 3D: objects are kept and isolated spikes are not (the median's job)") {
  map_store s(60, 40);
  for (std::int32_t j = 0; j < 40; ++j)
    for (std::int32_t i = 0; i < 60; ++i) s.map.ref(i, j) = ((i * 5 + j * 3) % 9) - 4;
  for (std::int32_t j = 8; j < 30; ++j)
    for (std::int32_t i = 30; i < 50; ++i) s.map.ref(i, j) = 400 + ((i * 3 + j) % 7);
  // Isolated spikes (outliers) on the ground, higher than the object.
  const std::int32_t spikes[][2] = {{5, 5}, {12, 30}, {20, 17}, {8, 35}, {55, 36}, {25, 3}};
  for (const auto& p : spikes) s.map.ref(p[0], p[1]) = 600;
  auto ws = std::make_unique<otsu3d_workspace<16>>();
  const result<otsu3d_result> r = otsu3d_threshold(s.map, *ws);
  REQUIRE(r.has_value());
  CHECK(r->cells == 60 * 40);
  CHECK(r->height_threshold_um >= 4);
  CHECK(r->height_threshold_um < 400);
  CHECK(r->cells_object + r->cells_background <= r->cells);
  otsu3d_classifier c(s.map, *r, 1);
  std::int32_t object_fg = 0, spike_fg = 0, ground_fg = 0;
  for (std::int32_t j = 0; j < 40; ++j) {
    c.begin_row(j);
    for (std::int32_t i = 0; i < 60; ++i) {
      const bool fg = c(i);
      const bool in_object = i >= 30 && i < 50 && j >= 8 && j < 30;
      bool is_spike = false;
      for (const auto& p : spikes) is_spike = is_spike || (p[0] == i && p[1] == j);
      if (in_object) object_fg += fg ? 1 : 0;
      else if (is_spike) spike_fg += fg ? 1 : 0;
      else ground_fg += fg ? 1 : 0;
    }
  }
  // Every object cell has f, mean and median above the thresholds except at its rim, where the
  // mean of a 3 x 3 window falls: at least the interior (18 x 20) is kept.
  CHECK(object_fg >= 18 * 20);
  CHECK(spike_fg == 0);
  CHECK(ground_fg == 0);
  MESSAGE("3D Otsu (16^3): levels (" << r->s_level << ", " << r->t_level << ", " << r->q_level
                                    << "), height threshold " << r->height_threshold_um << " um, object cells kept "
                                    << object_fg << " of 440, spikes kept " << spike_fg);
}

TEST_CASE("otsu 3D: failures") {
  map_store s(4, 4);
  auto ws = std::make_unique<otsu3d_workspace<8>>();
  otsu3d_config c;
  c.radius_cells = 3;
  CHECK(otsu3d_threshold(s.map, *ws, c).error() == status::invalid_argument);
  CHECK(otsu3d_threshold(s.map, *ws).error() == status::not_found);  // one level only
  s.map.fill(depth_invalid_um);
  CHECK(otsu3d_threshold(s.map, *ws).error() == status::not_found);
}

}  // namespace ridgeline_test_otsu
