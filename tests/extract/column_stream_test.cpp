#include <doctest/doctest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {
// Renders a scenario with its stripe across rows, transposes it so the stripe crosses the
// columns, and compares the streamed points with frame_extractor's axis cols, point for point.
// With threshold_mode::automatic the stream takes the frame twice: the first time it measures
// it (and must measure what frame_extractor measured), the second time it uses that K, which is
// the K frame_extractor extracts the frame with.
template <typename Pixel>
void check_equal(sim::stripe_scenario sc, extractor_config cfg, unsigned seed, const char* name);
template <typename Pixel>
void compare_stream(image_view<Pixel> tv, extractor_config cfg, const char* name, bool sparse = false);

template <typename Pixel>
void check_equal(sim::scenario_id id, int rows_w, int rows_h, extractor_config cfg, unsigned seed) {
  check_equal<Pixel>(sim::make_scenario(id, rows_w, rows_h), cfg, seed, sim::to_string(id));
}

template <typename Pixel>
void check_equal(sim::stripe_scenario sc, extractor_config cfg, unsigned seed, const char* name) {
  const int rows_w = sc.width_px, rows_h = sc.height_px;
  std::vector<Pixel> a(static_cast<std::size_t>(rows_w * rows_h)), t(a.size());
  std::vector<sim::truth_row> truth(static_cast<std::size_t>(rows_h));
  mutable_image_view<Pixel> mv{a.data(), rows_w, rows_h, rows_w, sc.bit_depth};
  REQUIRE(sim::render_stripe_frame(sc, seed, mv, truth.data(), truth.size()) == status::ok);
  // Transposed: width rows_h (columns = the original rows), height rows_w.
  mutable_image_view<Pixel> tv{t.data(), rows_h, rows_w, rows_h, sc.bit_depth};
  REQUIRE(sim::transpose(mv.view(), tv) == status::ok);

  compare_stream(tv.view(), cfg, name);
}

// The stream against frame_extractor's axis cols on frame tv (columns: the lines), point for
// point, stats and (automatic) the measured threshold; most columns must have a point unless
// `sparse`.
template <typename Pixel>
void compare_stream(image_view<Pixel> tv, extractor_config cfg, const char* name, bool sparse) {
  const int rows_h = tv.width_px(), rows_w = tv.height_px();
  const int bit_depth = tv.bit_depth();
  cfg.axis = stripe_axis::cols;
  static frame_extractor<Pixel, 1024, 4> whole;
  REQUIRE(whole.configure(cfg) == status::ok);
  whole.reset_width();
  std::vector<stripe_point> expected(static_cast<std::size_t>(rows_h));
  REQUIRE(whole.extract(tv, expected.data(), expected.size()) == status::ok);

  static column_stream_extractor<Pixel, 1024, 4, 32> cs;
  REQUIRE(cs.configure(cfg) == status::ok);
  const bool automatic = cfg.k_mode == threshold_mode::automatic;
  if (automatic) {
    REQUIRE(cs.begin(rows_h, bit_depth) == status::ok);
    CHECK(cs.gradient_threshold_dn() == cfg.gradient_threshold_dn);  // a first frame
    for (int y = 0; y < rows_w; ++y) REQUIRE(cs.push_row(tv.row(y)) == status::ok);
    REQUIRE(cs.finish([](std::int32_t, const stripe_point&) {}) == status::ok);
    CHECK(cs.measured_threshold().samples == whole.measured_threshold().samples);
    CHECK(cs.measured_threshold().noise_q8 == whole.measured_threshold().noise_q8);
    CHECK(cs.measured_threshold().contrast_q8 == whole.measured_threshold().contrast_q8);
    CHECK(cs.measured_threshold().gradient_threshold_dn == whole.measured_threshold().gradient_threshold_dn);
  }
  // Both from the default stripe width (centre_estimator::two: the stream has seen the frame
  // once more in automatic mode, and both would carry the width over from the calls before).
  cs.reset_width();
  REQUIRE(cs.begin(rows_h, bit_depth) == status::ok);
  CHECK(cs.gradient_threshold_dn() == whole.gradient_threshold_dn());
  for (int y = 0; y < rows_w; ++y) REQUIRE(cs.push_row(tv.row(y)) == status::ok);
  std::vector<stripe_point> got;
  REQUIRE(cs.finish([&](std::int32_t col, const stripe_point& p) {
            REQUIRE(col == static_cast<int>(got.size()));
            got.push_back(p);
          }) == status::ok);
  REQUIRE(got.size() == expected.size());
  CAPTURE(name);
  int valid = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    CAPTURE(i);
    CHECK(got[i].x == expected[i].x);
    CHECK(got[i].source == expected[i].source);
    CHECK(got[i].peak == expected[i].peak);
    valid += got[i].valid();
  }
  if (!sparse) CHECK(valid > rows_h / 2);
  CHECK(cs.stats().candidates == whole.stats().candidates);
  CHECK(cs.stats().candidate_drops.dropped_full == whole.stats().candidate_drops.dropped_full);
  CHECK(cs.stats().candidate_drops.regions_too_wide == whole.stats().candidate_drops.regions_too_wide);
  CHECK(cs.stats().lines_with_overflow == whole.stats().lines_with_overflow);
  CHECK(cs.stats().candidate_drops.regions_flat == whole.stats().candidate_drops.regions_flat);
  CHECK(cs.stats().candidate_drops.two_fitted == whole.stats().candidate_drops.two_fitted);
  CHECK(cs.stats().candidate_drops.two_resolved == whole.stats().candidate_drops.two_resolved);
  CHECK(cs.stats().chosen_points == whole.stats().chosen_points);
  CHECK(cs.stats().measured_points == whole.stats().measured_points);
  CHECK(cs.stats().screening.discarded_points == whole.stats().screening.discarded_points);
  CHECK(cs.stats().screening.interpolated_points == whole.stats().screening.interpolated_points);
}

