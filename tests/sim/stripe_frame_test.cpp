#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/sim/scenarios.hpp"
#include "ridgeline/sim/stripe_frame.hpp"
#include "sim_test_support.hpp"

using ridgeline::mutable_image_view;
using ridgeline::status;
using ridgeline::sim::make_scenario;
using ridgeline::sim::render_stripe_frame;
using ridgeline::sim::scenario_id;
using ridgeline::sim::stripe_scenario;
using ridgeline::sim::truth_row;
using sim_test::owned_frame;

TEST_SUITE_BEGIN("sim");

namespace {

constexpr double sqrt_2pi = 2.5066282746310002;

// A 16-bit scenario with no noise and a large peak, so that rounding to integer DN is negligible.
stripe_scenario precise_scenario() {
  stripe_scenario s = make_scenario(scenario_id::clean, 320, 200);
  s.bit_depth = 16;
  s.peak_dn = 40000.0;
  s.background_dn = 1000.0;
  s.noise_sigma_dn = 0.0;
  return s;
}

stripe_scenario noiseless(scenario_id id, int w = 640, int h = 480) {
  stripe_scenario s = make_scenario(id, w, h);
  s.noise_sigma_dn = 0.0;
  return s;
}

}  // namespace

TEST_CASE("sim stripe_frame: pixel_gaussian matches numeric integration") {
  const double sigmas[] = {0.4, 1.0, 2.0, 3.7};
  for (double sigma : sigmas) {
    for (double d = -12.0; d <= 12.0; d += 0.37) {
      CHECK(ridgeline::sim::pixel_gaussian(d, 0.0, sigma) ==
            doctest::Approx(sim_test::simpson_pixel_gaussian(d, 0.0, sigma)).epsilon(1e-9));
    }
    double sum = 0.0;
    for (int x = -60; x <= 60; ++x) sum += ridgeline::sim::pixel_gaussian(x, 0.3, sigma);
    CHECK(sum == doctest::Approx(sigma * sqrt_2pi).epsilon(1e-12));
  }
}

TEST_CASE("sim stripe_frame: each pixel is the rounded pixel-integrated Gaussian plus background") {
  const stripe_scenario s = precise_scenario();
  owned_frame<std::uint16_t> f(s);
  REQUIRE(f.render(s, 1u) == status::ok);
  for (std::int32_t y = 0; y < s.height_px; y += 7) {
    const double x0 = f.truth[y].x_px;
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      const double model =
          s.background_dn + s.peak_dn * sim_test::simpson_pixel_gaussian(x, x0, s.sigma_px);
      REQUIRE(std::fabs(f.value(x, y) - model) <= 0.5 + 1e-6);
    }
  }
}

TEST_CASE("sim stripe_frame: a row sums to peak * sigma * sqrt(2 pi) plus background * width") {
  SUBCASE("16-bit, rounding negligible") {
    const stripe_scenario s = precise_scenario();
    owned_frame<std::uint16_t> f(s);
    REQUIRE(f.render(s, 3u) == status::ok);
    const double expected = s.peak_dn * s.sigma_px * sqrt_2pi + s.background_dn * s.width_px;
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      double sum = 0.0;
      for (std::int32_t x = 0; x < s.width_px; ++x) sum += f.value(x, y);
      REQUIRE(sum == doctest::Approx(expected).epsilon(2e-5));
    }
  }
  SUBCASE("8-bit clean, within rounding") {
    const stripe_scenario s = noiseless(scenario_id::clean);
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 3u) == status::ok);
    const double expected = s.peak_dn * s.sigma_px * sqrt_2pi + s.background_dn * s.width_px;
    double sum_abs_err = 0.0;
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      double sum = 0.0;
      int lit = 0;
      for (std::int32_t x = 0; x < s.width_px; ++x) {
        sum += f.value(x, y);
        if (f.value(x, y) != s.background_dn) ++lit;
      }
      REQUIRE(std::fabs(sum - expected) <= 0.5 * (lit + 2));  // each pixel rounds by <= 0.5
      sum_abs_err += std::fabs(sum - expected);
    }
    CHECK(sum_abs_err / s.height_px < 2.0);
  }
}

