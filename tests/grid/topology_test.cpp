// Grid topology: links along both strips, (i, j) by traversal, holes bridged, conflicts counted.
#include <doctest/doctest.h>

#include <cstdint>
#include <vector>

#include "../stereo/grid_pair_fixture.hpp"
#include "ridgeline/grid/topology.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_grid_topology_test {

using namespace ridgeline;
using namespace ridgeline::grid;
namespace fx = grid_pair_fixture;

topology_config config_for(const fx::scene& s) {
  topology_config cfg;
  cfg.spacing_px = static_cast<float>(s.spacing_px[0]);
  return cfg;
}

// Every crossing of each component must carry the truth's indices minus one constant offset
// per component; returns the number of crossings that do not.
int wrong_indices(const fx::scene& s, const fx::detections& d, const grid_topology<1024>& topo) {
  std::vector<int> off_i(d.points.size(), 0), off_j(d.points.size(), 0);
  std::vector<bool> seen(d.points.size(), false);
  int wrong = 0;
  for (std::size_t k = 0; k < d.points.size(); ++k) {
    const std::int32_t c = topo.component(k);
    if (c < 0) continue;
    const fx::truth_crossing& t = s.truth[d.truth_index[k]];
    const int oi = t.i - topo.node(k).i, oj = t.j - topo.node(k).j;
    if (!seen[c]) {
      seen[c] = true;
      off_i[c] = oi;
      off_j[c] = oj;
    } else if (oi != off_i[c] || oj != off_j[c]) {
      ++wrong;
    }
  }
  return wrong;
}

TEST_CASE("topology: random rigs and planes, single crossings missing: indices follow the truth") {
  static grid_topology<1024> topo;
  sim::rng g(0x70901061u);
  int bridged_total = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const fx::scene s = fx::make_scene(g, trial % 2 == 0);
    fx::detections all = fx::detect(s, 0, g, 0.1, 0.0);
    // Drop single crossings only: a crossing is dropped when none of its four grid
    // neighbours was (so every gap along a strip is one crossing).
    fx::detections d;
    std::vector<char> dropped(s.truth.size(), 0);
    auto at = [&](int i, int j) -> int {
      for (std::size_t k = 0; k < s.truth.size(); ++k)
        if (s.truth[k].i == i && s.truth[k].j == j) return static_cast<int>(k);
      return -1;
    };
    int drops = 0;
    for (std::size_t k = 0; k < s.truth.size(); ++k) {
      if (g.uniform01() > 0.12) continue;
      const fx::truth_crossing& t = s.truth[k];
      bool free = true;
      for (int n = 0; n < 4; ++n) {
        const int q = at(t.i + (n == 0) - (n == 1), t.j + (n == 2) - (n == 3));
        if (q >= 0 && dropped[q]) free = false;
      }
      if (free) {
        dropped[k] = 1;
        ++drops;
      }
    }
    for (std::size_t k = 0; k < all.points.size(); ++k)
      if (!dropped[all.truth_index[k]]) {
        d.points.push_back(all.points[k]);
        d.truth_index.push_back(all.truth_index[k]);
      }
    REQUIRE(topo.build(d.points.data(), d.points.size(), config_for(s)) == status::ok);
    const topology_stats& st = topo.stats();
    CAPTURE(trial);
    CAPTURE(d.points.size());
    CHECK(wrong_indices(s, d, topo) == 0);
    CHECK(st.conflicting_links == 0);
    CHECK(st.main_size >= static_cast<std::int32_t>(0.95 * d.points.size()));
    // The main component's reference has i = j = 0, and indexed is set there only.
    REQUIRE(st.main_reference >= 0);
    CHECK(topo.node(st.main_reference).i == 0);
    CHECK(topo.node(st.main_reference).j == 0);
    for (std::size_t k = 0; k < d.points.size(); ++k)
      CHECK(topo.node(k).indexed == (topo.component(k) == st.main_component));
    // Neighbour entries agree with the indices: one step, or two across a dropped crossing.
    for (std::size_t k = 0; k < d.points.size(); ++k)
      for (int dir = 0; dir < 4; ++dir) {
        const std::int32_t q = topo.node(k).neighbour[dir];
        if (q == no_neighbour) continue;
        const fx::truth_crossing& a = s.truth[d.truth_index[k]];
        const fx::truth_crossing& b = s.truth[d.truth_index[q]];
        const int di = b.i - a.i, dj = b.j - a.j;
        const int step = dir < 2 ? di : dj;
        CHECK((dir < 2 ? dj : di) == 0);
        CHECK(step == ((dir == along_plus_u || dir == along_plus_v) ? 1 : -1) * (std::abs(step)));
        CHECK(std::abs(step) <= 2);
        if (std::abs(step) == 2) {
          const int mid = at(a.i + di / 2, a.j + dj / 2);
          CHECK(mid >= 0);
          if (mid >= 0) CHECK((dropped[mid] == 1 || !s.truth[mid].visible[0]));  // not detected
        }
      }
    bridged_total += st.bridged_links;
    if (drops > 5) CHECK(st.bridged_links > 0);
  }
  CHECK(bridged_total > 20);
}

