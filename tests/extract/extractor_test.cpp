#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/extract/extractor.hpp"

using namespace ridgeline;

namespace {
// A test-local renderer (independent of the simulator): Gaussian stripe per row, noise, clip.
template <typename Pixel>
std::vector<Pixel> render(int w, int h, std::vector<double>& truth, double peak, double noise, int bits,
                          unsigned seed, double bg = 10) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<Pixel> img(static_cast<std::size_t>(w * h));
  truth.assign(static_cast<std::size_t>(h), 0.0);
  const double full = std::ldexp(1.0, bits) - 1;
  for (int y = 0; y < h; ++y) {
    const double x0 = w * 0.5 + 0.2 * w * std::sin(y / 37.0) + 0.31 * std::cos(y / 5.0);
    truth[static_cast<std::size_t>(y)] = x0;
    for (int x = 0; x < w; ++x) {
      const double s = 2.0 * std::sqrt(2.0);
      double v = bg + peak * 2.0 * std::sqrt(2 * M_PI) * 0.5 * (std::erf((x + 0.5 - x0) / s) - std::erf((x - 0.5 - x0) / s));
      v = std::fmin(std::fmax(std::round(v + n(rng)), 0.0), full);
      img[static_cast<std::size_t>(y * w + x)] = static_cast<Pixel>(v);
    }
  }
  return img;
}
}  // namespace

TEST_CASE("extractor: finds a clean stripe in every row near the noise bound") {
  std::vector<double> truth;
  const auto img = render<std::uint8_t>(320, 240, truth, 200, 2.0, 8, 1);
  static frame_extractor<std::uint8_t> fx;
  std::vector<stripe_point> out(240);
  REQUIRE(fx.extract(image_view<std::uint8_t>(img.data(), 320, 240, 320), out.data(), out.size()) == status::ok);
  double se = 0;
  for (int y = 0; y < 240; ++y) {
    REQUIRE(out[static_cast<std::size_t>(y)].source == point_source::measured);
    const double e = out[static_cast<std::size_t>(y)].x.px() - truth[static_cast<std::size_t>(y)];
    se += e * e;
  }
  // Cramer-Rao for this model: (2 / 200) * sqrt(2 * 2 / sqrt(pi)) = 0.015 px; allow 1.5x.
  CHECK(std::sqrt(se / 240) < 0.0225);
  CHECK(fx.stats().lines == 240);
  CHECK(fx.stats().measured_points == 240);
  CHECK(fx.stats().empty_lines == 0);
}

TEST_CASE("extractor: streaming equals whole-frame, with the documented latency") {
  std::vector<double> truth;
  auto img = render<std::uint8_t>(200, 150, truth, 150, 6.0, 8, 2);
  for (int y = 60; y < 63; ++y)  // a bright glint far from the stripe for three rows
    for (int x = 20; x < 24; ++x) img[static_cast<std::size_t>(y * 200 + x)] = 255;
  for (int y = 90; y < 120; ++y)  // a long dropout
    for (int x = 0; x < 200; ++x) img[static_cast<std::size_t>(y * 200 + x)] = 10;
  static frame_extractor<std::uint8_t> fx;
  std::vector<stripe_point> frame(150);
  REQUIRE(fx.extract(image_view<std::uint8_t>(img.data(), 200, 150, 200), frame.data(), frame.size()) == status::ok);

  static stripe_extractor<std::uint8_t> sx;
  REQUIRE(sx.begin(200, 8) == status::ok);
  std::vector<stripe_point> streamed;
  std::vector<int> pushed_at;
  int pushed = 0;
  auto sink = [&](std::int32_t line, const stripe_point& p) {
    REQUIRE(line == static_cast<int>(streamed.size()));
    streamed.push_back(p);
    pushed_at.push_back(pushed);
  };
  for (int y = 0; y < 150; ++y) {
    ++pushed;
    REQUIRE(sx.push_line(line_view<std::uint8_t>{img.data() + y * 200, 200}, sink) == status::ok);
  }
  REQUIRE(sx.finish(sink) == status::ok);
  REQUIRE(streamed.size() == 150);
  const int latency = sx.latency_lines();
  CHECK(latency == 1 + 5 + 4);
  for (int y = 0; y < 150; ++y) {
    CAPTURE(y);
    CHECK(streamed[static_cast<std::size_t>(y)].x == frame[static_cast<std::size_t>(y)].x);
    CHECK(streamed[static_cast<std::size_t>(y)].source == frame[static_cast<std::size_t>(y)].source);
    if (y + latency < 150) CHECK(pushed_at[static_cast<std::size_t>(y)] == y + 1 + latency);
  }
  // The glint rows keep the stripe, the dropout stays empty: no invented points.
  for (int y = 60; y < 63; ++y) CHECK(std::fabs(frame[static_cast<std::size_t>(y)].x.px() - truth[static_cast<std::size_t>(y)]) < 0.5);
  for (int y = 90; y < 120; ++y) CHECK_FALSE(frame[static_cast<std::size_t>(y)].valid());
}