TEST_CASE("sim stripe_frame: noiseless centroid equals the truth centre") {
  SUBCASE("16-bit") {
    const stripe_scenario s = precise_scenario();
    owned_frame<std::uint16_t> f(s);
    REQUIRE(f.render(s, 5u) == status::ok);
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      REQUIRE(f.truth[y].present);
      const double x0 = f.truth[y].x_px;
      const double c = sim_test::centroid_px(f, y, static_cast<std::int32_t>(x0) - 16,
                                             static_cast<std::int32_t>(x0) + 16, s.background_dn);
      REQUIRE(std::fabs(c - x0) < 0.001);
    }
  }
  SUBCASE("8-bit clean") {
    const stripe_scenario s = noiseless(scenario_id::clean);
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 5u) == status::ok);
    double sum_abs = 0.0;
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      const double x0 = f.truth[y].x_px;
      const double c = sim_test::centroid_px(f, y, static_cast<std::int32_t>(x0) - 16,
                                             static_cast<std::int32_t>(x0) + 16, s.background_dn);
      // Rounding to integer DN moves an 8-bit centroid by up to ~0.015 px in a single row.
      REQUIRE(std::fabs(c - x0) < 0.02);
      sum_abs += std::fabs(c - x0);
    }
    INFO("8-bit noiseless centroid: mean |error| " << sum_abs / s.height_px << " px");
    CHECK(sum_abs / s.height_px < 0.01);
  }
}

TEST_CASE("sim stripe_frame: truth follows the centre curve and the intensity modulation") {
  stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
  s.slope_px_per_row = 0.05;
  s.phase_rad = 0.7;
  s.intensity_modulation = 0.3;
  s.intensity_period_rows = 100.0;
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 1u) == status::ok);
  const double two_pi = 6.283185307179586;
  for (std::int32_t y = 0; y < s.height_px; ++y) {
    const double x0 = 319.5 + 30.0 * std::sin(two_pi * y / 400.0 + 0.7) + 0.05 * (y - 240.0);
    const double peak = 200.0 * (1.0 + 0.3 * std::sin(two_pi * y / 100.0));
    REQUIRE(f.truth[y].x_px == doctest::Approx(x0).epsilon(1e-12));
    REQUIRE(f.truth[y].peak_dn == doctest::Approx(peak).epsilon(1e-12));
    REQUIRE(f.truth[y].sigma_px == 2.0);
    REQUIRE(f.truth[y].present);
    // The brightest pixel is the one nearest the centre (noise 2 DN, peak >= 140 DN).
    std::int32_t arg = 0;
    for (std::int32_t x = 1; x < s.width_px; ++x)
      if (f.at(x, y) > f.at(arg, y)) arg = x;
    REQUIRE(std::fabs(arg - x0) <= 1.5);
  }
}

TEST_CASE("sim stripe_frame: additive noise has the configured std over a flat region") {
  const double levels[][2] = {{100.0, 8.0}, {10.0, 2.0}, {60.0, 0.7}};
  for (const auto& lv : levels) {
    stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
    s.background_dn = lv[0];
    s.noise_sigma_dn = lv[1];
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 77u) == status::ok);
    double sum = 0.0, sum_sq = 0.0;
    int n = 0;
    for (std::int32_t y = 0; y < s.height_px; ++y)
      for (std::int32_t x = 0; x < 200; ++x) {  // the stripe stays within 319.5 +- 45
        sum += f.value(x, y);
        sum_sq += f.value(x, y) * f.value(x, y);
        ++n;
      }
    const double mean = sum / n;
    const double std_dn = std::sqrt(sum_sq / n - mean * mean);
    // Rounding to integers adds a variance of 1/12 DN^2 (exactly so for std >~ 0.5 DN).
    const double expected = std::sqrt(lv[1] * lv[1] + 1.0 / 12.0);
    CHECK(mean == doctest::Approx(lv[0]).epsilon(0.01));
    CHECK(std_dn == doctest::Approx(expected).epsilon(0.05));
    CHECK(std_dn == doctest::Approx(lv[1]).epsilon(lv[1] >= 2.0 ? 0.05 : 0.1));
  }
}

