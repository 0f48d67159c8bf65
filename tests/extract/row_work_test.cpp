// The per-line shortcuts of issue 17 against the step-by-step forms they replace: the region
// builder's runs of events (region_builder::events) against one rising() / falling() per event,
// and the centroid's direct weight table against density_weight's operator().
#include <doctest/doctest.h>

#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/density_weight.hpp"

namespace ridgeline_test_row_work {

using namespace ridgeline;

namespace {

struct built {
  fixed_vector<candidate, 64> list;
  candidate_counts counts;
};

bool same(const built& a, const built& b) {
  if (a.list.size() != b.list.size()) return false;
  for (std::size_t i = 0; i < a.list.size(); ++i) {
    const candidate &p = a.list[i], &q = b.list[i];
    if (p.x.q8 != q.x.q8 || p.first_px != q.first_px || p.width_px != q.width_px || p.peak_dn != q.peak_dn ||
        p.second_x.q8 != q.second_x.q8)
      return false;
  }
  return a.counts.regions_too_wide == b.counts.regions_too_wide && a.counts.regions_flat == b.counts.regions_flat &&
         a.counts.dropped_full == b.counts.dropped_full;
}

// Words of random events (runs of rises and falls of random lengths, gaps between), fed to one
// builder a word at a time and to another an event at a time; both must build the same regions.
template <typename Mask>
void run_equivalence(std::uint32_t seed) {
  constexpr int bits = static_cast<int>(8 * sizeof(Mask));
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 3000; ++trial) {
    const int words = 1 + static_cast<int>(rng() % 4);
    const std::int32_t size_px = words * bits + 8;
    std::vector<std::uint8_t> line(static_cast<std::size_t>(size_px));
    for (auto& v : line) v = static_cast<std::uint8_t>(rng() % 256);
    extractor_config cfg;
    cfg.max_region_width_px = 1 + static_cast<std::int32_t>(rng() % max_region_width_limit_px);
    const density_weight<std::uint8_t> weight(8);
    built by_run, by_event;
    vector_ref<candidate> out_run(by_run.list), out_event(by_event.list);
    detail::region_builder<std::uint8_t> a{line.data(), size_px, cfg, 255u, weight, out_run, by_run.counts, nullptr};
    detail::region_builder<std::uint8_t> b{line.data(), size_px, cfg, 255u, weight, out_event, by_event.counts, nullptr};
    // Runs: mostly short, sometimes as long as a whole word.
    const int max_run = rng() % 4 == 0 ? bits : 1 + static_cast<int>(rng() % 8);
    int kind = 0, left = 0;
    for (int w = 0; w < words; ++w) {
      Mask rising = 0, falling = 0;
      for (int k = 0; k < bits; ++k) {
        if (left == 0) {
          kind = static_cast<int>(rng() % 3);  // 0 none, 1 rising, 2 falling
          left = 1 + static_cast<int>(rng() % static_cast<unsigned>(max_run));
        }
        --left;
        if (kind == 1) rising |= Mask{1} << k;
        if (kind == 2) falling |= Mask{1} << k;
      }
      const std::int32_t x_base = 2 + w * bits;
      a.events(x_base, rising, falling);
      for (int k = 0; k < bits; ++k) {
        if ((rising >> k) & 1u) b.rising(x_base + k);
        if ((falling >> k) & 1u) b.falling(x_base + k);
      }
    }
    a.finish();
    b.finish();
    REQUIRE(same(by_run, by_event));
  }
}

}  // namespace

TEST_CASE("row work: runs of events build the regions that single events do (32-bit words)") {
  run_equivalence<std::uint32_t>(3);
}

TEST_CASE("row work: runs of events build the regions that single events do (64-bit words)") {
  run_equivalence<std::uint64_t>(5);
}

TEST_CASE("row work: the centroid's direct weight table gives operator()'s centres") {
  const density_weight<std::uint8_t> eight(8);
  REQUIRE(eight.direct_table() != nullptr);
  CHECK(density_weight<std::uint8_t>(8, true).direct_table() == nullptr);
  CHECK(density_weight<std::uint8_t>(7).direct_table() == nullptr);
  CHECK(density_weight<std::uint16_t>(12).direct_table() == nullptr);
  for (std::uint32_t v = 0; v < 256; ++v) REQUIRE(eight.direct_table()[v] == eight(v));
  // The same centres as the sums through operator(), computed here independently.
  std::mt19937 rng(9);
  for (int trial = 0; trial < 5000; ++trial) {
    std::uint8_t line[40];
    for (auto& v : line) v = static_cast<std::uint8_t>(rng() % 256);
    const std::int32_t first = static_cast<std::int32_t>(rng() % 30);
    const std::int32_t last = first + static_cast<std::int32_t>(rng() % 10);
    const std::uint32_t sat = rng() % 2 ? 255u : 200u;
    subpixel got{};
    std::uint32_t peak = 0;
    const bool ok = region_centroid(line, 40, first, last, eight, sat, got, &peak);
    const std::uint32_t left = first > 0 ? line[first - 1] : line[first];
    const std::uint32_t right = last + 1 < 40 ? line[last + 1] : line[last];
    const std::uint32_t floor_w = eight(left > right ? left : right);
    std::uint32_t sw = 0, swx = 0, pk = 0;
    for (std::int32_t x = first; x <= last; ++x) {
      const std::uint32_t w = eight(line[x]);
      const std::uint32_t wf = w > floor_w ? w - floor_w : 0u;
      sw += wf;
      swx += wf * static_cast<std::uint32_t>(x - first);
      pk = line[x] > pk ? line[x] : pk;
    }
    REQUIRE(ok == (sw != 0));
    if (!ok) continue;
    REQUIRE(peak == pk);
    const std::uint32_t floor_dn = left > right ? left : right;
    if (pk < sat || floor_dn >= sat)
      REQUIRE(got.q8 == first * 256 + static_cast<std::int32_t>(((swx << 8) + sw / 2) / sw));
  }
}

}  // namespace ridgeline_test_row_work
