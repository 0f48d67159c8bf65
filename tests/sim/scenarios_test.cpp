#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>

#include "ridgeline/sim/scenarios.hpp"
#include "sim_test_support.hpp"

using ridgeline::status;
using ridgeline::sim::all_scenarios;
using ridgeline::sim::make_scenario;
using ridgeline::sim::scenario_id;
using ridgeline::sim::stripe_scenario;
using sim_test::owned_frame;

TEST_SUITE_BEGIN("sim");

namespace {
// make_scenario is usable in constant expressions.
constexpr stripe_scenario k_bit12 = make_scenario(scenario_id::bit12, 640, 480);
static_assert(k_bit12.bit_depth == 12 && k_bit12.peak_dn == 3200.0 && k_bit12.noise_sigma_dn == 32.0 &&
                  k_bit12.background_dn == 160.0,
              "bit12 is clean at 12 bits");
constexpr stripe_scenario k_long = make_scenario(scenario_id::dropouts_long, 640, 480);
static_assert(k_long.dropouts[0].row_count >= 25 && k_long.dropouts[1].row_count >= 25,
              "dropouts_long has two gaps of 25 rows or more");
static_assert(make_scenario(scenario_id::clean, 640, 480).amplitude_px == 30.0, "30 px sine");
static_assert(make_scenario(scenario_id::clean, 64, 48).amplitude_px == 0.0, "narrow: straight");
}  // namespace

TEST_CASE("sim scenarios: names are unique and stable") {
  for (std::size_t i = 0; i < all_scenarios.size(); ++i) {
    CHECK(static_cast<std::size_t>(all_scenarios[i]) == i);
    CHECK(std::strcmp(to_string(all_scenarios[i]), "unknown") != 0);
    for (std::size_t j = 0; j < i; ++j)
      CHECK(std::strcmp(to_string(all_scenarios[i]), to_string(all_scenarios[j])) != 0);
  }
  CHECK(std::strcmp(to_string(scenario_id::reflection55), "reflection55") == 0);
  CHECK(std::strcmp(to_string(static_cast<scenario_id>(200)), "unknown") == 0);
}

TEST_CASE("sim scenarios: the presets have their documented parameters") {
  const stripe_scenario clean = make_scenario(scenario_id::clean, 640, 480);
  CHECK(clean.peak_dn == 200.0);
  CHECK(clean.sigma_px == 2.0);
  CHECK(clean.background_dn == 10.0);
  CHECK(clean.noise_sigma_dn == 2.0);
  CHECK(clean.bit_depth == 8);
  CHECK(clean.period_rows == 400.0);
  CHECK(make_scenario(scenario_id::noisy, 640, 480).noise_sigma_dn == 8.0);
  CHECK(make_scenario(scenario_id::speckle, 640, 480).speckle_contrast == 0.15);
  const stripe_scenario r = make_scenario(scenario_id::reflection55, 640, 480);
  CHECK(r.reflection_ratio == 0.55);
  CHECK(r.reflection_offset_px == 12.0);
  CHECK(r.noise_sigma_dn == 2.0);
  const stripe_scenario hg = make_scenario(scenario_id::halo_glints, 640, 480);
  CHECK(hg.halo_ratio > 0.0);
  CHECK(hg.glint_count > 0);
  CHECK(make_scenario(scenario_id::saturated, 640, 480).peak_dn == 2.5 * 255.0);
  const stripe_scenario ds = make_scenario(scenario_id::dropouts_short, 640, 480);
  CHECK(ds.random_dropout_count >= 3);
  CHECK(ds.random_dropout_min_rows == 1);
  CHECK(ds.random_dropout_max_rows == 4);
  // The default-constructed scenario is the clean one on 640 x 480.
  const stripe_scenario d{};
  CHECK(d.peak_dn == clean.peak_dn);
  CHECK(d.centre_px == clean.centre_px);
  CHECK(d.amplitude_px == clean.amplitude_px);
}

TEST_CASE("sim scenarios: every preset is valid and stays inside frames of many sizes") {
  const int sizes[][2] = {{640, 480}, {2048, 2048}, {1280, 64}, {120, 100}, {64, 48}};
  for (scenario_id id : all_scenarios) {
    for (const auto& wh : sizes) {
      CAPTURE(ridgeline::sim::to_string(id));
      CAPTURE(wh[0]);
      CAPTURE(wh[1]);
      const stripe_scenario s = make_scenario(id, wh[0], wh[1]);
      REQUIRE(ridgeline::sim::validate(s) == status::ok);
      // Stripe, reflection and halo within the frame on every row.
      for (int y = 0; y < s.height_px; ++y) {
        const double x0 = ridgeline::sim::stripe_centre_px(s, y);
        REQUIRE(x0 - 4.0 * s.sigma_px >= 0.0);
        REQUIRE(x0 + 4.0 * s.sigma_px <= s.width_px - 1.0);
        if (s.reflection_ratio > 0.0) REQUIRE(x0 + s.reflection_offset_px + 4.0 * s.reflection_sigma_px <= s.width_px - 1.0);
      }
      if (wh[0] * wh[1] > 640 * 480) continue;  // rendering checked on the smaller frames
      int present = 0;
      if (s.bit_depth == 8) {
        owned_frame<std::uint8_t> f(s);
        REQUIRE(f.render(s, 17u) == status::ok);
        for (const auto& t : f.truth) present += t.present;
      } else {
        owned_frame<std::uint16_t> f(s);
        REQUIRE(f.render(s, 17u) == status::ok);
        for (const auto& t : f.truth) present += t.present;
      }
      const bool gaps = id == scenario_id::dropouts_short || id == scenario_id::dropouts_long;
      if (gaps) {
        CHECK(present < s.height_px);
        CHECK(present > s.height_px / 2);
      } else {
        CHECK(present == s.height_px);
      }
    }
  }
}

TEST_CASE("sim scenarios: saturated clips about 5 px per row") {
  stripe_scenario s = make_scenario(scenario_id::saturated, 640, 480);
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 1u) == status::ok);
  double clipped = 0.0;
  for (std::int32_t y = 0; y < s.height_px; ++y)
    for (std::int32_t x = 0; x < s.width_px; ++x) clipped += f.at(x, y) == 255;
  CHECK(clipped / s.height_px == doctest::Approx(5.5).epsilon(0.1));
}

TEST_SUITE_END();