TEST_CASE("sim stripe_frame: same seed gives the same frame, another seed another frame") {
  for (scenario_id id : ridgeline::sim::all_scenarios) {
    CAPTURE(ridgeline::sim::to_string(id));
    const stripe_scenario s = make_scenario(id, 320, 240);
    if (s.bit_depth == 8) {
      owned_frame<std::uint8_t> a(s), b(s), c(s);
      REQUIRE(a.render(s, 42u) == status::ok);
      REQUIRE(b.render(s, 42u) == status::ok);
      REQUIRE(c.render(s, 43u) == status::ok);
      CHECK(a.pixels == b.pixels);
      std::size_t differ = 0;
      for (std::size_t i = 0; i < a.pixels.size(); ++i) differ += a.pixels[i] != c.pixels[i];
      CHECK(differ > a.pixels.size() / 2);
      for (std::size_t y = 0; y < a.truth.size(); ++y) {
        CHECK(a.truth[y].x_px == b.truth[y].x_px);
        CHECK(a.truth[y].present == b.truth[y].present);
      }
    } else {
      owned_frame<std::uint16_t> a(s), b(s), c(s);
      REQUIRE(a.render(s, 42u) == status::ok);
      REQUIRE(b.render(s, 42u) == status::ok);
      REQUIRE(c.render(s, 43u) == status::ok);
      CHECK(a.pixels == b.pixels);
      CHECK(a.pixels != c.pixels);
    }
  }
}

TEST_CASE("sim stripe_frame: the layout does not depend on the noise level") {
  // Glints and random dropouts come from their own stream: a noiseless twin shows them at the
  // same places.
  stripe_scenario s = make_scenario(scenario_id::halo_glints, 320, 240);
  s.random_dropout_count = 3;
  stripe_scenario quiet = s;
  quiet.noise_sigma_dn = 0.0;
  owned_frame<std::uint8_t> a(s), b(quiet);
  REQUIRE(a.render(s, 9u) == status::ok);
  REQUIRE(b.render(quiet, 9u) == status::ok);
  for (std::size_t y = 0; y < a.truth.size(); ++y) CHECK(a.truth[y].present == b.truth[y].present);
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    REQUIRE(std::abs(int(a.pixels[i]) - int(b.pixels[i])) <= 12);  // 6 sigma of 2 DN noise
}

TEST_CASE("sim stripe_frame: short dropouts are 1-4 row gaps with no stripe") {
  const stripe_scenario s = make_scenario(scenario_id::dropouts_short, 640, 480);
  REQUIRE(s.random_dropout_count == 6);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, seed) == status::ok);
    int gaps = 0;
    for (std::int32_t y = 0; y < s.height_px;) {
      if (f.truth[y].present) {
        ++y;
        continue;
      }
      std::int32_t len = 0;
      while (y + len < s.height_px && !f.truth[y + len].present) ++len;
      CHECK(len >= 1);
      CHECK(len <= 4);
      ++gaps;
      y += len;
    }
    CHECK(gaps == 6);
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      int row_max = 0;
      for (std::int32_t x = 0; x < s.width_px; ++x) row_max = std::max(row_max, int(f.at(x, y)));
      if (f.truth[y].present) {
        REQUIRE(row_max > 150);
      } else {
        REQUIRE(row_max <= 10 + 6 * 2);  // background + 6 sigma of noise
        REQUIRE(f.truth[y].peak_dn == 0.0);
      }
    }
  }
}

TEST_CASE("sim stripe_frame: long dropouts, and explicit spans clipped to the frame") {
  SUBCASE("dropouts_long preset") {
    const stripe_scenario s = make_scenario(scenario_id::dropouts_long, 640, 480);
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 2u) == status::ok);
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      const bool in_gap = (y >= 144 && y < 174) || (y >= 312 && y < 352);
      REQUIRE(f.truth[y].present == !in_gap);
    }
  }
  SUBCASE("spans at the edges") {
    stripe_scenario s = make_scenario(scenario_id::clean, 100, 60);
    s.dropouts[0] = ridgeline::sim::row_span{0, 3};
    s.dropouts[3] = ridgeline::sim::row_span{55, 50};
    s.dropouts[5] = ridgeline::sim::row_span{-10, 12};
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 2u) == status::ok);
    for (std::int32_t y = 0; y < s.height_px; ++y) REQUIRE(f.truth[y].present == (y >= 3 && y < 55));
  }
}

