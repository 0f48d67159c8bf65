#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/candidate_finder.hpp"

using namespace ridgeline;

namespace {
struct found {
  fixed_vector<candidate, 64> list;
  candidate_counts counts;
};

template <typename Pixel>
found run(const std::vector<Pixel>& line, extractor_config cfg, int bit_depth = 8 * sizeof(Pixel)) {
  found f;
  find_candidates(line.data(), static_cast<std::int32_t>(line.size()), cfg, density_weight<Pixel>(bit_depth),
                  (1u << bit_depth) - 1u, f.list, f.counts);
  return f;
}

extractor_config unfiltered(int k) {
  extractor_config c;
  c.mean_filter_width_px = 1;
  c.gradient_threshold_dn = k;
  return c;
}
}  // namespace

TEST_CASE("candidates: equation 7 on a hand-worked line") {
  //                                 0   1   2   3   4   5    6   7   8   9  10  11  12   13  14  15  16  17
  const std::vector<std::uint8_t> line{10, 10, 10, 40, 90, 120, 90, 40, 10, 10, 10, 10, 60, 100, 60, 10, 10, 10};
  const found f = run(line, unfiltered(12));
  REQUIRE(f.list.size() == 2);
  // Rises 3, 4, 5; falls at 6, 7, 8 -> [b, d] = [3, 7]; symmetric about 5.
  CHECK(f.list[0].first_px == 3);
  CHECK(f.list[0].width_px == 5);
  CHECK(f.list[0].peak_dn == 120);
  CHECK(f.list[0].x == subpixel::from_px(5));
  // Rises 12, 13; falls 14, 15 -> [12, 14].
  CHECK(f.list[1].first_px == 12);
  CHECK(f.list[1].width_px == 3);
  CHECK(f.list[1].peak_dn == 100);
  CHECK(f.list[1].x == subpixel::from_px(13));
}

TEST_CASE("candidates: a step of exactly K counts, K + 1 does not") {
  const std::vector<std::uint8_t> line{10, 10, 10, 40, 90, 120, 90, 40, 10, 10, 10};
  const found at_k = run(line, unfiltered(30));
  REQUIRE(at_k.list.size() == 1);
  CHECK(at_k.list[0].first_px == 3);
  CHECK(at_k.list[0].width_px == 5);
  const found above = run(line, unfiltered(31));
  REQUIRE(above.list.size() == 1);  // only the 50-level steps remain: rise at 4, fall at 7
  CHECK(above.list[0].first_px == 4);
  CHECK(above.list[0].width_px == 3);
}

TEST_CASE("candidates: no steps, no candidates") {
  CHECK(run(std::vector<std::uint8_t>(100, 77), unfiltered(5)).list.empty());
  std::vector<std::uint8_t> ramp(100);
  for (int i = 0; i < 100; ++i) ramp[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i * 2);
  CHECK(run(ramp, unfiltered(5)).list.empty());   // steps of 2 < K
  CHECK(run(std::vector<std::uint8_t>(3, 0), unfiltered(5)).list.empty());  // shorter than a step
}

TEST_CASE("candidates: a rise without a fall, or a plateau wider than the limit, is dropped and counted") {
  std::vector<std::uint8_t> line(80, 10);
  for (int x = 20; x < 55; ++x) line[static_cast<std::size_t>(x)] = 200;  // 35 px plateau
  extractor_config c = unfiltered(20);
  c.max_region_width_px = 20;
  const found f = run(line, c);
  CHECK(f.list.empty());
  CHECK(f.counts.regions_too_wide == 1);
  c.max_region_width_px = 40;
  const found g = run(line, c);
  REQUIRE(g.list.size() == 1);
  CHECK(g.list[0].width_px == 35);
  CHECK(std::fabs(g.list[0].x.px() - 37.0) < 1e-9);
}