// A frame of `width` columns and `height` rows (already turned: the columns are the lines) of
// random blobs on noise: a blob per column now and then, of random height, width and place, so
// that regions start, fall, rise again before their widest span, end at the frame's edges, are
// too wide, and sit side by side in neighbouring columns (the wheel's every case), with levels
// up to full scale (clipped).
template <typename Pixel>
std::vector<Pixel> random_frame(sim::rng& r, int width, int height, int bits) {
  const std::int32_t full = (1 << bits) - 1;
  std::vector<Pixel> f(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  const std::int32_t noise = r.uniform_int(0, full / 40 + 1);
  const std::int32_t base = r.uniform_int(0, full / 8);
  for (auto& v : f) v = static_cast<Pixel>(base + r.uniform_int(0, noise));
  const int blobs = width * height / r.uniform_int(20, 200);
  for (int i = 0; i < blobs; ++i) {
    const int c = r.uniform_int(0, width - 1);
    const int y0 = r.uniform_int(-3, height - 1);
    const int len = r.uniform_int(1, 30);
    const std::int32_t amp = r.uniform_int(full / 16, full);
    for (int k = 0; k < len; ++k) {
      const int y = y0 + k;
      if (y < 0 || y >= height) continue;
      // A peaked blob, sometimes with a dip (a rise after a fall within one span).
      const int dist = k < len - 1 - k ? k : len - 1 - k;
      std::int32_t v = base + amp * (dist + 1) / (len / 2 + 1);
      if (len > 8 && k == len / 2) v = base;
      Pixel& p = f[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(c)];
      p = static_cast<Pixel>(v > full ? full : (v > p ? v : p));
    }
  }
  return f;
}

template <typename Pixel>
void check_random_frames(int bits, unsigned seed, int frames = 24) {
  sim::rng r(seed);
  for (int i = 0; i < frames; ++i) {
    const int width = r.uniform_int(1, 3) == 1 ? r.uniform_int(1, 40) : r.uniform_int(41, 300);
    const int height = r.uniform_int(8, 160);
    const std::vector<Pixel> f = random_frame<Pixel>(r, width, height, bits);
    const image_view<Pixel> v{f.data(), width, height, width, bits};
    extractor_config c = bits > 8 ? default_config_for_bit_depth(bits) : extractor_config{};
    c.mean_filter_width_px = 1 + 2 * r.uniform_int(0, 3);
    c.max_region_width_px = r.uniform_int(2, 20);
    c.gradient_threshold_dn = r.uniform_int(1, bits > 8 ? 200 : 40);
    c.k_mode = i % 3 == 2 ? threshold_mode::automatic : threshold_mode::fixed;
    c.noise_sample_step = r.uniform_int(1, 17);
    c.policy = i % 4 == 1 ? spot_policy::strongest : (i % 4 == 3 ? spot_policy::nearest : spot_policy::best);
    const centre_estimator centres[] = {centre_estimator::cog, centre_estimator::peak, centre_estimator::two,
                                        centre_estimator::robust};
    c.centre = centres[i % 4];
    if (c.centre == centre_estimator::robust && c.max_region_width_px > 12) c.max_region_width_px = 12;  // its ring margin
    CAPTURE(i);
    CAPTURE(width);
    CAPTURE(height);
    CAPTURE(std::string(to_string(c.centre)));
    compare_stream(v, c, "random", true);
  }
}
}  // namespace