TEST_CASE("sim stripe_frame: saturation clips at full scale over the analytic width") {
  const stripe_scenario s = noiseless(scenario_id::saturated);
  REQUIRE(s.peak_dn == doctest::Approx(2.5 * 255.0));
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 4u) == status::ok);
  // Pixels round to 255 where background + Gaussian >= 254.5: a run of width
  // 2 sigma sqrt(2 ln(peak / (254.5 - background))) = 5.54 px (pixel integration widens the
  // profile by sigma^2 + 1/12, about +0.03 px here).
  const double w = 2.0 * s.sigma_px * std::sqrt(2.0 * std::log(s.peak_dn / (254.5 - s.background_dn)));
  double sum_run = 0.0;
  for (std::int32_t y = 0; y < s.height_px; ++y) {
    int run = 0, max_run = 0, clipped = 0;
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      if (f.at(x, y) == 255) {
        ++clipped;
        max_run = std::max(max_run, ++run);
      } else {
        run = 0;
      }
    }
    REQUIRE(clipped == max_run);  // one contiguous run
    REQUIRE((clipped == static_cast<int>(std::floor(w)) || clipped == static_cast<int>(std::ceil(w))));
    sum_run += clipped;
  }
  CHECK(sum_run / s.height_px == doctest::Approx(w).epsilon(0.03));

  SUBCASE("12-bit") {
    stripe_scenario s12 = make_scenario(scenario_id::bit12, 320, 100);
    s12.peak_dn = 2.5 * 4095.0;
    owned_frame<std::uint16_t> g(s12);
    REQUIRE(g.render(s12, 4u) == status::ok);
    CHECK(*std::max_element(g.pixels.begin(), g.pixels.end()) == 4095);
  }
}

TEST_CASE("sim stripe_frame: the reflection sits at its offset with its ratio") {
  const double offsets[] = {12.0, -9.0};
  for (double offset : offsets) {
    stripe_scenario with = precise_scenario();
    with.peak_dn = 20000.0;
    with.reflection_ratio = 0.55;
    with.reflection_offset_px = offset;
    with.reflection_sigma_px = 2.5;
    stripe_scenario without = with;
    without.reflection_ratio = 0.0;
    owned_frame<std::uint16_t> a(with), b(without);
    REQUIRE(a.render(with, 8u) == status::ok);
    REQUIRE(b.render(without, 8u) == status::ok);
    for (std::int32_t y = 0; y < with.height_px; ++y) {
      const double xr = a.truth[y].x_px + offset;
      double sw = 0.0, swx = 0.0, main_sum = 0.0;
      for (std::int32_t x = 0; x < with.width_px; ++x) {
        const double d = a.value(x, y) - b.value(x, y);
        sw += d;
        swx += d * x;
        main_sum += b.value(x, y) - with.background_dn;
      }
      REQUIRE(swx / sw == doctest::Approx(xr).epsilon(1e-4));
      REQUIRE(std::fabs(swx / sw - xr) < 0.01);
      // Areas scale with height * sigma.
      REQUIRE(sw / main_sum == doctest::Approx(0.55 * 2.5 / 2.0).epsilon(0.002));
    }
  }
  SUBCASE("8-bit preset: a second peak of about 55 % beside the stripe") {
    const stripe_scenario s = make_scenario(scenario_id::reflection55, 640, 480);
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 8u) == status::ok);
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      const std::int32_t xr = static_cast<std::int32_t>(std::lround(f.truth[y].x_px + 12.0));
      int local = 0;
      for (std::int32_t x = xr - 1; x <= xr + 1; ++x) local = std::max(local, int(f.at(x, y)));
      // 10 + 0.55 * 200 * 0.98 = 118 DN +- noise
      REQUIRE(local >= 105);
      REQUIRE(local <= 132);
    }
  }
}