TEST_CASE("extractor: columns give the same points as rows of the transposed image") {
  std::vector<double> truth;
  const auto img = render<std::uint16_t>(160, 120, truth, 3000, 30, 12, 3, 160);
  std::vector<std::uint16_t> t(static_cast<std::size_t>(160 * 120));
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) t[static_cast<std::size_t>(x * 120 + y)] = img[static_cast<std::size_t>(y * 160 + x)];
  extractor_config cfg = default_config_for_bit_depth(12);
  static frame_extractor<std::uint16_t, 256> by_rows, by_cols;
  REQUIRE(by_rows.configure(cfg) == status::ok);
  cfg.axis = stripe_axis::cols;
  REQUIRE(by_cols.configure(cfg) == status::ok);
  std::vector<stripe_point> a(120), b(120);
  REQUIRE(by_rows.extract(image_view<std::uint16_t>(img.data(), 160, 120, 160, 12), a.data(), a.size()) == status::ok);
  REQUIRE(by_cols.extract(image_view<std::uint16_t>(t.data(), 120, 160, 120, 12), b.data(), b.size()) == status::ok);
  for (int i = 0; i < 120; ++i) {
    CHECK(a[static_cast<std::size_t>(i)].x == b[static_cast<std::size_t>(i)].x);
    CHECK(a[static_cast<std::size_t>(i)].valid());
  }
}

TEST_CASE("extractor: 8-bit columns, gathered 8 x 8 at a time, give the points of the transposed rows, any size") {
  // Sizes that are not multiples of the 8-column blocks or the 8-row tiles, and one that is.
  const int sizes[][2] = {{150, 117}, {64, 64}, {33, 9}, {21, 7}};
  for (const auto& wh : sizes) {
    const int w = wh[0], h = wh[1];
    std::vector<double> truth;
    const auto img = render<std::uint8_t>(w, h, truth, 200, 4, 8, 11);
    std::vector<std::uint8_t> t(static_cast<std::size_t>(w * h));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) t[static_cast<std::size_t>(x * h + y)] = img[static_cast<std::size_t>(y * w + x)];
    extractor_config cfg{};
    static frame_extractor<std::uint8_t, 256> by_rows, by_cols;
    REQUIRE(by_rows.configure(cfg) == status::ok);
    cfg.axis = stripe_axis::cols;
    REQUIRE(by_cols.configure(cfg) == status::ok);
    std::vector<stripe_point> a(static_cast<std::size_t>(h)), b(static_cast<std::size_t>(h));
    REQUIRE(by_rows.extract(image_view<std::uint8_t>(img.data(), w, h, w, 8), a.data(), a.size()) == status::ok);
    REQUIRE(by_cols.extract(image_view<std::uint8_t>(t.data(), h, w, h, 8), b.data(), b.size()) == status::ok);
    int valid = 0;
    for (int i = 0; i < h; ++i) {
      CHECK(a[static_cast<std::size_t>(i)].x == b[static_cast<std::size_t>(i)].x);
      CHECK(a[static_cast<std::size_t>(i)].source == b[static_cast<std::size_t>(i)].source);
      valid += a[static_cast<std::size_t>(i)].valid() ? 1 : 0;
    }
    CHECK(valid > h / 2);
  }
}

