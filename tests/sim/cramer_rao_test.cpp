#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/scenarios.hpp"
#include "sim_test_support.hpp"

using ridgeline::status;
using ridgeline::sim::crb_defined;
using ridgeline::sim::crb_rms_px;
using ridgeline::sim::crb_row_std_px;
using ridgeline::sim::make_scenario;
using ridgeline::sim::scenario_id;
using ridgeline::sim::stripe_scenario;
using ridgeline::sim::truth_row;
using sim_test::owned_frame;

TEST_SUITE_BEGIN("sim");

namespace {

constexpr double sqrt_pi = 1.7724538509055160;

// The continuous-Gaussian closed form: std = (noise / peak) * sqrt(2 sigma / sqrt(pi)).
double closed_form_px(double noise_dn, double peak_dn, double sigma_px) {
  return noise_dn / peak_dn * std::sqrt(2.0 * sigma_px / sqrt_pi);
}

// Independent model for the fit below.
double model_dn(double x, double x0, double peak, double sigma, double bg) {
  const double k = 1.0 / (sigma * std::sqrt(2.0));
  return bg + peak * sigma * 1.2533141373155003 * (std::erf((x + 0.5 - x0) * k) - std::erf((x - 0.5 - x0) * k));
}

}  // namespace

TEST_CASE("sim cramer_rao: defined only for noise-only scenarios") {
  CHECK(crb_defined(make_scenario(scenario_id::clean, 640, 480)));
  CHECK(crb_defined(make_scenario(scenario_id::noisy, 640, 480)));
  CHECK(crb_defined(make_scenario(scenario_id::speckle, 640, 480)));
  CHECK(crb_defined(make_scenario(scenario_id::dropouts_short, 640, 480)));
  CHECK(crb_defined(make_scenario(scenario_id::dropouts_long, 640, 480)));
  CHECK(crb_defined(make_scenario(scenario_id::bit12, 640, 480)));
  CHECK_FALSE(crb_defined(make_scenario(scenario_id::reflection55, 640, 480)));
  CHECK_FALSE(crb_defined(make_scenario(scenario_id::halo_glints, 640, 480)));
  CHECK_FALSE(crb_defined(make_scenario(scenario_id::saturated, 640, 480)));
  stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
  s.intensity_modulation = 0.3;  // 10 + 260 > 255
  CHECK_FALSE(crb_defined(s));
  s = make_scenario(scenario_id::clean, 640, 480);
  s.sigma_px = -1.0;
  CHECK_FALSE(crb_defined(s));
}

TEST_CASE("sim cramer_rao: matches the closed form for well-sampled Gaussians") {
  const double sigmas[] = {1.5, 2.0, 3.0, 5.0};
  const double phases[] = {0.0, 0.13, 0.25, 0.5, 0.81};
  for (double sigma : sigmas) {
    for (double phase : phases) {
      stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
      s.sigma_px = sigma;
      s.noise_sigma_dn = 20.0;  // quantisation (1/12 DN^2) is then negligible
      const auto b = crb_row_std_px(s, 300.0 + phase, 200.0);
      REQUIRE(b.has_value());
      CAPTURE(sigma);
      CAPTURE(phase);
      CHECK(b.value() == doctest::Approx(closed_form_px(20.0, 200.0, sigma)).epsilon(0.05));
    }
  }
  // 12 bits: the same law in its own DN.
  const stripe_scenario s12 = make_scenario(scenario_id::bit12, 640, 480);
  const auto b12 = crb_row_std_px(s12, 100.3, 3200.0);
  REQUIRE(b12.has_value());
  CHECK(b12.value() == doctest::Approx(closed_form_px(32.0, 3200.0, 2.0)).epsilon(0.05));
}

TEST_CASE("sim cramer_rao: scales as 1 / peak, and quantisation and speckle add variance") {
  stripe_scenario s = make_scenario(scenario_id::clean, 640, 480);
  const double b200 = crb_row_std_px(s, 320.2, 200.0).value();
  const double b100 = crb_row_std_px(s, 320.2, 100.0).value();
  const double b50 = crb_row_std_px(s, 320.2, 50.0).value();
  CHECK(b100 / b200 == doctest::Approx(2.0).epsilon(1e-12));
  CHECK(b50 / b200 == doctest::Approx(4.0).epsilon(1e-12));

  // Noise 0: quantisation alone, sqrt(1/12) DN.
  s.noise_sigma_dn = 0.0;
  CHECK(crb_row_std_px(s, 320.2, 200.0).value() ==
        doctest::Approx(closed_form_px(std::sqrt(1.0 / 12.0), 200.0, 2.0)).epsilon(0.05));
  // Noise 2 DN: a little above the closed form without quantisation.
  s.noise_sigma_dn = 2.0;
  CHECK(b200 > closed_form_px(2.0, 200.0, 2.0) * 1.0);
  CHECK(b200 == doctest::Approx(closed_form_px(std::sqrt(4.0 + 1.0 / 12.0), 200.0, 2.0)).epsilon(0.05));

  stripe_scenario sp = make_scenario(scenario_id::speckle, 640, 480);
  const double b_speckle = crb_row_std_px(sp, 320.2, 200.0).value();
  CHECK(b_speckle > 2.0 * b200);  // 0.15 * 200 = 30 DN of speckle at the peak against 2 DN
  // Speckle-limited: the bound hardly depends on the peak any more.
  sp.noise_sigma_dn = 0.0;
  CHECK(crb_row_std_px(sp, 320.2, 100.0).value() ==
        doctest::Approx(crb_row_std_px(sp, 320.2, 200.0).value()).epsilon(0.03));
}

