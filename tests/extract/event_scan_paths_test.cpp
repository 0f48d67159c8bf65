// Every path of the line scan (detail::scan_events: scalar, sse2 / neon, avx2, avx512) that can
// run here gives the scalar definition's events, and the extractors give the same points, stats
// and candidates on every path. Paths this CPU or build lacks are skipped and named.
#include <doctest/doctest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/scenarios.hpp"

namespace ridgeline_test_scan_path {

using namespace ridgeline;
using detail::scan_path;

constexpr scan_path all_paths[] = {scan_path::scalar, scan_path::sse2, scan_path::neon, scan_path::avx2,
                                   scan_path::avx512};

// The paths that run here, named once in the log (the skipped ones too).
std::vector<scan_path> runnable_paths() {
  std::vector<scan_path> out;
  std::string ran = "scan paths run:", skipped = "scan paths skipped (not on this CPU/build):";
  for (scan_path p : all_paths) {
    if (detail::scan_path_available(p)) {
      out.push_back(p);
      ran += std::string(" ") + detail::scan_path_name(p);
    } else {
      skipped += std::string(" ") + detail::scan_path_name(p);
    }
  }
  static bool said = false;
  if (!said) {
    said = true;
    MESSAGE(doctest::String(ran.c_str()));
    MESSAGE(doctest::String(skipped.c_str()));
    MESSAGE(doctest::String((std::string("scan path by default: ") +
                             detail::scan_path_name(detail::active_scan_path())).c_str()));
  }
  return out;
}

// Restores the default path when a test ends.
struct path_guard {
  scan_path saved = detail::active_scan_path();
  ~path_guard() { (void)detail::set_scan_path(saved); }
};

// The events of samples 0 .. count-1 by the definition (+1 rising, -1 falling, 0 none).
template <typename Pixel>
std::vector<int> expected_events(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw) {
  std::vector<int> e(static_cast<std::size_t>(count > 0 ? count : 0), 0);
  for (std::int32_t j = 0; j < count; ++j) {
    const std::int32_t d = static_cast<std::int32_t>(hi[j]) - static_cast<std::int32_t>(lo[j]);
    e[static_cast<std::size_t>(j)] = d >= kw ? 1 : (d <= -kw ? -1 : 0);
  }
  return e;
}

// The events scan_events reports on path p, checking that words come in increasing x.
template <typename Pixel>
std::vector<int> scanned_events(scan_path p, const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t kw,
                                bool& ordered) {
  std::vector<int> e(static_cast<std::size_t>(count > 0 ? count : 0), 0);
  std::int32_t last = -1;
  ordered = true;
  detail::scan_events(p, hi, lo, count, kw, [&](std::int32_t j, auto rising, auto falling) {
    using mask = decltype(rising);
    if ((rising & falling) != 0) ordered = false;
    for (int k = 0; k < static_cast<int>(8 * sizeof(mask)); ++k) {
      const bool r = (rising >> k) & 1u, f = (falling >> k) & 1u;
      if (!r && !f) continue;
      const std::int32_t x = j + k;
      if (x <= last || x >= count) {
        ordered = false;
        continue;
      }
      last = x;
      e[static_cast<std::size_t>(x)] = r ? 1 : -1;
    }
  });
  return e;
}

template <typename Pixel>
void check_scan(std::mt19937& rng, const std::vector<scan_path>& paths, std::int32_t count, std::int32_t kw,
                int spread, int trial) {
  constexpr int top = static_cast<int>((1u << (8 * sizeof(Pixel))) - 1u);
  std::vector<Pixel> a(static_cast<std::size_t>(count) + 1), b(static_cast<std::size_t>(count) + 1);
  for (std::int32_t i = 0; i < count; ++i) {
    // Mostly near-equal pairs, some at the ends of the range, some far apart.
    const int mode = static_cast<int>(rng() % 8);
    const int base = mode == 0 ? top - static_cast<int>(rng() % 3) : (mode == 1 ? static_cast<int>(rng() % 3)
                                                                                : static_cast<int>(rng() % (top + 1)));
    int other = base + static_cast<int>(rng() % static_cast<unsigned>(2 * spread + 1)) - spread;
    if (mode == 2) other = top - base;
    a[static_cast<std::size_t>(i)] = static_cast<Pixel>(base);
    b[static_cast<std::size_t>(i)] = static_cast<Pixel>(other < 0 ? 0 : (other > top ? top : other));
  }
  const std::vector<int> want = expected_events(a.data(), b.data(), count, kw);
  for (scan_path p : paths) {
    bool ordered = false;
    const std::vector<int> got = scanned_events(p, a.data(), b.data(), count, kw, ordered);
    INFO("path " << detail::scan_path_name(p) << " count " << count << " kw " << kw << " trial " << trial
                 << " pixel bits " << 8 * sizeof(Pixel));
    REQUIRE(ordered);
    REQUIRE(got == want);
  }
}

TEST_CASE("scan paths: every path reports the scalar definition's events, in x order") {
  const std::vector<scan_path> paths = runnable_paths();
  std::mt19937 rng(17);
  const std::int32_t lengths[] = {0, 1, 2, 5, 15, 16, 17, 31, 32, 33, 47, 63, 64, 65, 95, 127, 128, 129, 130,
                                  191, 255, 256, 257, 639, 640, 2047, 4095, 4096, 4097, 4223, 8193};
  const std::int32_t kw8[] = {1, 2, 127, 128, 200, 253, 254, 255};
  const std::int32_t kw16[] = {1, 2, 255, 256, 4095, 32767, 32768, 65533, 65534, 65535};
  int trial = 0;
  for (std::int32_t n : lengths) {
    for (std::int32_t kw : kw8) check_scan<std::uint8_t>(rng, paths, n, kw, kw + 2 > 255 ? 255 : kw + 2, trial++);
    for (std::int32_t kw : kw16) check_scan<std::uint16_t>(rng, paths, n, kw, kw + 2 > 65535 ? 65535 : kw + 2, trial++);
  }
  // Random lengths and thresholds, sparse and dense events.
  for (int t = 0; t < 300; ++t) {
    const std::int32_t n = static_cast<std::int32_t>(rng() % 300);
    const std::int32_t k8 = 1 + static_cast<std::int32_t>(rng() % 255);
    const std::int32_t k16 = 1 + static_cast<std::int32_t>(rng() % 65535);
    check_scan<std::uint8_t>(rng, paths, n, k8, 1 + static_cast<int>(rng() % 255), trial++);
    check_scan<std::uint16_t>(rng, paths, n, k16, 1 + static_cast<int>(rng() % 65535), trial++);
  }
}

TEST_CASE("scan paths: set_scan_path refuses a path that cannot run and keeps the one in use") {
  path_guard guard;
  for (scan_path p : all_paths) {
    const scan_path before = detail::active_scan_path();
    const bool ok = detail::set_scan_path(p);
    CHECK(ok == detail::scan_path_available(p));
    CHECK(detail::active_scan_path() == (ok ? p : before));
  }
}

// Everything a frame gives: points, stats, and every candidate (extract_all).
struct frame_result {
  std::vector<stripe_point> points;
  std::vector<std::pair<std::int32_t, stripe_point>> all;
  extraction_stats stats{};
  extraction_stats all_stats{};
};

bool same(const stripe_point& a, const stripe_point& b) {
  return a.x.q8 == b.x.q8 && a.peak == b.peak && a.width_px == b.width_px && a.source == b.source &&
         a.second_x.q8 == b.second_x.q8 && a.amplitude_dn == b.amplitude_dn &&
         a.second_amplitude_dn == b.second_amplitude_dn;
}
bool same(const candidate_counts& a, const candidate_counts& b) {
  return a.regions_too_wide == b.regions_too_wide && a.regions_flat == b.regions_flat &&
         a.dropped_full == b.dropped_full && a.two_fitted == b.two_fitted && a.two_resolved == b.two_resolved;
}
bool same(const extraction_stats& a, const extraction_stats& b) {
  return a.lines == b.lines && a.candidates == b.candidates && a.lines_with_overflow == b.lines_with_overflow &&
         same(a.candidate_drops, b.candidate_drops) && a.chosen_points == b.chosen_points &&
         a.screening.discarded_points == b.screening.discarded_points &&
         a.screening.discarded_runs == b.screening.discarded_runs &&
         a.screening.interpolated_points == b.screening.interpolated_points && a.measured_points == b.measured_points &&
         a.empty_lines == b.empty_lines && a.two_fitted_regions == b.two_fitted_regions &&
         a.two_resolved_regions == b.two_resolved_regions;
}

template <typename Pixel>
frame_result extract(frame_extractor<Pixel, 2048>& fx, image_view<Pixel> view) {
  frame_result r;
  r.points.resize(static_cast<std::size_t>(view.height_px()));
  REQUIRE(fx.extract(view, r.points.data(), r.points.size()) == status::ok);
  r.stats = fx.stats();
  REQUIRE(fx.extract_all(view, [&](std::int32_t line, const stripe_point& p) { r.all.emplace_back(line, p); }) ==
          status::ok);
  r.all_stats = fx.stats();
  return r;
}

template <typename Pixel>
void check_frame(const std::vector<scan_path>& paths, frame_extractor<Pixel, 2048>& fx, image_view<Pixel> view,
                 const char* what) {
  path_guard guard;
  REQUIRE(detail::set_scan_path(scan_path::scalar));
  const frame_result want = extract(fx, view);
  for (scan_path p : paths) {
    REQUIRE(detail::set_scan_path(p));
    const frame_result got = extract(fx, view);
    INFO(what << " " << view.width_px() << "x" << view.height_px() << " path " << detail::scan_path_name(p));
    REQUIRE(got.points.size() == want.points.size());
    for (std::size_t i = 0; i < want.points.size(); ++i) REQUIRE(same(got.points[i], want.points[i]));
    REQUIRE(got.all.size() == want.all.size());
    for (std::size_t i = 0; i < want.all.size(); ++i) {
      REQUIRE(got.all[i].first == want.all[i].first);
      REQUIRE(same(got.all[i].second, want.all[i].second));
    }
    REQUIRE(same(got.stats, want.stats));
    REQUIRE(same(got.all_stats, want.all_stats));
  }
}

template <typename Pixel>
void check_frames(int bits) {
  const std::vector<scan_path> paths = runnable_paths();
  static frame_extractor<Pixel, 2048> fx;
  extractor_config cfg;
  if (bits > 8) cfg.gradient_threshold_dn = 12 * 16;
  REQUIRE(fx.configure(cfg) == status::ok);
  std::mt19937 rng(static_cast<unsigned>(bits));
  const int widths[] = {1, 5, 17, 33, 63, 65, 129, 640, 2047};
  const int top = (1 << bits) - 1;
  for (int w : widths) {
    const int h = w >= 640 ? 24 : 40;
    std::vector<Pixel> img(static_cast<std::size_t>(w) * h);
    // Random frames: noise with bright blobs, every line holding events of both signs.
    for (Pixel& v : img) v = static_cast<Pixel>(rng() % static_cast<unsigned>(top / 8 + 1));
    for (int y = 0; y < h; ++y)
      for (int s = 0; s < 1 + w / 40; ++s) {
        const int c = static_cast<int>(rng() % static_cast<unsigned>(w));
        const int amp = top / 4 + static_cast<int>(rng() % static_cast<unsigned>(top - top / 4 + 1));
        for (int dx = -3; dx <= 3; ++dx) {
          const int x = c + dx;
          if (x < 0 || x >= w) continue;
          const int v = amp * (4 - (dx < 0 ? -dx : dx)) / 4;
          Pixel& p = img[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)];
          if (v > p) p = static_cast<Pixel>(v);
        }
      }
    check_frame(paths, fx, image_view<Pixel>{img.data(), w, h, w, bits}, "random");
    // The simulator's scenarios (the 12-bit one in 16-bit frames only).
    if (bits == 16) continue;
    for (sim::scenario_id id : sim::all_scenarios) {
      const sim::stripe_scenario sc = sim::make_scenario(id, w, h);
      if ((sc.bit_depth > 8) != (sizeof(Pixel) > 1)) continue;
      std::vector<sim::truth_row> truth(static_cast<std::size_t>(h));
      mutable_image_view<Pixel> mv{img.data(), w, h, w, sc.bit_depth};
      REQUIRE(sim::render_stripe_frame(sc, 5, mv, truth.data(), truth.size()) == status::ok);
      extractor_config c = cfg;
      c.gradient_threshold_dn = sc.bit_depth > 8 ? 12 * 16 : 12;
      REQUIRE(fx.configure(c) == status::ok);
      check_frame(paths, fx, mv.view(), sim::to_string(id));
    }
    REQUIRE(fx.configure(cfg) == status::ok);
  }
}

TEST_CASE("scan paths: frame_extractor gives the same points, stats and candidates on every path, 8-bit") {
  check_frames<std::uint8_t>(8);
}

TEST_CASE("scan paths: frame_extractor gives the same points, stats and candidates on every path, 16-bit") {
  check_frames<std::uint16_t>(12);
  check_frames<std::uint16_t>(16);
}

}  // namespace ridgeline_test_scan_path