TEST_CASE("sim stripe_frame: the halo is a one-sided exponential tail") {
  const int sides[] = {+1, -1};
  for (int side : sides) {
    stripe_scenario with = precise_scenario();
    with.peak_dn = 20000.0;
    with.halo_ratio = 0.25;
    with.halo_decay_px = 6.0;
    with.halo_side = side;
    stripe_scenario without = with;
    without.halo_ratio = 0.0;
    owned_frame<std::uint16_t> a(with), b(without);
    REQUIRE(a.render(with, 8u) == status::ok);
    REQUIRE(b.render(without, 8u) == status::ok);
    for (std::int32_t y = 0; y < with.height_px; y += 3) {
      const double x0 = a.truth[y].x_px;
      // Nothing on the other side.
      for (std::int32_t k = 2; k < 40; ++k) {
        const std::int32_t x = static_cast<std::int32_t>(std::lround(x0)) - side * k;
        REQUIRE(a.at(x, y) == b.at(x, y));
      }
      // Exponential decay on its side: pixels 6 px apart differ by e.
      const std::int32_t x1 = static_cast<std::int32_t>(std::lround(x0)) + side * 4;
      const std::int32_t x2 = x1 + side * 6;
      const double d1 = a.value(x1, y) - b.value(x1, y);
      const double d2 = a.value(x2, y) - b.value(x2, y);
      REQUIRE(d1 / d2 == doctest::Approx(std::exp(1.0)).epsilon(0.002));
      // Level: 0.25 * peak * integral of exp(-d / 6) over the pixel.
      const double dn = side * (x1 - x0) - 0.5;
      const double level = 0.25 * 20000.0 * 6.0 * (std::exp(-dn / 6.0) - std::exp(-(dn + 1.0) / 6.0));
      REQUIRE(d1 == doctest::Approx(level).epsilon(0.001));
    }
  }
}

TEST_CASE("sim stripe_frame: glints are bright spots near the stripe or anywhere") {
  SUBCASE("near the stripe") {
    stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
    s.peak_dn = 0.0;  // glints only
    s.noise_sigma_dn = 0.0;
    s.glint_count = 10;
    s.glint_near_fraction = 1.0;
    s.glint_near_offset_px = 20.0;
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 21u) == status::ok);
    int maxima = 0;
    for (std::int32_t y = 0; y < s.height_px; ++y) {
      for (std::int32_t x = 0; x < s.width_px; ++x) {
        if (f.at(x, y) <= 15) continue;
        // Within the near band plus the spot radius (the curve moves little over a few rows).
        REQUIRE(std::fabs(x - f.truth[y].x_px) <= 20.0 + 6.0);
        // A local maximum; a plateau counts once, at its first pixel in raster order.
        bool is_max = f.at(x, y) > 60;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::int32_t xx = x + dx, yy = y + dy;
            if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= s.width_px || yy >= s.height_px)
              continue;
            const bool earlier = dy < 0 || (dy == 0 && dx < 0);
            if (f.at(xx, yy) > f.at(x, y) || (earlier && f.at(xx, yy) == f.at(x, y))) is_max = false;
          }
        maxima += is_max;
      }
    }
    // Ten spots, two of which may merge.
    CHECK(maxima >= 8);
    CHECK(maxima <= 10);
    CHECK(*std::max_element(f.pixels.begin(), f.pixels.end()) > 10 + 0.6 * 240.0 * 0.7);
  }
  SUBCASE("anywhere") {
    stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
    s.peak_dn = 0.0;
    s.noise_sigma_dn = 0.0;
    s.glint_count = 16;
    s.glint_near_fraction = 0.0;
    owned_frame<std::uint8_t> f(s);
    REQUIRE(f.render(s, 21u) == status::ok);
    int far = 0;
    for (std::int32_t y = 0; y < s.height_px; ++y)
      for (std::int32_t x = 0; x < s.width_px; ++x)
        if (f.at(x, y) > 60 && std::fabs(x - f.truth[y].x_px) > 60.0) ++far;
    CHECK(far > 0);
  }
}

