#include <doctest/doctest.h>

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/measure/otsu.hpp"
#include "ridgeline/measure/segment.hpp"

namespace ridgeline_test_segment {

using namespace ridgeline;

struct map_store {
  std::vector<std::int32_t> cells;
  depth_map map;
  // '#' = 500 um, digits d = d * 100 um, '.' = 0, ' ' = invalid.
  explicit map_store(const std::vector<std::string>& art)
      : cells(art.size() * art[0].size(), 0) {
    const std::int32_t w = static_cast<std::int32_t>(art[0].size());
    const std::int32_t h = static_cast<std::int32_t>(art.size());
    map = depth_map::create(cells.data(), w, h, w, 100, 100).value();
    for (std::int32_t j = 0; j < h; ++j)
      for (std::int32_t i = 0; i < w; ++i) {
        const char c = art[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
        map.ref(i, j) = c == '#' ? 500 : (c >= '0' && c <= '9' ? (c - '0') * 100 : (c == ' ' ? depth_invalid_um : 0));
      }
  }
};

// Independent reference: flood fill with 4 or 8 neighbours; returns the label of every cell
// (-1 background) and the count.
std::pair<std::vector<int>, int> flood(const depth_map& m, std::int32_t thr, bool eight) {
  const int w = m.width_cells(), h = m.height_cells();
  std::vector<int> lab(static_cast<std::size_t>(w * h), -1);
  int n = 0;
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      if (lab[static_cast<std::size_t>(j * w + i)] >= 0 || !(m.at(i, j) != depth_invalid_um && m.at(i, j) > thr)) continue;
      std::vector<std::pair<int, int>> stack{{i, j}};
      lab[static_cast<std::size_t>(j * w + i)] = n;
      while (!stack.empty()) {
        const auto p = stack.back();
        stack.pop_back();
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if ((dx == 0 && dy == 0) || (!eight && dx != 0 && dy != 0)) continue;
            const int x = p.first + dx, y = p.second + dy;
            if (x < 0 || y < 0 || x >= w || y >= h) continue;
            if (lab[static_cast<std::size_t>(y * w + x)] >= 0 || !(m.at(x, y) != depth_invalid_um && m.at(x, y) > thr)) continue;
            lab[static_cast<std::size_t>(y * w + x)] = n;
            stack.push_back({x, y});
          }
      }
      ++n;
    }
  return {lab, n};
}

// The labeller's partition equals the flood fill's (same cells together, same number).
template <typename Seg>
void check_same_partition(const depth_map& m, const Seg& seg, std::int32_t thr) {
  const auto ref = flood(m, thr, true);
  const int w = m.width_cells();
  std::vector<int> mine(ref.first.size(), -1);
  for (std::size_t k = 0; k < seg.run_count(); ++k) {
    const pixel_run& r = seg.runs()[k];
    for (int x = r.x_first; x <= r.x_last; ++x) mine[static_cast<std::size_t>(r.row * w + x)] = r.blob;
  }
  std::set<std::pair<int, int>> pairs;
  for (std::size_t c = 0; c < mine.size(); ++c) {
    CHECK((mine[c] < 0) == (ref.first[c] < 0));
    if (mine[c] >= 0) pairs.insert({mine[c], ref.first[c]});
  }
  // A bijection between labels: as many pairs as labels on each side.
  CHECK(static_cast<int>(pairs.size()) == ref.second);
  CHECK(seg.stats().blobs == static_cast<std::size_t>(ref.second));
}

TEST_CASE("segment: known blobs, diagonal contacts merged by 8-connectivity") {
  const map_store s({
      "##....#.....",
      "##.....#....",
      "........#...",
      "...###......",
      "...#.#..##..",
      "...###..##..",
      "..........#.",
      "............",
  });
  depth_segmenter<64, 16> seg;
  REQUIRE(seg.segment(s.map, 100, segment_config{}) == status::ok);
  // 8-connected: the 2 x 2 square, the diagonal chain (3 cells), the ring (8 cells), and the
  // 2 x 2 square with its diagonal tail (5 cells). 4-connectivity would split the chain and the
  // tail: 7 blobs.
  CHECK(flood(s.map, 100, false).second == 7);
  REQUIRE(seg.region_count() == 4);
  CHECK(seg.region_moments(0).area_px == 4);
  CHECK(seg.region_moments(1).area_px == 3);
  CHECK(seg.region_moments(1).x_min == 6);
  CHECK(seg.region_moments(1).x_max == 8);
  CHECK(seg.region_moments(2).area_px == 8);
  CHECK(seg.region_moments(2).y_min == 3);
  CHECK(seg.region_moments(2).y_max == 5);
  CHECK(seg.region_moments(3).area_px == 5);
  CHECK(seg.region_moments(3).touches_border == false);
  CHECK(seg.region_moments(0).touches_border == true);
  CHECK(seg.region_max_height_um(0) == 500);
  check_same_partition(s.map, seg, 100);
}

