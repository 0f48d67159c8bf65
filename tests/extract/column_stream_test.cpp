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

  cfg.axis = stripe_axis::cols;
  static frame_extractor<Pixel, 1024, 4> whole;
  REQUIRE(whole.configure(cfg) == status::ok);
  std::vector<stripe_point> expected(static_cast<std::size_t>(rows_h));
  REQUIRE(whole.extract(tv.view(), expected.data(), expected.size()) == status::ok);

  static column_stream_extractor<Pixel, 1024, 4, 32> cs;
  REQUIRE(cs.configure(cfg) == status::ok);
  const bool automatic = cfg.k_mode == threshold_mode::automatic;
  if (automatic) {
    REQUIRE(cs.begin(rows_h, sc.bit_depth) == status::ok);
    CHECK(cs.gradient_threshold_dn() == cfg.gradient_threshold_dn);  // a first frame
    for (int y = 0; y < rows_w; ++y) REQUIRE(cs.push_row(tv.view().row(y)) == status::ok);
    REQUIRE(cs.finish([](std::int32_t, const stripe_point&) {}) == status::ok);
    CHECK(cs.measured_threshold().samples == whole.measured_threshold().samples);
    CHECK(cs.measured_threshold().noise_q8 == whole.measured_threshold().noise_q8);
    CHECK(cs.measured_threshold().contrast_q8 == whole.measured_threshold().contrast_q8);
    CHECK(cs.measured_threshold().gradient_threshold_dn == whole.measured_threshold().gradient_threshold_dn);
  }
  REQUIRE(cs.begin(rows_h, sc.bit_depth) == status::ok);
  CHECK(cs.gradient_threshold_dn() == whole.gradient_threshold_dn());
  for (int y = 0; y < rows_w; ++y) REQUIRE(cs.push_row(tv.view().row(y)) == status::ok);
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
  CHECK(valid > rows_h / 2);
  CHECK(cs.stats().candidates == whole.stats().candidates);
  CHECK(cs.stats().candidate_drops.dropped_full == whole.stats().candidate_drops.dropped_full);
  CHECK(cs.stats().candidate_drops.regions_too_wide == whole.stats().candidate_drops.regions_too_wide);
  CHECK(cs.stats().lines_with_overflow == whole.stats().lines_with_overflow);
}
}  // namespace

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