TEST_CASE("candidates: the implicit mean filter equals filtering first") {
  // Reference: build the w-wide box means explicitly and apply equation 7 on them with the
  // documented region rules; compare regions (not centres, which read raw pixels).
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 6.0);
  for (int w : {1, 3, 5, 7}) {
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<std::uint8_t> line(200);
      const double x0 = 50 + trial * 5.3, x1 = 140 + trial * 1.7;
      for (int x = 0; x < 200; ++x) {
        double v = 15 + 180 * std::exp(-(x - x0) * (x - x0) / 8.0) + 90 * std::exp(-(x - x1) * (x - x1) / 4.5) + noise(rng);
        line[static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(std::fmin(std::fmax(std::round(v), 0.0), 255.0));
      }
      const int k = 10, h = w / 2, maxw = 20;
      std::vector<std::pair<int, int>> expected;
      int state = 0, b = 0, d = 0;
      auto mean = [&](int x) { double s = 0; for (int j = x - h; j <= x + h; ++j) s += line[static_cast<std::size_t>(j)]; return s / w; };
      auto emit = [&]() {
        state = 0;
        if (d - b + 1 > maxw) return;
        // A region with no pixel above the brighter of its outside neighbours is flat: dropped.
        const int floor = std::max(line[static_cast<std::size_t>(b - 1)], line[static_cast<std::size_t>(d + 1)]);
        bool flat = true;
        for (int x = b; x <= d; ++x) flat = flat && line[static_cast<std::size_t>(x)] <= floor;
        if (!flat) expected.emplace_back(b, d);
      };
      for (int x = h + 1; x <= 199 - h; ++x) {
        const double step = mean(x) - mean(x - 1);
        if (step >= k) {
          if (state == 2) emit();
          if (state == 0) { b = x; state = 1; } else if (x - b >= maxw) b = x;
        } else if (-step >= k) {
          if (state == 1) { d = x - 1; state = 2; }
          else if (state == 2) { if (x - 1 - b < maxw) d = x - 1; else emit(); }
        }
      }
      if (state == 2) emit();
      extractor_config c;
      c.mean_filter_width_px = w;
      c.gradient_threshold_dn = k;
      c.max_region_width_px = maxw;
      const found f = run(line, c);
      CAPTURE(w);
      CAPTURE(trial);
      REQUIRE(f.counts.dropped_full == 0);
      REQUIRE(f.list.size() == expected.size());
      for (std::size_t i = 0; i < f.list.size(); ++i) {
        CHECK(f.list[i].first_px == expected[i].first);
        CHECK(f.list[i].first_px + f.list[i].width_px - 1 == expected[i].second);
      }
    }
  }
}

TEST_CASE("candidates: a full buffer keeps the brightest, in x order, and counts every drop") {
  std::vector<std::uint8_t> line(400, 10);
  const int peaks[12] = {60, 200, 70, 80, 190, 90, 100, 180, 110, 120, 170, 130};
  for (int i = 0; i < 12; ++i)
    for (int x = -2; x <= 2; ++x)
      line[static_cast<std::size_t>(20 + 30 * i + x)] = static_cast<std::uint8_t>(10 + (peaks[i] - 10) * (3 - std::abs(x)) / 3);
  found f;
  fixed_vector<candidate, 4> small;
  find_candidates(line.data(), 400, unfiltered(10), density_weight<std::uint8_t>(8), 255u, small, f.counts);
  REQUIRE(small.size() == 4);
  CHECK(f.counts.dropped_full == 8);
  CHECK(small[0].peak_dn == 200);
  CHECK(small[1].peak_dn == 190);
  CHECK(small[2].peak_dn == 180);
  CHECK(small[3].peak_dn == 170);
  for (std::size_t i = 1; i < small.size(); ++i) CHECK(small[i - 1].x < small[i].x);
}

TEST_CASE("candidates: 12-bit data in 16-bit words") {
  std::vector<std::uint16_t> line(64, 160);
  for (int x = -4; x <= 4; ++x) line[static_cast<std::size_t>(32 + x)] = static_cast<std::uint16_t>(160 + 3000 * std::exp(-x * x / 8.0));
  const found f = run(line, unfiltered(12 * 16), 12);
  REQUIRE(f.list.size() == 1);
  CHECK(f.list[0].x == subpixel::from_px(32));
  CHECK(f.list[0].peak_dn == 3160);
}