TEST_CASE("column stream: equals the whole-frame column extractor on random frames") {
  // Random widths (narrower than a block, odd, several words), filters, widest regions, K
  // (fixed and automatic), policies and estimators, 8 and 12-bit.
  check_random_frames<std::uint8_t>(8, 17);
  check_random_frames<std::uint16_t>(12, 18);
  check_random_frames<std::uint16_t>(16, 19);
}

TEST_CASE("column stream: equals the whole-frame column extractor on every scan path") {
  // The row's block test runs on the line scan's path in use (detail::scan_events): each path
  // this build and CPU can run, against frame_extractor on the same path.
  const detail::scan_path saved = detail::active_scan_path();
  for (detail::scan_path p : {detail::scan_path::scalar, detail::scan_path::sse2, detail::scan_path::neon,
                              detail::scan_path::avx2, detail::scan_path::avx512}) {
    if (!detail::set_scan_path(p)) continue;
    CAPTURE(std::string(detail::scan_path_name(p)));
    check_random_frames<std::uint8_t>(8, 23, 12);
    check_random_frames<std::uint16_t>(12, 24, 12);
  }
  REQUIRE(detail::set_scan_path(saved));
}

TEST_CASE("column stream: equals the whole-frame column extractor on every scenario") {
  for (sim::scenario_id id : sim::all_scenarios) {
    if (id == sim::scenario_id::bit12) check_equal<std::uint16_t>(id, 200, 150, default_config_for_bit_depth(12), 9);
    else check_equal<std::uint8_t>(id, 200, 150, extractor_config{}, 9);
  }
}

TEST_CASE("column stream: equals the whole-frame column extractor for every centre estimator") {
  // Both centre their regions in detail::region_centre, the stream from a window of the region
  // and one pixel each side: the estimators must read nothing beyond it.
  for (centre_estimator e : {centre_estimator::cog, centre_estimator::peak, centre_estimator::two,
                             centre_estimator::robust}) {
    CAPTURE(std::string(to_string(e)));
    for (sim::scenario_id id : sim::all_scenarios) {
      extractor_config c = id == sim::scenario_id::bit12 ? default_config_for_bit_depth(12) : extractor_config{};
      c.centre = e;
      if (id == sim::scenario_id::bit12) check_equal<std::uint16_t>(id, 200, 150, c, 10);
      else check_equal<std::uint8_t>(id, 200, 150, c, 10);
      c.weight = centroid_weight::linear;  // the peak fit's speckle weights
      // (+- 3 px lies wholly inside a stripe clipped over more than 7 px: no point; not tested here)
      c.centroid_half_window_px = id == sim::scenario_id::saturated ? 0 : 3;
      if (id == sim::scenario_id::bit12) check_equal<std::uint16_t>(id, 200, 150, c, 11);
      else check_equal<std::uint8_t>(id, 200, 150, c, 11);
    }
  }
}