TEST_CASE("sim stripe_frame: speckle multiplies the laser light only") {
  stripe_scenario s = precise_scenario();
  s.speckle_contrast = 0.15;
  s.height_px = 2000;
  owned_frame<std::uint16_t> f(s);
  REQUIRE(f.render(s, 13u) == status::ok);
  double sum = 0.0, sum_sq = 0.0;
  for (std::int32_t y = 0; y < s.height_px; ++y) {
    const double x0 = f.truth[y].x_px;
    const std::int32_t xc = static_cast<std::int32_t>(std::lround(x0));
    const double expected = s.peak_dn * sim_test::simpson_pixel_gaussian(xc, x0, s.sigma_px);
    const double rel = (f.value(xc, y) - s.background_dn) / expected - 1.0;
    sum += rel;
    sum_sq += rel * rel;
    // Far from the stripe there is only the (noiseless) background.
    REQUIRE(f.value(xc + 40, y) == s.background_dn);
    REQUIRE(f.value(xc - 40, y) == s.background_dn);
  }
  const double mean = sum / s.height_px;
  const double std_rel = std::sqrt(sum_sq / s.height_px - mean * mean);
  CHECK(std::fabs(mean) < 0.015);
  CHECK(std_rel == doctest::Approx(0.15).epsilon(0.06));
}

TEST_CASE("sim stripe_frame: background gradient across the row") {
  stripe_scenario s = make_scenario(scenario_id::clean, 201, 4);
  s.peak_dn = 0.0;
  s.noise_sigma_dn = 0.0;
  s.background_dn = 50.0;
  s.background_gradient_dn_per_px = 0.2;
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 1u) == status::ok);
  for (std::int32_t x = 0; x < s.width_px; ++x)
    CHECK(f.value(x, 2) == std::floor(50.0 + 0.2 * (x - 100) + 0.5));
  for (std::int32_t y = 0; y < s.height_px; ++y) CHECK_FALSE(f.truth[y].present);  // peak 0
}

TEST_CASE("sim stripe_frame: 12-bit frames stay within 12 bits") {
  const stripe_scenario s = make_scenario(scenario_id::bit12, 640, 480);
  owned_frame<std::uint16_t> f(s);
  REQUIRE(f.render(s, 6u) == status::ok);
  const std::uint16_t hi = *std::max_element(f.pixels.begin(), f.pixels.end());
  CHECK(hi <= 4095);
  CHECK(hi > 3200);  // 160 + 0.98 * 3200 plus noise
  double sum = 0.0;
  for (std::int32_t y = 0; y < s.height_px; ++y) sum += f.value(10, y);
  CHECK(sum / s.height_px == doctest::Approx(160.0).epsilon(0.02));
}

TEST_CASE("sim stripe_frame: a larger output keeps its pixels outside the rendered region") {
  const stripe_scenario s = make_scenario(scenario_id::clean, 100, 50);
  std::vector<std::uint8_t> buf(128 * 60, 77);
  std::vector<truth_row> truth(55);
  truth[52].x_px = -1.0;
  mutable_image_view<std::uint8_t> out{buf.data(), 120, 60, 128, 8};
  REQUIRE(render_stripe_frame(s, 1u, out, truth.data(), truth.size()) == status::ok);
  for (std::int32_t y = 0; y < 60; ++y)
    for (std::int32_t x = 0; x < 128; ++x)
      if (x >= 100 || y >= 50) REQUIRE(buf[static_cast<std::size_t>(y) * 128 + x] == 77);
  CHECK(truth[52].x_px == -1.0);
}