TEST_CASE("segment: labels equal an independent flood fill on pseudo-random maps") {
  std::uint32_t state = 2463534242u;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::string> art(24, std::string(31, '.'));
    for (auto& row : art)
      for (auto& c : row) {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        const std::uint32_t v = state % 100;
        c = v < 38 ? '#' : (v < 41 ? ' ' : '.');
      }
    const map_store s(art);
    auto seg = std::make_unique<depth_segmenter<1024, 512>>();
    REQUIRE(seg->segment(s.map, 250, segment_config{}) == status::ok);
    check_same_partition(s.map, *seg, 250);
  }
}

TEST_CASE("segment: geometric filters by height, area and border") {
  const map_store s({
      "..........",
      "..22..55..",
      "..22..55..",
      "#.....55..",
      "#...9.....",
      "#.........",
  });
  depth_segmenter<32, 8> seg;
  segment_config c;
  c.min_height_um = 300;     // drops the 200 um blob
  c.min_area_mm2 = 0.025;    // 0.01 mm2 per cell: drops blobs under 3 cells (the lone 900 um cell)
  c.drop_border_regions = true;  // drops the blob in column 0
  REQUIRE(seg.segment(s.map, 100, c) == status::ok);
  CHECK(seg.stats().blobs == 4);
  CHECK(seg.stats().dropped_low == 1);
  CHECK(seg.stats().dropped_small == 1);
  CHECK(seg.stats().dropped_border == 1);
  REQUIRE(seg.region_count() == 1);
  CHECK(seg.region_moments(0).area_px == 6);
  CHECK(seg.region_max_height_um(0) == 500);
}

TEST_CASE("segment: full run and label tables are reported") {
  // A checkerboard: every foreground cell is its own run; diagonal contacts make it one blob.
  std::vector<std::string> art(8, std::string(8, '.'));
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i) art[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)] = (i + j) % 2 == 0 ? '#' : '.';
  const map_store board(art);
  depth_segmenter<31, 64> few_runs;
  CHECK(few_runs.segment(board.map, 100, segment_config{}) == status::buffer_full);
  CHECK(few_runs.overflow() == labelling_overflow::runs);
  CHECK(few_runs.region_count() == 0);
  depth_segmenter<32, 64> enough;
  REQUIRE(enough.segment(board.map, 100, segment_config{}) == status::ok);
  CHECK(enough.region_count() == 1);
  CHECK(enough.overflow() == labelling_overflow::none);

  // Isolated dots: one label each.
  std::vector<std::string> dots(6, std::string(12, '.'));
  for (int j = 0; j < 6; j += 2)
    for (int i = 0; i < 12; i += 2) dots[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)] = '#';
  const map_store d(dots);
  depth_segmenter<64, 17> few_labels;
  CHECK(few_labels.segment(d.map, 100, segment_config{}) == status::buffer_full);
  CHECK(few_labels.overflow() == labelling_overflow::labels);
  depth_segmenter<64, 18> exact;
  REQUIRE(exact.segment(d.map, 100, segment_config{}) == status::ok);
  CHECK(exact.region_count() == 18);
}

TEST_CASE("segment: invalid cells are background, and the 3D Otsu classifier plugs in") {
  const map_store s({
      "....5555....",
      "....5 55....",
      "....5555....",
      ".9..........",
      "............",
  });
  depth_segmenter<32, 8> seg;
  REQUIRE(seg.segment(s.map, 100, segment_config{}) == status::ok);
  CHECK(seg.region_count() == 2);
  CHECK(seg.region_moments(0).area_px == 11);  // the invalid cell is a hole

  auto ws = std::make_unique<otsu3d_workspace<16>>();
  const result<otsu3d_result> r = otsu3d_threshold(s.map, *ws);
  REQUIRE(r.has_value());
  otsu3d_classifier c(s.map, *r, 1);
  REQUIRE(seg.segment_with(s.map, c, segment_config{}) == status::ok);
  // The lone 900 um cell has a ground median: 3D Otsu leaves it out.
  REQUIRE(seg.region_count() == 1);
  CHECK(seg.region_moments(0).x_min >= 4);
  CHECK(seg.region_moments(0).x_max <= 7);

  depth_map empty;
  CHECK(seg.segment(empty, 0, segment_config{}) == status::invalid_argument);
}

}  // namespace ridgeline_test_segment