TEST_CASE("column stream: other filters, policies and odd widths") {
  extractor_config c;
  for (int w : {1, 3, 7}) {
    c.mean_filter_width_px = w;
    check_equal<std::uint8_t>(sim::scenario_id::noisy, 160, 101, c, 3);  // 101 columns: a partial block
    check_equal<std::uint8_t>(sim::scenario_id::halo_glints, 160, 13, c, 4);  // narrower than a block
  }
  c = extractor_config{};
  c.policy = spot_policy::strongest;
  check_equal<std::uint8_t>(sim::scenario_id::reflection55, 180, 90, c, 5);
  c.policy = spot_policy::best;
  c.weight = centroid_weight::linear;
  c.max_region_width_px = 12;
  check_equal<std::uint8_t>(sim::scenario_id::speckle, 180, 90, c, 6);
  // The centre of gravity over the brightest pixel +- 2 px (it was ignored by the stream before
  // both extractors centred their regions in one place, detail::region_centre).
  c = extractor_config{};
  c.centroid_half_window_px = 2;
  check_equal<std::uint8_t>(sim::scenario_id::reflection55, 180, 90, c, 7);
  check_equal<std::uint8_t>(sim::scenario_id::noisy, 160, 101, c, 8);
}

TEST_CASE("column stream: equals the whole-frame column extractor with the automatic threshold") {
  extractor_config c;
  c.k_mode = threshold_mode::automatic;
  for (sim::scenario_id id : sim::all_scenarios) {
    if (id == sim::scenario_id::bit12) {
      extractor_config c12 = default_config_for_bit_depth(12);
      c12.k_mode = threshold_mode::automatic;
      check_equal<std::uint16_t>(id, 200, 150, c12, 11);
    } else {
      check_equal<std::uint8_t>(id, 200, 150, c, 11);
    }
  }
  // Dim, thin stripes (K near k_min), other filters, sampling steps and odd widths.
  sim::rng r(99);
  for (int i = 0; i < 8; ++i) {
    const int w = 200 + 40 * (i % 3), h = 101 + 20 * i;  // 101 columns: a partial block
    sim::stripe_scenario sc = sim::make_dim_thin_scenario(w, h, r.uniform(20.0, 48.0), r.uniform(1.0, 2.0),
                                                          r.uniform(0.5, 1.5), r.uniform(2.0, 12.0));
    c.mean_filter_width_px = 1 + 2 * (i % 3);  // 7 px: K >= k_min = 3 is a 21 DN step, above these stripes
    c.noise_sample_step = 1 + (i * 3) % 7;
    c.k_contrast_permille = i % 2 == 0 ? 240 : 0;
    CAPTURE(i);
    check_equal<std::uint8_t>(sc, c, 100u + static_cast<unsigned>(i), "dim_thin");
  }
}

TEST_CASE("column stream: errors are values") {
  static column_stream_extractor<std::uint8_t, 64, 4, 16> cs;
  extractor_config c;
  c.max_region_width_px = 20;  // 20 + 1 + 3 > 16 rows of ring
  CHECK(cs.configure(c) == status::invalid_argument);
  c.max_region_width_px = 10;
  CHECK(cs.configure(c) == status::ok);
  std::uint8_t row[65] = {};
  CHECK(cs.push_row(line_view<std::uint8_t>{row, 64}) == status::out_of_order);
  CHECK(cs.begin(65, 8) == status::too_large);
  CHECK(cs.begin(64, 9) == status::invalid_argument);
  REQUIRE(cs.begin(64, 8) == status::ok);
  CHECK(cs.push_row(line_view<std::uint8_t>{row, 63}) == status::invalid_argument);
  CHECK(cs.push_row(line_view<std::uint8_t>{row, 64}) == status::ok);
  int lines = 0;
  CHECK(cs.finish([&](std::int32_t, const stripe_point&) { ++lines; }) == status::ok);
  CHECK(lines == 64);
  CHECK(cs.finish([&](std::int32_t, const stripe_point&) {}) == status::out_of_order);
}