TEST_CASE("sim stripe_frame: invalid arguments are reported and change nothing") {
  const stripe_scenario good = make_scenario(scenario_id::clean, 64, 32);
  std::vector<std::uint8_t> buf(64 * 32, 77);
  std::vector<std::uint16_t> buf16(64 * 32, 77);
  std::vector<truth_row> truth(32);
  const mutable_image_view<std::uint8_t> out{buf.data(), 64, 32, 64, 8};
  const mutable_image_view<std::uint16_t> out16{buf16.data(), 64, 32, 64, 12};

  auto render8 = [&](const stripe_scenario& s, mutable_image_view<std::uint8_t> o,
                     std::size_t n = 32) { return render_stripe_frame(s, 1u, o, truth.data(), n); };
  REQUIRE(render8(good, out) == status::ok);
  std::fill(buf.begin(), buf.end(), 77);

  SUBCASE("output and truth buffers") {
    mutable_image_view<std::uint8_t> o = out;
    o.width_px = 63;
    CHECK(render8(good, o) == status::invalid_argument);
    o = out;
    o.height_px = 31;
    CHECK(render8(good, o) == status::invalid_argument);
    o = out;
    o.stride_px = 60;
    CHECK(render8(good, o) == status::invalid_argument);
    o = out;
    o.data = nullptr;
    CHECK(render8(good, o) == status::invalid_argument);
    o = out;
    o.bit_depth = 7;  // view and scenario disagree
    CHECK(render8(good, o) == status::invalid_argument);
    CHECK(render8(good, out, 31) == status::invalid_argument);
    CHECK(render_stripe_frame(good, 1u, out, nullptr, 32) == status::invalid_argument);
  }
  SUBCASE("bit depth and pixel type") {
    stripe_scenario s = good;
    s.bit_depth = 12;
    mutable_image_view<std::uint8_t> o = out;
    o.bit_depth = 12;
    CHECK(render8(s, o) == status::invalid_argument);
    CHECK(render_stripe_frame(s, 1u, out16, truth.data(), 32) == status::ok);
    std::fill(buf16.begin(), buf16.end(), 77);
    mutable_image_view<std::uint16_t> o16 = out16;
    o16.bit_depth = 8;
    CHECK(render_stripe_frame(good, 1u, o16, truth.data(), 32) == status::invalid_argument);
    s.bit_depth = 17;
    o16.bit_depth = 17;
    CHECK(render_stripe_frame(s, 1u, o16, truth.data(), 32) == status::invalid_argument);
    CHECK(std::all_of(buf16.begin(), buf16.end(), [](std::uint16_t v) { return v == 77; }));
  }
  SUBCASE("model parameters") {
    const double nan = std::nan("");
    const double inf = HUGE_VAL;
    std::vector<stripe_scenario> bad;
    auto with = [&](auto change) {
      stripe_scenario s = good;
      change(s);
      bad.push_back(s);
    };
    with([](stripe_scenario& s) { s.width_px = 0; });
    with([](stripe_scenario& s) { s.height_px = -1; });
    with([](stripe_scenario& s) { s.sigma_px = 0.0; });
    with([](stripe_scenario& s) { s.sigma_px = -2.0; });
    with([&](stripe_scenario& s) { s.sigma_px = nan; });
    with([&](stripe_scenario& s) { s.peak_dn = nan; });
    with([&](stripe_scenario& s) { s.centre_px = inf; });
    with([](stripe_scenario& s) { s.peak_dn = -1.0; });
    with([](stripe_scenario& s) { s.period_rows = 0.0; });
    with([](stripe_scenario& s) { s.noise_sigma_dn = -0.1; });
    with([](stripe_scenario& s) { s.speckle_contrast = -0.1; });
    with([](stripe_scenario& s) { s.intensity_modulation = 1.5; });
    with([](stripe_scenario& s) { s.intensity_period_rows = -3.0; });
    with([](stripe_scenario& s) { s.reflection_ratio = -0.5; });
    with([](stripe_scenario& s) { s.reflection_ratio = 0.5; s.reflection_sigma_px = 0.0; });
    with([](stripe_scenario& s) { s.halo_ratio = 0.2; s.halo_decay_px = -1.0; });
    with([](stripe_scenario& s) { s.halo_side = 0; });
    with([](stripe_scenario& s) { s.glint_count = ridgeline::sim::max_glints + 1; });
    with([](stripe_scenario& s) { s.glint_count = -1; });
    with([](stripe_scenario& s) { s.glint_count = 2; s.glint_sigma_px = 0.0; });
    with([](stripe_scenario& s) { s.glint_count = 2; s.glint_near_fraction = 1.2; });
    with([](stripe_scenario& s) { s.dropouts[2] = ridgeline::sim::row_span{3, -1}; });
    with([](stripe_scenario& s) { s.random_dropout_count = ridgeline::sim::max_random_dropouts + 1; });
    with([](stripe_scenario& s) { s.random_dropout_count = 8; s.random_dropout_max_rows = 4; });  // 32/8 < 5
    with([](stripe_scenario& s) { s.random_dropout_count = 1; s.random_dropout_min_rows = 0; });
    with([](stripe_scenario& s) { s.random_dropout_count = 1; s.random_dropout_min_rows = 5; s.random_dropout_max_rows = 4; });
    for (std::size_t i = 0; i < bad.size(); ++i) {
      CAPTURE(i);
      CHECK(ridgeline::sim::validate(bad[i]) == status::invalid_argument);
      CHECK(render8(bad[i], out) == status::invalid_argument);
    }
  }
  CHECK(std::all_of(buf.begin(), buf.end(), [](std::uint8_t v) { return v == 77; }));
}