TEST_CASE("sim cramer_rao: errors are values") {
  const stripe_scenario clean = make_scenario(scenario_id::clean, 640, 480);
  CHECK(crb_row_std_px(clean, 320.0, 0.0).error() == status::invalid_argument);
  CHECK(crb_row_std_px(clean, 320.0, -5.0).error() == status::invalid_argument);
  CHECK(crb_row_std_px(clean, std::nan(""), 200.0).error() == status::invalid_argument);
  CHECK(crb_row_std_px(clean, -100.0, 200.0).error() == status::not_found);
  CHECK(crb_row_std_px(clean, 1000.0, 200.0).error() == status::not_found);
  stripe_scenario bad = clean;
  bad.sigma_px = 0.0;
  CHECK(crb_row_std_px(bad, 320.0, 200.0).error() == status::invalid_argument);
  const stripe_scenario refl = make_scenario(scenario_id::reflection55, 640, 480);
  CHECK(crb_row_std_px(refl, 320.0, 200.0).error() == status::unsupported);
  truth_row absent{};
  CHECK(crb_row_std_px(clean, absent).error() == status::not_found);
  CHECK(crb_rms_px(clean, nullptr, 3).error() == status::invalid_argument);
  CHECK(crb_rms_px(clean, nullptr, 0).error() == status::not_found);
  CHECK(crb_rms_px(clean, &absent, 1).error() == status::not_found);
  CHECK(crb_rms_px(refl, &absent, 1).error() == status::unsupported);
  // A stripe near the edge carries less information.
  CHECK(crb_row_std_px(clean, 0.0, 200.0).value() > crb_row_std_px(clean, 320.0, 200.0).value());
}

TEST_CASE("sim cramer_rao: RMS bound over the present rows of a frame") {
  stripe_scenario s = make_scenario(scenario_id::dropouts_short, 640, 480);
  s.intensity_modulation = 0.1;
  REQUIRE(crb_defined(s));
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 3u) == status::ok);
  double sum_sq = 0.0;
  int n = 0;
  for (const truth_row& t : f.truth) {
    const auto b = crb_row_std_px(s, t);
    if (!t.present) {
      CHECK(b.error() == status::not_found);
      continue;
    }
    sum_sq += b.value() * b.value();
    ++n;
  }
  REQUIRE(n > 400);
  REQUIRE(n < 480);
  const auto rms = crb_rms_px(s, f.truth.data(), f.truth.size());
  REQUIRE(rms.has_value());
  CHECK(rms.value() == doctest::Approx(std::sqrt(sum_sq / n)).epsilon(1e-12));
  // Between the bounds at the highest and the lowest peak.
  CHECK(rms.value() > crb_row_std_px(s, 320.0, 220.0).value());
  CHECK(rms.value() < crb_row_std_px(s, 320.0, 180.0).value());
}

TEST_CASE("sim cramer_rao: a least-squares centre fit on rendered frames reaches the bound") {
  // Known peak, width and background; Gauss-Newton on x0 alone is then the maximum-likelihood
  // estimate under Gaussian noise, efficient at this SNR: its error std should be the bound.
  stripe_scenario s = make_scenario(scenario_id::clean, 640, 2000);
  s.background_dn = 40.0;
  s.peak_dn = 150.0;
  s.noise_sigma_dn = 10.0;
  REQUIRE(crb_defined(s));
  owned_frame<std::uint8_t> f(s);
  REQUIRE(f.render(s, 99u) == status::ok);
  double sum = 0.0, sum_sq = 0.0;
  for (std::int32_t y = 0; y < s.height_px; ++y) {
    double x0 = std::round(f.truth[y].x_px);  // a start within 0.5 px
    for (int it = 0; it < 8; ++it) {
      double jtj = 0.0, jtr = 0.0;
      const std::int32_t c = static_cast<std::int32_t>(std::lround(x0));
      for (std::int32_t x = c - 14; x <= c + 14; ++x) {
        const double m = model_dn(x, x0, s.peak_dn, s.sigma_px, s.background_dn);
        const double h = 1e-4;
        const double d = (model_dn(x, x0 + h, s.peak_dn, s.sigma_px, s.background_dn) -
                          model_dn(x, x0 - h, s.peak_dn, s.sigma_px, s.background_dn)) / (2 * h);
        jtj += d * d;
        jtr += d * (f.value(x, y) - m);
      }
      x0 += jtr / jtj;
    }
    const double e = x0 - f.truth[y].x_px;
    sum += e;
    sum_sq += e * e;
  }
  const double mean = sum / s.height_px;
  const double std_px = std::sqrt(sum_sq / s.height_px - mean * mean);
  const double bound = crb_rms_px(s, f.truth.data(), f.truth.size()).value();
  INFO("fit std " << std_px << " px, bound " << bound << " px");
  CHECK(std::fabs(mean) < 3.0 * bound / std::sqrt(s.height_px) + 0.002);
  CHECK(std_px / bound > 0.93);
  CHECK(std_px / bound < 1.08);
}

TEST_SUITE_END();