// seed_threshold: the K a first frame takes in automatic mode, measured elsewhere; the frame
// then measures itself for the next one, and configure() forgets both.
TEST_CASE("column stream: a seeded threshold starts the automatic mode") {
  static column_stream_extractor<std::uint8_t, 64, 4, 32> cs;
  extractor_config c;
  c.k_mode = threshold_mode::automatic;
  c.noise_sample_step = 1;  // enough samples in 64 x 40 pixels
  REQUIRE(cs.configure(c) == status::ok);
  CHECK_FALSE(cs.has_next_threshold(8));
  CHECK(cs.seed_threshold(0, 8) == status::invalid_argument);
  CHECK(cs.seed_threshold(65536, 8) == status::invalid_argument);
  CHECK(cs.seed_threshold(9, 9) == status::invalid_argument);  // 8-bit pixels
  CHECK(cs.seed_threshold(9, 0) == status::invalid_argument);
  CHECK_FALSE(cs.has_next_threshold(8));
  REQUIRE(cs.seed_threshold(7, 6) == status::ok);
  CHECK(cs.has_next_threshold(6));
  CHECK_FALSE(cs.has_next_threshold(8));  // a K measured at 6 bits is not one of 8-bit frames
  REQUIRE(cs.begin(64, 8) == status::ok);
  CHECK(cs.gradient_threshold_dn() == c.gradient_threshold_dn);
  REQUIRE(cs.finish([](std::int32_t, const stripe_point&) {}) == status::ok);
  REQUIRE(cs.seed_threshold(7, 8) == status::ok);
  REQUIRE(cs.begin(64, 8) == status::ok);
  CHECK(cs.gradient_threshold_dn() == 7);
  // Noise rows: the frame measures itself, and its K is the next frame's.
  std::uint8_t row[64];
  std::uint32_t v = 1;
  for (int y = 0; y < 40; ++y) {
    for (std::uint8_t& p : row) p = static_cast<std::uint8_t>((v = v * 1103515245u + 12345u) >> 27);
    REQUIRE(cs.push_row(line_view<std::uint8_t>{row, 64}) == status::ok);
  }
  REQUIRE(cs.finish([](std::int32_t, const stripe_point&) {}) == status::ok);
  REQUIRE(cs.measured_threshold().valid());
  CHECK(cs.has_next_threshold(8));
  REQUIRE(cs.begin(64, 8) == status::ok);
  CHECK(cs.gradient_threshold_dn() == cs.measured_threshold().gradient_threshold_dn);
  REQUIRE(cs.finish([](std::int32_t, const stripe_point&) {}) == status::ok);
  REQUIRE(cs.configure(c) == status::ok);
  CHECK_FALSE(cs.has_next_threshold(8));
}

TEST_CASE("column stream: the largest steps of every column (detail::track_steps) on every path equal the scalar form") {
  sim::rng r(31);
  const detail::scan_path saved = detail::active_scan_path();
  for (detail::scan_path p : {detail::scan_path::scalar, detail::scan_path::sse2, detail::scan_path::neon,
                              detail::scan_path::avx2, detail::scan_path::avx512}) {
    if (!detail::scan_path_available(p)) continue;
    CAPTURE(std::string(detail::scan_path_name(p)));
    for (int i = 0; i < 200; ++i) {
      const int n = r.uniform_int(0, 300);
      std::vector<std::uint8_t> a8(static_cast<std::size_t>(n) + 1), b8(a8.size()), p8(a8.size()), q8;
      std::vector<std::uint16_t> a16(a8.size()), b16(a8.size()), p16(a8.size()), q16;
      for (std::size_t k = 0; k < a8.size(); ++k) {
        a8[k] = static_cast<std::uint8_t>(r.uniform_int(0, 255));
        b8[k] = static_cast<std::uint8_t>(r.uniform_int(0, 255));
        p8[k] = static_cast<std::uint8_t>(r.uniform_int(0, 255));
        a16[k] = static_cast<std::uint16_t>(r.uniform_int(0, 65535));
        b16[k] = static_cast<std::uint16_t>(r.uniform_int(0, 65535));
        p16[k] = static_cast<std::uint16_t>(r.uniform_int(0, 65535));
      }
      q8 = p8;
      q16 = p16;
      detail::track_steps(p, p8.data(), a8.data(), b8.data(), n);
      detail::track_steps_scalar(q8.data(), a8.data(), b8.data(), n);
      detail::track_steps(p, p16.data(), a16.data(), b16.data(), n);
      detail::track_steps_scalar(q16.data(), a16.data(), b16.data(), n);
      CHECK(p8 == q8);  // the element past n untouched too
      CHECK(p16 == q16);
    }
  }
  CHECK(detail::active_scan_path() == saved);
}