TEST_CASE("extractor: errors are values") {
  static frame_extractor<std::uint8_t, 64> fx;
  std::vector<std::uint8_t> img(100 * 100, 0);
  std::vector<stripe_point> out(100);
  const auto view = image_view<std::uint8_t>(img.data(), 100, 100, 100);
  CHECK(fx.extract(view, out.data(), 99) == status::invalid_argument);
  CHECK(fx.extract(view, nullptr, 100) == status::invalid_argument);
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  REQUIRE(fx.configure(cfg) == status::ok);
  CHECK(fx.extract(view, out.data(), 100) == status::too_large);  // columns of 100 > 64
  cfg.mean_filter_width_px = 4;
  CHECK(fx.configure(cfg) == status::invalid_argument);
  cfg = extractor_config{};
  cfg.policy = spot_policy::all;
  REQUIRE(fx.configure(cfg) == status::ok);
  CHECK(fx.extract(view, out.data(), 100) == status::invalid_argument);

  static stripe_extractor<std::uint8_t> sx;
  auto sink = [](std::int32_t, const stripe_point&) {};
  CHECK(sx.push_line(line_view<std::uint8_t>{img.data(), 100}, sink) == status::out_of_order);
  CHECK(sx.finish(sink) == status::out_of_order);
  CHECK(sx.begin(100, 9) == status::invalid_argument);
  REQUIRE(sx.begin(100, 8) == status::ok);
  CHECK(sx.push_line(line_view<std::uint8_t>{img.data(), 99}, sink) == status::invalid_argument);
  CHECK(sx.finish(sink) == status::ok);
  CHECK(sx.finish(sink) == status::out_of_order);
}

TEST_CASE("extractor: spot_policy::all reports every candidate of a line in x order") {
  std::vector<std::uint8_t> img(3 * 100, 10);
  for (int y = 0; y < 3; ++y)
    for (int c : {20, 50, 80})
      for (int d = -2; d <= 2; ++d) img[static_cast<std::size_t>(y * 100 + c + d)] = static_cast<std::uint8_t>(200 - 40 * std::abs(d) + c);
  static frame_extractor<std::uint8_t> fx;
  std::vector<std::pair<int, double>> got;
  REQUIRE(fx.extract_all(image_view<std::uint8_t>(img.data(), 100, 3, 100), [&](std::int32_t line, const stripe_point& p) {
            if (p.valid()) got.emplace_back(line, p.x.px());
          }) == status::ok);
  REQUIRE(got.size() == 9);
  for (std::size_t i = 0; i < 9; ++i) {
    CHECK(got[i].first == static_cast<int>(i / 3));
    CHECK(got[i].second == doctest::Approx(20 + 30 * (i % 3)).epsilon(0.001));
  }
}

namespace {
// What one frame of the selection stage gave: every sink call, every choice-hook call, stats.
struct selection_log {
  std::vector<std::int32_t> lines;
  std::vector<stripe_point> points;
  std::vector<std::int32_t> hooked;  // line, then index, per hook call
  extraction_stats stats{};
};
void note_hook(void* log, std::int32_t line, const candidate*, std::int32_t index) noexcept {
  static_cast<selection_log*>(log)->hooked.push_back(line);
  static_cast<selection_log*>(log)->hooked.push_back(index);
}
bool same_point(const stripe_point& a, const stripe_point& b) {
  return a.x == b.x && a.peak == b.peak && a.width_px == b.width_px && a.source == b.source &&
         a.second_x == b.second_x && a.amplitude_dn == b.amplitude_dn && a.second_amplitude_dn == b.second_amplitude_dn;
}
}  // namespace