TEST_CASE("topology: a band of occluded columns splits the grid into two consistent components") {
  static grid_topology<1024> topo;
  sim::rng g(0x0cc1u);
  for (int trial = 0; trial < 6; ++trial) {
    const fx::scene s = fx::make_scene(g, false);
    const fx::detections all = fx::detect(s, 0, g, 0.1, 0.0);
    fx::detections d;
    for (std::size_t k = 0; k < all.points.size(); ++k) {
      const int i = s.truth[all.truth_index[k]].i;
      if (i == 0 || i == 1 || i == 2) continue;  // three columns missing: not bridged
      d.points.push_back(all.points[k]);
      d.truth_index.push_back(all.truth_index[k]);
    }
    REQUIRE(topo.build(d.points.data(), d.points.size(), config_for(s)) == status::ok);
    CAPTURE(trial);
    CHECK(topo.stats().components == 2);
    CHECK(wrong_indices(s, d, topo) == 0);
    CHECK(topo.stats().conflicting_links == 0);
    // No link crosses the band.
    for (std::size_t k = 0; k < d.points.size(); ++k) {
      const int ik = s.truth[d.truth_index[k]].i;
      for (int dir = 0; dir < 2; ++dir) {
        const std::int32_t q = topo.node(k).neighbour[dir];
        if (q != no_neighbour) CHECK((s.truth[d.truth_index[q]].i < 0) == (ik < 0));
      }
    }
  }
}

TEST_CASE("topology: no link along an arm a crossing was not fitted from") {
  // A line of crossings whose strip was seen on one side only (crossing_point::arms: a face
  // edge between columns -1 and 0): the neighbours are where they would be, but the strip
  // between them was not seen, so the grid splits there into two consistent components.
  static grid_topology<1024> topo;
  sim::rng g(0xa4a5u);
  for (int trial = 0; trial < 6; ++trial) {
    const fx::scene s = fx::make_scene(g, false);
    fx::detections d = fx::detect(s, 0, g, 0.1, 0.0);
    int cut = 0;
    for (std::size_t k = 0; k < d.points.size(); ++k) {
      const int i = s.truth[d.truth_index[k]].i;
      // Column 0 lacks its -u arm, column -1 its +u arm (in turn, both or one of them).
      if (i == 0 && trial % 3 != 1) d.points[k].arms &= static_cast<std::uint8_t>(~(1u << along_minus_u)), ++cut;
      if (i == -1 && trial % 3 != 2) d.points[k].arms &= static_cast<std::uint8_t>(~(1u << along_plus_u)), ++cut;
    }
    REQUIRE(cut > 3);
    REQUIRE(topo.build(d.points.data(), d.points.size(), config_for(s)) == status::ok);
    CAPTURE(trial);
    CHECK(topo.stats().components == 2);
    CHECK(wrong_indices(s, d, topo) == 0);
    for (std::size_t k = 0; k < d.points.size(); ++k) {
      const int ik = s.truth[d.truth_index[k]].i;
      for (int dir = 0; dir < 2; ++dir) {
        const std::int32_t q = topo.node(k).neighbour[dir];
        if (q != no_neighbour) CHECK((s.truth[d.truth_index[q]].i < 0) == (ik < 0));
      }
    }
    // With every arm, the same crossings form one component.
    for (crossing_point& p : d.points) p.arms = 0x0F;
    REQUIRE(topo.build(d.points.data(), d.points.size(), config_for(s)) == status::ok);
    CHECK(topo.stats().components == 1);
  }
}