TEST_CASE("event scan: the SIMD block test answers exactly as the scalar one") {
  INFO("event scan path: " << std::string(detail::event_scan_path()));
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20000; ++trial) {
    std::uint8_t a8[32], b8[32];
    std::uint16_t a16[32], b16[32];
    const int spread = 1 + static_cast<int>(rng() % 255);
    for (int i = 0; i < 32; ++i) {
      const int base = static_cast<int>(rng() % 256);
      a8[i] = static_cast<std::uint8_t>(base);
      b8[i] = static_cast<std::uint8_t>(std::min(255, std::max(0, base + static_cast<int>(rng() % (2 * spread + 1)) - spread)));
      a16[i] = static_cast<std::uint16_t>(rng() % 65536);
      b16[i] = static_cast<std::uint16_t>(std::min(65535, std::max(0, int(a16[i]) + static_cast<int>(rng() % 8001) - 4000)));
    }
    const std::int32_t kw8 = 1 + static_cast<std::int32_t>(rng() % 255);
    const std::int32_t kw16 = 1 + static_cast<std::int32_t>(rng() % 4500);
    const detail::event_masks s8 = detail::block_events(a8, b8, kw8), r8 = detail::block_events_scalar(a8, b8, kw8);
    const detail::event_masks s16 = detail::block_events(a16, b16, kw16), r16 = detail::block_events_scalar(a16, b16, kw16);
    REQUIRE(s8.rising == r8.rising);
    REQUIRE(s8.falling == r8.falling);
    REQUIRE(s16.rising == r16.rising);
    REQUIRE(s16.falling == r16.falling);
    const bool any8 = r8.any() || detail::block_events_scalar(a8 + 16, b8 + 16, kw8).any();
    const bool any16 = r16.any() || detail::block_events_scalar(a16 + 16, b16 + 16, kw16).any();
    REQUIRE(detail::pair_has_event(a8, b8, kw8) == any8);
    REQUIRE(detail::pair_has_event(a16, b16, kw16) == any16);
  }
}

// A stripe (peak 180 DN, sigma 1.5 px, centre 30.3) with a weaker line 4 px below it (35 %: the
// secondary reflection of a transparent bead) that the gradient test keeps in the same region.
namespace {
std::vector<std::uint8_t> stripe_line(double centre_px, double second_rel, double second_offset_px) {
  std::vector<std::uint8_t> line(64);
  for (std::size_t x = 0; x < line.size(); ++x) {
    const double d1 = (static_cast<double>(x) - centre_px) / 1.5;
    const double d2 = (static_cast<double>(x) - centre_px - second_offset_px) / 1.5;
    const double v = 6.0 + 180.0 * std::exp(-0.5 * d1 * d1) + second_rel * 180.0 * std::exp(-0.5 * d2 * d2);
    line[x] = static_cast<std::uint8_t>(std::lround(std::fmin(v, 255.0)));
  }
  return line;
}
double centre_px(const found& f) { return f.list.size() == 1 ? f.list[0].x.px() : -1.0; }
}  // namespace

TEST_CASE("candidates: centroid_half_window_px keeps a merged second line out of the centre") {
  extractor_config whole;
  extractor_config window = whole;
  window.centroid_half_window_px = 2;
  // Alone, the window changes the centre by a few hundredths of a pixel at most.
  const std::vector<std::uint8_t> clean = stripe_line(30.3, 0.0, 0.0);
  const double c_whole = centre_px(run(clean, whole));
  const double c_window = centre_px(run(clean, window));
  CHECK(std::fabs(c_whole - 30.3) < 0.05);
  CHECK(std::fabs(c_window - 30.3) < 0.05);
  // With the merged second line: one region either way; the whole region's centre is pulled
  // towards it, the windowed one stays within 0.15 px of the stripe.
  const std::vector<std::uint8_t> merged = stripe_line(30.3, 0.35, 4.0);
  const found fw = run(merged, whole), fn = run(merged, window);
  REQUIRE(fw.list.size() == 1);
  REQUIRE(fn.list.size() == 1);
  MESSAGE("merged second line: whole region " << centre_px(fw) - 30.3 << " px, window " << centre_px(fn) - 30.3 << " px");
  CHECK(centre_px(fw) - 30.3 > 0.5);
  CHECK(std::fabs(centre_px(fn) - 30.3) < 0.15);
  // Out of range is refused.
  window.centroid_half_window_px = -1;
  CHECK(validate(window) == status::invalid_argument);
}