TEST_CASE("sim stripe_frame: transpose makes a column-oriented frame") {
  const stripe_scenario s = make_scenario(scenario_id::clean, 96, 40);
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 3u) == status::ok);
  std::vector<std::uint8_t> t(static_cast<std::size_t>(44) * 96, 5);
  const mutable_image_view<std::uint8_t> dst{t.data(), 40, 96, 44, 8};
  REQUIRE(ridgeline::sim::transpose(f.view(8), dst) == status::ok);
  for (std::int32_t y = 0; y < 40; ++y)
    for (std::int32_t x = 0; x < 96; ++x) REQUIRE(dst.row_ptr(x)[y] == f.at(x, y));
  for (std::int32_t r = 0; r < 96; ++r)
    for (std::int32_t c = 40; c < 44; ++c) REQUIRE(dst.row_ptr(r)[c] == 5);  // stride padding

  // Each column of the transposed frame has its brightest pixel at the truth position.
  for (std::int32_t c = 0; c < 40; ++c) {
    std::int32_t arg = 0;
    for (std::int32_t r = 1; r < 96; ++r)
      if (dst.row_ptr(r)[c] > dst.row_ptr(arg)[c]) arg = r;
    CHECK(std::fabs(arg - f.truth[c].x_px) <= 1.5);
  }

  mutable_image_view<std::uint8_t> bad = dst;
  bad.width_px = 39;
  CHECK(ridgeline::sim::transpose(f.view(8).view(), bad) == status::invalid_argument);
  bad = dst;
  bad.height_px = 95;
  CHECK(ridgeline::sim::transpose(f.view(8), bad) == status::invalid_argument);
  bad = dst;
  bad.bit_depth = 7;
  CHECK(ridgeline::sim::transpose(f.view(8), bad) == status::invalid_argument);
  bad = dst;
  bad.data = nullptr;
  CHECK(ridgeline::sim::transpose(f.view(8), bad) == status::invalid_argument);
  // In place (overlapping buffers) is refused.
  const mutable_image_view<std::uint8_t> same{f.pixels.data(), 96, 96, 96, 8};
  CHECK(ridgeline::sim::transpose(f.view(8), same) == status::invalid_argument);

  SUBCASE("16-bit") {
    const stripe_scenario s12 = make_scenario(scenario_id::bit12, 64, 16);
    owned_frame<std::uint16_t> g(s12);
    REQUIRE(g.render(s12, 3u) == status::ok);
    std::vector<std::uint16_t> t16(static_cast<std::size_t>(16) * 64);
    const mutable_image_view<std::uint16_t> d16{t16.data(), 16, 64, 16, 12};
    REQUIRE(ridgeline::sim::transpose(g.view(12), d16) == status::ok);
    CHECK(d16.row_ptr(33)[7] == g.at(33, 7));
  }
}

#if defined(__OPTIMIZE__)
TEST_CASE("sim stripe_frame: a 2048 x 2048 frame renders well under a second") {
  const stripe_scenario s = make_scenario(scenario_id::halo_glints, 2048, 2048);
  owned_frame<std::uint8_t> f(s);
  const auto t0 = std::chrono::steady_clock::now();
  REQUIRE(f.render(s, 1u) == status::ok);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO("2048 x 2048 halo_glints frame: " << seconds * 1e3 << " ms");
  CHECK(seconds < 1.0);
}
#endif

TEST_SUITE_END();