TEST_CASE("extractor: push_frame_candidates equals push_candidates line by line") {
  // Random candidate lists: mostly one per line on a drifting stripe (screening's main run),
  // with empty lines, gaps, jumps (suspect runs), crowded lines (scores), wide regions
  // (rejected), two-component regions (leading_edge) and buffer-full drops.
  constexpr std::size_t cap = 4;
  std::mt19937 rng(17);
  const spot_policy policies[] = {spot_policy::best, spot_policy::strongest, spot_policy::first, spot_policy::last,
                                  spot_policy::all, spot_policy::nearest, spot_policy::leading_edge};
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const std::int32_t lines = trial % 7 == 0 ? trial % 3 : 1 + static_cast<std::int32_t>(rng() % 400);
    std::vector<candidate> lists(static_cast<std::size_t>(lines > 0 ? lines : 1) * cap);
    std::vector<std::uint8_t> counts(static_cast<std::size_t>(lines > 0 ? lines : 1), 0);
    std::vector<std::uint16_t> full(counts.size(), 0);
    double x = 50;
    for (std::int32_t i = 0; i < lines; ++i) {
      x += (rng() % 100 < 3 ? 40.0 : 0.7) * ((rng() % 2) ? 1 : -1);
      const unsigned r = rng() % 100;
      const std::size_t n = r < 10 ? 0 : r < 80 ? 1 : 2 + rng() % (cap - 1);
      std::int32_t at = 0;
      for (std::size_t k = 0; k < n; ++k) {
        candidate& c = lists[static_cast<std::size_t>(i) * cap + k];
        const double cx = k == 0 ? x : x + 5.0 * static_cast<double>(k) + static_cast<double>(rng() % 30);
        c.x = subpixel::from_q8(static_cast<std::int32_t>(cx * 256) + static_cast<std::int32_t>(rng() % 64));
        c.first_px = at + static_cast<std::int32_t>(cx) - 3;
        at += 2;
        c.width_px = static_cast<std::uint16_t>(rng() % 100 < 5 ? 30 : 3 + rng() % 10);
        c.peak_dn = static_cast<std::uint16_t>(20 + rng() % 230);
        c.second_x = c.x;
        if (rng() % 10 == 0) {
          c.second_x = subpixel::from_q8(c.x.q8 + static_cast<std::int32_t>(rng() % 1000) - 500);
          c.amplitude_dn = static_cast<std::uint16_t>(rng() % 200);
          c.second_amplitude_dn = static_cast<std::uint16_t>(1 + rng() % 200);
        }
      }
      counts[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(n);
      full[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(rng() % 50 == 0 ? 1 + rng() % 3 : 0);
    }
    candidate_counts frame_drops{};
    frame_drops.regions_too_wide = rng() % 5;
    frame_drops.regions_flat = rng() % 5;
    frame_drops.two_fitted = rng() % 5;
    frame_drops.two_resolved = rng() % 3;
    frame_drops.dropped_full = 77;  // not read
    for (spot_policy policy : policies) {
      extractor_config cfg;
      cfg.policy = policy;
      cfg.leading_end = trial % 2 ? line_end::low_x : line_end::high_x;
      cfg.continuity_radius_lines = 1 + trial % 3;
      cfg.min_run_length_lines = 1 + trial % 6;
      cfg.max_gap_lines = trial % 5;
      cfg.min_relative_intensity_permille = trial % 4 == 0 ? 0 : 300;
      for (bool hooked : {false, true}) {
        selection_log by_line, by_frame;
        static stripe_extractor<std::uint8_t, cap> a, b;
        REQUIRE(a.configure(cfg) == status::ok);
        REQUIRE(b.configure(cfg) == status::ok);
        a.set_choice_hook(hooked ? &note_hook : nullptr, hooked ? &by_line : nullptr);
        b.set_choice_hook(hooked ? &note_hook : nullptr, hooked ? &by_frame : nullptr);
        REQUIRE(a.begin(lines > 0 ? lines : 1, 8) == status::ok);
        REQUIRE(b.begin(lines > 0 ? lines : 1, 8) == status::ok);
        auto sink_a = [&](std::int32_t line, const stripe_point& p) {
          by_line.lines.push_back(line);
          by_line.points.push_back(p);
        };
        auto sink_b = [&](std::int32_t line, const stripe_point& p) {
          by_frame.lines.push_back(line);
          by_frame.points.push_back(p);
        };
        for (std::int32_t i = 0; i < lines; ++i) {
          candidate_counts d{};
          if (i == 0) {
            d = frame_drops;
            d.dropped_full = 0;
          }
          d.dropped_full = full[static_cast<std::size_t>(i)];
          REQUIRE(a.push_candidates(&lists[static_cast<std::size_t>(i) * cap], counts[static_cast<std::size_t>(i)], d,
                                    sink_a) == status::ok);
        }
        REQUIRE(a.finish(sink_a) == status::ok);
        const auto* rows = reinterpret_cast<const candidate(*)[cap]>(lists.data());
        REQUIRE(b.push_frame_candidates(rows, counts.data(), full.data(), lines, frame_drops, sink_b) == status::ok);
        REQUIRE(b.finish(sink_b) == status::ok);
        a.set_choice_hook(nullptr, nullptr);
        b.set_choice_hook(nullptr, nullptr);
        CAPTURE(trial);
        CAPTURE(static_cast<int>(policy));
        REQUIRE(by_line.lines == by_frame.lines);
        for (std::size_t k = 0; k < by_line.points.size(); ++k)
          REQUIRE(same_point(by_line.points[k], by_frame.points[k]));
        CHECK(by_line.hooked == by_frame.hooked);
        const extraction_stats& sa = a.stats();
        const extraction_stats& sb = b.stats();
        CHECK(sa.lines == sb.lines);
        CHECK(sa.candidates == sb.candidates);
        CHECK(sa.lines_with_overflow == sb.lines_with_overflow);
        CHECK(sa.candidate_drops.regions_too_wide == sb.candidate_drops.regions_too_wide);
        CHECK(sa.candidate_drops.regions_flat == sb.candidate_drops.regions_flat);
        CHECK(sa.candidate_drops.dropped_full == sb.candidate_drops.dropped_full);
        CHECK(sa.candidate_drops.two_fitted == sb.candidate_drops.two_fitted);
        CHECK(sa.candidate_drops.two_resolved == sb.candidate_drops.two_resolved);
        CHECK(sa.chosen_points == sb.chosen_points);
        CHECK(sa.measured_points == sb.measured_points);
        CHECK(sa.empty_lines == sb.empty_lines);
        CHECK(sa.two_fitted_regions == sb.two_fitted_regions);
        CHECK(sa.two_resolved_regions == sb.two_resolved_regions);
        CHECK(sa.screening.discarded_points == sb.screening.discarded_points);
        CHECK(sa.screening.discarded_runs == sb.screening.discarded_runs);
        CHECK(sa.screening.interpolated_points == sb.screening.interpolated_points);
        ++compared;
      }
    }
  }
  CHECK(compared == 60 * 7 * 2);
  // Errors: only as a frame's whole input, counts within MaxCandidates.
  static stripe_extractor<std::uint8_t, cap> e;
  const candidate none[1][cap] = {};
  const std::uint8_t too_many[1] = {cap + 1};
  const std::uint16_t no_drops[1] = {0};
  auto nothing = [](std::int32_t, const stripe_point&) {};
  CHECK(e.push_frame_candidates(none, too_many, no_drops, 1, candidate_counts{}, nothing) == status::out_of_order);
  REQUIRE(e.begin(1, 8) == status::ok);
  CHECK(e.push_frame_candidates(none, too_many, no_drops, 1, candidate_counts{}, nothing) == status::invalid_argument);
  CHECK(e.push_frame_candidates(nullptr, too_many, no_drops, 1, candidate_counts{}, nothing) ==
        status::invalid_argument);
  CHECK(e.push_candidates(nullptr, 0, candidate_counts{}, nothing) == status::ok);
  CHECK(e.push_frame_candidates(none, too_many, no_drops, 1, candidate_counts{}, nothing) == status::out_of_order);
}