TEST_CASE("topology: two paths that disagree are counted as a conflict") {
  // Row 0 at v = 0: u = 0, 100, 200; row 1 at v = 100: u = 0, 100. The crossing (100, 100)
  // says its vertical strip runs towards (200, 0) (slope du/dv = -1, as does (200, 0)), so
  // it is linked there: along its row it is i = +1 from (0, 100), along that strip i = +2.
  crossing_point p[5];
  const float uv[5][2] = {{0, 0}, {100, 0}, {200, 0}, {0, 100}, {100, 100}};
  for (int k = 0; k < 5; ++k) {
    p[k].u_px = uv[k][0];
    p[k].v_px = uv[k][1];
  }
  p[2].vertical_slope = -1.0f;
  p[4].vertical_slope = -1.0f;
  grid_topology<8> topo;
  topology_config cfg;
  cfg.spacing_px = 100.0f;
  cfg.step_tolerance = 0.45f;  // the diagonal link is 1.41 spacings long
  REQUIRE(topo.build(p, 5, cfg) == status::ok);
  CHECK(topo.stats().components == 1);
  CHECK(topo.stats().links == 5);
  CHECK(topo.stats().conflicting_links == 1);
  CHECK(topo.node(4).neighbour[along_minus_v] == 2);
  CHECK(topo.node(1).neighbour[along_plus_v] == no_neighbour);  // not mutual
}

TEST_CASE("topology: isolated and unrefined crossings stay out of every component") {
  crossing_point p[4];
  p[0].u_px = 0.0f;
  p[1].u_px = 100.0f;
  p[2].u_px = 200.0f;
  p[2].outcome = refine_outcome::fit_failed;
  p[3].u_px = 700.0f;
  p[3].v_px = 700.0f;
  grid_topology<4> topo;
  REQUIRE(topo.build(p, 4, topology_config{}) == status::ok);
  CHECK(topo.stats().components == 1);
  CHECK(topo.stats().isolated == 2);
  CHECK(topo.component(2) == no_component);
  CHECK(topo.component(3) == no_component);
  CHECK_FALSE(topo.node(3).indexed);
  CHECK(topo.node(0).indexed);
  CHECK(topo.node(1).i - topo.node(0).i == 1);
}

TEST_CASE("topology: bad arguments give a status") {
  grid_topology<4> topo;
  crossing_point p[5];
  topology_config cfg;
  CHECK(topo.build(nullptr, 3, cfg) == status::invalid_argument);
  CHECK(topo.build(p, 5, cfg) == status::too_large);
  cfg.spacing_px = 0.0f;
  CHECK(topo.build(p, 2, cfg) == status::invalid_argument);
  cfg = topology_config{};
  cfg.max_link_ratio = cfg.min_link_ratio;
  CHECK(topo.build(p, 2, cfg) == status::invalid_argument);
  cfg = topology_config{};
  cfg.step_tolerance = 0.5f;
  CHECK(topo.build(p, 2, cfg) == status::invalid_argument);
  cfg = topology_config{};
  cfg.max_angle_rad = 2.0f;
  CHECK(topo.build(p, 2, cfg) == status::invalid_argument);
  CHECK(topo.build(p, 0, topology_config{}) == status::ok);
  CHECK(topo.stats().components == 0);
}

}  // namespace ridgeline_test_grid_topology_test
