// ridgeline: named stripe scenarios, the fixed cases that tests and benchmarks share.
#ifndef RIDGELINE_SIM_SCENARIOS_HPP
#define RIDGELINE_SIM_SCENARIOS_HPP

#include <array>
#include <cstdint>

#include "ridgeline/sim/stripe_frame.hpp"

namespace ridgeline::sim {

/// The named scenarios. All but bit12 are 8-bit (std::uint8_t frames); bit12 is 12-bit
/// (std::uint16_t frames).
enum class scenario_id : std::uint8_t {
  clean = 0,       ///< peak 200 DN, sigma 2.0 px, background 10 DN, noise 2 DN
  noisy,           ///< clean with noise 8 DN
  speckle,         ///< clean with speckle contrast 0.15
  reflection55,    ///< clean plus a reflection at 55 % of the peak, 12 px beside the stripe
  halo_glints,     ///< clean plus a one-sided halo (25 %, 6 px decay) and 12 glints
  saturated,       ///< clean with the true peak at 2.5x full scale (about 5 px clipped)
  dropouts_short,  ///< clean with one 1-4 row gap per 80 rows (at least one, at most 32)
  dropouts_long,   ///< clean with two gaps of 30 and 40 rows (shortened on small frames)
  bit12,           ///< clean at 12 bits: peak 3200 DN, noise 32 DN, background 160 DN
};

/// Number of scenario_id values.
inline constexpr std::size_t scenario_count = 9;

/// Every scenario_id, in declaration order, for loops over all scenarios.
inline constexpr std::array<scenario_id, scenario_count> all_scenarios = {
    scenario_id::clean,          scenario_id::noisy,         scenario_id::speckle,
    scenario_id::reflection55,   scenario_id::halo_glints,   scenario_id::saturated,
    scenario_id::dropouts_short, scenario_id::dropouts_long, scenario_id::bit12};

/// A short, stable name for a scenario (the enumerator's name), "unknown" for other values.
constexpr const char* to_string(scenario_id id) noexcept {
  switch (id) {
    case scenario_id::clean: return "clean";
    case scenario_id::noisy: return "noisy";
    case scenario_id::speckle: return "speckle";
    case scenario_id::reflection55: return "reflection55";
    case scenario_id::halo_glints: return "halo_glints";
    case scenario_id::saturated: return "saturated";
    case scenario_id::dropouts_short: return "dropouts_short";
    case scenario_id::dropouts_long: return "dropouts_long";
    case scenario_id::bit12: return "bit12";
  }
  return "unknown";
}

/// The scenario `id` on a width_px x height_px frame. The centre curve is a sine of period 400
/// rows about the middle column, with an amplitude of 30 px, reduced on narrow frames so that the
/// stripe, its reflection and its halo stay inside (0 below about 80 px). Sizes are not checked
/// here: a size below 1 gives a scenario that validate() and render_stripe_frame() reject with
/// status::invalid_argument. An unknown id gives the clean scenario.
constexpr stripe_scenario make_scenario(scenario_id id, int width_px, int height_px) noexcept {
  stripe_scenario s{};  // the defaults are the clean scenario
  s.width_px = width_px;
  s.height_px = height_px;
  s.centre_px = 0.5 * (width_px - 1);
  // Room for the amplitude: half the width less the reflection offset and 6 sigma of margin.
  const double room_px = 0.5 * width_px - 40.0;
  s.amplitude_px = room_px < 0.0 ? 0.0 : (room_px < 30.0 ? room_px : 30.0);
  s.period_rows = 400.0;
  switch (id) {
    case scenario_id::clean: break;
    case scenario_id::noisy: s.noise_sigma_dn = 8.0; break;
    case scenario_id::speckle: s.speckle_contrast = 0.15; break;
    case scenario_id::reflection55:
      s.reflection_ratio = 0.55;
      s.reflection_offset_px = 12.0;
      s.reflection_sigma_px = 2.5;
      break;
    case scenario_id::halo_glints:
      s.halo_ratio = 0.25;
      s.halo_decay_px = 6.0;
      s.halo_side = +1;
      s.glint_count = 12;
      s.glint_peak_dn = 240.0;
      s.glint_sigma_px = 1.0;
      s.glint_near_fraction = 0.5;
      s.glint_near_offset_px = 25.0;
      break;
    case scenario_id::saturated: s.peak_dn = 2.5 * 255.0; break;
    case scenario_id::dropouts_short: {
      const int n = height_px / 80;
      s.random_dropout_count = n < 1 ? 1 : (n > max_random_dropouts ? max_random_dropouts : n);
      s.random_dropout_min_rows = 1;
      s.random_dropout_max_rows = 4;
      break;
    }
    case scenario_id::dropouts_long: {
      // 30 and 40 rows on frames of 200 rows or more, proportionally shorter below.
      const int a = height_px >= 200 ? 30 : height_px * 3 / 20;
      const int b = height_px >= 200 ? 40 : height_px / 5;
      s.dropouts[0] = row_span{height_px * 3 / 10, a};
      s.dropouts[1] = row_span{height_px * 13 / 20, b};
      break;
    }
    case scenario_id::bit12:
      s.bit_depth = 12;
      s.peak_dn = 3200.0;
      s.noise_sigma_dn = 32.0;
      s.background_dn = 160.0;
      break;
  }
  return s;
}

/// A dim, thin stripe over a dark background (issue 12: the real frames of a thin red laser
/// ring, peaks 20-60 DN over black, that the fixed K = 12 misses): Gaussian height `peak_dn`,
/// full width at half maximum `fwhm_px` (sigma = FWHM / 2.3548), additive noise `noise_dn`, on
/// `background_dn`, 8 bits. The stripe has gaps: two long ones (24 and 36 rows at 30 % and 65 %
/// of the height, longer than any gap repair, so every point reported there is invented; shorter
/// on frames below 200 rows) and one random 1-4 row gap per 80 rows; its peak is modulated by 25 %
/// over 250 rows and the centre curve is that of make_scenario. Not one of the named scenarios:
/// tests and benchmarks draw its parameters.
constexpr stripe_scenario make_dim_thin_scenario(int width_px, int height_px, double peak_dn, double fwhm_px,
                                                 double noise_dn, double background_dn) noexcept {
  stripe_scenario s = make_scenario(scenario_id::clean, width_px, height_px);
  s.peak_dn = peak_dn;
  s.sigma_px = fwhm_px / 2.3548200450309493;
  s.noise_sigma_dn = noise_dn;
  s.background_dn = background_dn;
  s.intensity_modulation = 0.25;
  s.intensity_period_rows = 250.0;
  const int a = height_px >= 200 ? 24 : height_px * 12 / 100;
  const int b = height_px >= 200 ? 36 : height_px * 18 / 100;
  s.dropouts[0] = row_span{height_px * 3 / 10, a};
  s.dropouts[1] = row_span{height_px * 13 / 20, b};
  const int n = height_px / 80;
  s.random_dropout_count = n < 1 ? 1 : (n > max_random_dropouts ? max_random_dropouts : n);
  s.random_dropout_min_rows = 1;
  s.random_dropout_max_rows = 4;
  return s;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SCENARIOS_HPP
