// ridgeline: the extractor's run-time parameters, with the paper's defaults.
#ifndef RIDGELINE_EXTRACT_CONFIG_HPP
#define RIDGELINE_EXTRACT_CONFIG_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/enum_names.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/axis.hpp"

namespace ridgeline {

/// How one point per line is chosen among the line's candidates.
enum class spot_policy : std::uint8_t {
  best = 0,   ///< DWMF-SS score (equations 10-14), then screening and gap repair (default)
  strongest,  ///< the brightest candidate
  first,      ///< the candidate with the smallest x
  last,       ///< the candidate with the largest x
  all,        ///< every candidate of the line, in x order, unscreened
  /// The candidate nearest the continuity prediction: the point chosen on the last line that
  /// had one (within max_gap_lines); without one, as best.
  nearest,
  /// The candidate nearest `extractor_config::leading_end`: the surface nearest the sensor, the
  /// first one the laser meets. For transparent and translucent parts, whose substrate (seen
  /// through them) and internal scattering light points further along the line than the top
  /// surface. scan_volume sets leading_end from the calibration.
  leading_edge,
};


constexpr const char* to_string(spot_policy p) noexcept {
  switch (p) {
    case spot_policy::best: return "best";
    case spot_policy::strongest: return "strongest";
    case spot_policy::first: return "first";
    case spot_policy::last: return "last";
    case spot_policy::all: return "all";
    case spot_policy::nearest: return "nearest";
    case spot_policy::leading_edge: return "leading-edge";
  }
  return "unknown";
}

/// The pixel weight of the centre of gravity (equation 8).
enum class centroid_weight : std::uint8_t {
  /// Equation 9's grey-level density weight (bounded above 3/4 of full scale; see
  /// density_weight.hpp). Best under additive sensor noise: 1.06-1.09x the Cramer-Rao bound in
  /// the accuracy benchmark. The paper's choice and the default.
  density = 0,
  /// w = I - T, the plain grey level above the region's floor. Best when speckle (noise that
  /// grows with the signal) dominates: equation 9 puts its weight on the peak pixels, where such
  /// noise is largest (2.3x the bound against 1.5x for linear in the speckle benchmark).
  linear,
};

/// How a candidate region's centre is computed (issue 12: estimators that model the stripe).
enum class centre_estimator : std::uint8_t {
  /// Equation 8's centre of gravity with the weight of `centroid_weight` (the paper; default).
  cog = 0,
  /// A peak fit over the core of the region: a Gaussian fit on the log intensity of the
  /// brightest pixel and its neighbours (a parabola where the log is undefined).
  peak,
  /// Two components of the stripe's own width, fitted where a region is wider than, or
  /// asymmetric against, the single-stripe profile measured in the same frame (a stripe with
  /// a merged reflection); other regions as cog.
  two,
  /// A centre robust against a one-sided halo: a fit of the stripe plus a one-sided
  /// exponential tail (extract/halo_fit.hpp, single-precision float), from the midpoint of the
  /// half-level crossings, which stands where the tail is not significant.
  robust,
};

constexpr const char* to_string(centre_estimator e) noexcept {
  switch (e) {
    case centre_estimator::cog: return "cog";
    case centre_estimator::peak: return "peak";
    case centre_estimator::two: return "two";
    case centre_estimator::robust: return "robust";
  }
  return "unknown";
}

/// The estimator named `name` ("cog", "peak", "two", "robust", as to_string writes them) into
/// `out`; false (out unchanged) for any other text or null.
constexpr bool centre_estimator_from_string(const char* name, centre_estimator& out) noexcept {
  return enum_from_string(name, centre_estimator::robust, out);
}

/// Where K of equation 7 comes from (issue 12: a fixed threshold misses dim, thin stripes).
enum class threshold_mode : std::uint8_t {
  /// K = gradient_threshold_dn on every line (the paper; the library's default).
  fixed = 0,
  /// K from the noise and contrast measured on a frame (auto_threshold.hpp): K = max(k_min_dn,
  /// k_noise_factor_permille x noise / w, k_contrast_permille x contrast / w), where noise is the
  /// median |I[x+w] - I[x]| of a sample of the frame's steps and contrast the median over the
  /// sampled lines of their largest step. frame_extractor measures each frame before extracting
  /// it; the streaming extractors (stripe_extractor, column_stream_extractor) use the value
  /// measured on the previous frame, and gradient_threshold_dn on a first frame.
  automatic,
};

constexpr const char* to_string(threshold_mode m) noexcept {
  switch (m) {
    case threshold_mode::fixed: return "fixed";
    case threshold_mode::automatic: return "auto";
  }
  return "unknown";
}

/// Largest noise sampling step (lines and samples).
constexpr std::int32_t max_noise_sample_step = 64;

/// The policy named `name` (as to_string writes it) into `out`; false (out unchanged) for any
/// other text or null. spot_policy::all is a name too: callers that need one point per line
/// refuse it themselves.
constexpr bool spot_policy_from_string(const char* name, spot_policy& out) noexcept {
  return enum_from_string(name, spot_policy::leading_edge, out);
}

/// Largest candidate region the integer centroid handles (its 32-bit sums are proven for this).
constexpr std::int32_t max_region_width_limit_px = 64;
/// Largest mean filter width.
constexpr std::int32_t max_mean_filter_width_px = 15;
/// Largest continuity neighbourhood (lines each side).
constexpr std::int32_t max_continuity_radius_lines = 4;
/// Largest screening and repair windows (they set the streaming latency; with both at the
/// limit the screening ring of 128 lines is just enough).
constexpr std::int32_t max_screen_window_lines = 63;

/// Parameters of centre_estimator::two (extract/two_component.hpp): which regions are fitted
/// with two components and how the single stripe's width is measured (stripe_width_tracker).
struct two_component_config {
  /// The stripe's own spread (the std of its pixel-integrated profile) assumed until a frame
  /// has measured it (the first frame after configure()), 1/256 px, 64..2048 (0.25 to 8 px).
  std::int32_t default_sigma_q8 = 512;
  /// A region is fitted when its spread exceeds the single stripe's by more than this, per-mille
  /// of the single spread, 0..10000 (a second line at 1 sigma with 30 % of the light adds 21 %).
  std::int32_t flag_spread_permille = 300;
  /// ... or when its skewness |mu3| / spread^1.5 exceeds this / 1000, 0..10000 (a lone
  /// stripe's is within +-0.15 under 2 DN noise at 200 DN).
  std::int32_t flag_skew_permille = 300;
  /// The smallest separation of two fitted centres that counts as two lines, per-mille of the
  /// stripe's sigma, 100..10000; closer, the region keeps its one (cog) centre.
  std::int32_t min_separation_permille = 500;
  /// ... and the smallest separation in standard deviations of its own estimate (residuals and
  /// the fit's normal matrix), per-mille, 0..100000: two lines the noise cannot tell apart are
  /// one. Near a merger the linearised estimate of that deviation is far too small (the data
  /// fix the separation's square, not the separation), hence the large default: measured in
  /// bench_two_component, 3 resolved 35-65 % of pairs 0.25 sigma apart at heights 0.7-0.9 (with
  /// half of them the wrong way round), 8 none, while still resolving every pair from 2 sigma.
  std::int32_t min_separation_z_permille = 8000;
  /// Two lines must explain the region better than one line of free width (a wider line in a
  /// region of its own: a reflection, a defocused stretch) by this many residual standard
  /// deviations (the residual sum of squares by its square), per-mille, 0..100000; 0 = no test.
  /// Only regions that are not skewed are tested (one line is symmetric). Measured in
  /// bench_two_component: without it, 316 of the reflection55 scenario's wider reflection
  /// regions per frame were split into two lines; with 3, 4.5.
  std::int32_t min_gain_z_permille = 3000;
  /// A region flagged for its width alone (not skewed) whose kurtosis is within this of a lone
  /// stripe's in the same window (floor_cut_kurtosis; two separated lines are flatter: 2.5
  /// uncut for two equal lines 2 sigma apart, 2.74 at 1.5 sigma, against 3) is one wider line
  /// without a fit, per-mille, 0..3000; 0 = always fit (default). A saving for targets where
  /// fits are dear: on the reflection55 scenario (its wider reflection in regions of its own,
  /// each fitted twice otherwise) 150 cut the fits from 325 to 6 per frame; but a merged
  /// second line wider than the stripe (4 px away, 55 %, 2.5 px against 2) then passes for one
  /// line on a sixth of the lines, and its RMS error rose from 0.22 to 0.48 px (50: 0.40 px).
  std::int32_t one_line_kurtosis_permille = 0;
  /// Pixels added on each side of the candidate region for the fit and its moments (equation
  /// 7's region cuts a merged line's outer tail), 0..8; at most mean_filter_width_px / 2 + 1 are
  /// used, which is what the column stream has in its ring when a region closes.
  std::int32_t margin_px = 2;
  /// Single-looking regions a frame needs before its width replaces the one in use, 1..65535.
  std::int32_t min_width_regions = 16;
};

/// Field-wise equality (whether a new configuration changes the fit).
constexpr bool operator==(const two_component_config& a, const two_component_config& b) noexcept {
  return a.default_sigma_q8 == b.default_sigma_q8 && a.flag_spread_permille == b.flag_spread_permille &&
         a.flag_skew_permille == b.flag_skew_permille && a.min_separation_permille == b.min_separation_permille &&
         a.min_separation_z_permille == b.min_separation_z_permille &&
         a.min_gain_z_permille == b.min_gain_z_permille &&
         a.one_line_kurtosis_permille == b.one_line_kurtosis_permille && a.margin_px == b.margin_px &&
         a.min_width_regions == b.min_width_regions;
}
constexpr bool operator!=(const two_component_config& a, const two_component_config& b) noexcept { return !(a == b); }

/// Checks every field of a two_component_config against its documented range.
constexpr bool two_component_config_valid(const two_component_config& t) noexcept {
  return t.default_sigma_q8 >= 64 && t.default_sigma_q8 <= 2048 && t.flag_spread_permille >= 0 &&
         t.flag_spread_permille <= 10000 && t.flag_skew_permille >= 0 && t.flag_skew_permille <= 10000 &&
         t.min_separation_permille >= 100 && t.min_separation_permille <= 10000 &&
         t.min_separation_z_permille >= 0 && t.min_separation_z_permille <= 100000 &&
         t.min_gain_z_permille >= 0 && t.min_gain_z_permille <= 100000 && t.one_line_kurtosis_permille >= 0 &&
         t.one_line_kurtosis_permille <= 3000 && t.margin_px >= 0 &&
         t.margin_px <= 8 && t.min_width_regions >= 1 && t.min_width_regions <= 65535;
}

/// Parameters of the DWMF-SS extractor. Grey levels are in data units (DN) of the frame's bit
/// depth: a threshold for 12-bit data is 16 times the 8-bit one.
struct extractor_config {
  /// Mean (box) filter width across the line before the gradient test, odd, 1 = off.
  std::int32_t mean_filter_width_px = 3;
  /// K of equation 7: the smallest grey-level step between neighbouring (filtered) pixels that
  /// opens (rising) or closes (falling) a candidate region, in DN, >= 1.
  std::int32_t gradient_threshold_dn = 12;
  /// Where K comes from: gradient_threshold_dn (fixed) or the frame's noise (automatic).
  threshold_mode k_mode = threshold_mode::fixed;
  /// Automatic K: its lower bound, in DN (scaled by bit depth like K), 1..65535.
  std::int32_t k_min_dn = 3;
  /// Automatic K: K x w >= this multiple of the frame's median step |I[x+w] - I[x]| (about the
  /// pixel noise sigma for white noise), in per-mille, 0..100000.
  std::int32_t k_noise_factor_permille = 5000;
  /// Automatic K: K x w >= this fraction of the frame's contrast (the median over the measured
  /// lines of their largest step), in per-mille, 0..1000; 0 = off. The default 24 % gives K = 12 on
  /// the clean scenario (peak 200 DN, sigma 2 px), the paper's value for bright stripes.
  std::int32_t k_contrast_permille = 240;
  /// Automatic K: every n-th line is measured, its noise at every n-th step (n = 16: 1/256 of
  /// the pixels, 1200 samples on 640 x 480), its contrast at every step (1/16 of the pixels),
  /// 1..max_noise_sample_step.
  std::int32_t noise_sample_step = 16;
  /// Candidate regions wider than this are dropped (the w > 20 rule of equation 14), in px,
  /// 2..max_region_width_limit_px.
  std::int32_t max_region_width_px = 20;
  /// Candidates dimmer than this fraction of the line's brightest candidate are rejected
  /// (equation 14: 10%), in per-mille.
  std::int32_t min_relative_intensity_permille = 100;
  /// Pixels at or above this level are clipped (saturated), in DN; 0 = the full scale of the
  /// frame's bit depth (2^bits - 1). Regions holding one are centred from their flanks.
  std::int32_t saturation_level_dn = 0;
  /// The weight of equation 8's centre of gravity.
  centroid_weight weight = centroid_weight::density;
  /// 0: the centre of gravity spans the whole candidate region (the paper). > 0: only the
  /// brightest pixel of the region and this many pixels on each side, for stripes with a weaker
  /// second line close beside them (the secondary reflection of a transparent adhesive) that
  /// the gradient test cannot separate into a region of its own. In px, 0..max_region_width_limit_px.
  std::int32_t centroid_half_window_px = 0;
  /// How each candidate region is centred (centre_estimator).
  centre_estimator centre = centre_estimator::cog;

  /// zValue of equation 10: the largest offset between a candidate and a neighbouring line's
  /// candidate that counts as continuous, in 1/256 px.
  std::int32_t continuity_offset_q8 = 5 * 256;
  /// Lines on each side searched for continuity (1 = the preceding and the following line).
  std::int32_t continuity_radius_lines = 1;
  /// R of equation 13 in px; 0 = the line length (the paper's "total number of columns").
  std::int32_t history_norm_px = 0;
  /// Weights of equation 14 in per-mille (the paper's 0.1, 0.8, 0.1). Each 0..1000.
  std::int32_t alpha_continuity_permille = 100;
  std::int32_t beta_intensity_permille = 800;
  std::int32_t gamma_history_permille = 100;

  /// Secondary screening: an offset larger than this from the previous point of a run starts a
  /// new (suspect) run, in 1/256 px.
  std::int32_t jump_threshold_q8 = 3 * 256;
  /// Runs spanning fewer lines than this are discarded (minimum continuity length), >= 1.
  std::int32_t min_run_length_lines = 5;
  /// Gaps of at most this many lines inside a run are repaired by equation 15; longer gaps
  /// stay empty. 0 disables repair.
  std::int32_t max_gap_lines = 4;

  spot_policy policy = spot_policy::best;
  /// The end of the line towards which the stripe moves when the surface rises (comes nearer
  /// the camera): what spot_policy::leading_edge looks for. For the default scene's camera,
  /// looking down on a vertical laser with the stripe along the image rows (axis cols), that is
  /// low_x (up the image).
  line_end leading_end = line_end::low_x;
  stripe_axis axis = stripe_axis::rows;

  /// The two-component fit's parameters (used with centre == centre_estimator::two).
  two_component_config two{};
};

/// Checks every field against its documented range: status::ok or status::invalid_argument
/// (also for a centre other than cog in a build with RIDGELINE_ENABLE_CENTRE_FIT 0).
constexpr status validate(const extractor_config& c) noexcept {
  const bool ok =
      c.mean_filter_width_px >= 1 && c.mean_filter_width_px <= max_mean_filter_width_px &&
      (c.mean_filter_width_px % 2) == 1 && c.gradient_threshold_dn >= 1 &&
      c.gradient_threshold_dn <= 65535 &&
      static_cast<std::uint8_t>(c.k_mode) <= static_cast<std::uint8_t>(threshold_mode::automatic) &&
      c.k_min_dn >= 1 && c.k_min_dn <= 65535 && c.k_noise_factor_permille >= 0 &&
      c.k_noise_factor_permille <= 100000 && c.k_contrast_permille >= 0 && c.k_contrast_permille <= 1000 &&
      c.noise_sample_step >= 1 && c.noise_sample_step <= max_noise_sample_step && c.max_region_width_px >= 2 &&
      c.max_region_width_px <= max_region_width_limit_px &&
      c.min_relative_intensity_permille >= 0 && c.min_relative_intensity_permille <= 1000 &&
      c.saturation_level_dn >= 0 && c.saturation_level_dn <= 65535 &&
      c.centroid_half_window_px >= 0 && c.centroid_half_window_px <= max_region_width_limit_px &&
      c.continuity_offset_q8 >= 0 && c.continuity_radius_lines >= 0 &&
      c.continuity_radius_lines <= max_continuity_radius_lines && c.history_norm_px >= 0 &&
      c.alpha_continuity_permille >= 0 && c.alpha_continuity_permille <= 1000 &&
      c.beta_intensity_permille >= 0 && c.beta_intensity_permille <= 1000 &&
      c.gamma_history_permille >= 0 && c.gamma_history_permille <= 1000 &&
      c.jump_threshold_q8 >= 0 && c.min_run_length_lines >= 1 &&
      c.min_run_length_lines <= max_screen_window_lines && c.max_gap_lines >= 0 &&
      c.max_gap_lines <= max_screen_window_lines &&
      static_cast<std::uint8_t>(c.policy) <= static_cast<std::uint8_t>(spot_policy::leading_edge) &&
      static_cast<std::uint8_t>(c.leading_end) <= static_cast<std::uint8_t>(line_end::high_x) &&
      static_cast<std::uint8_t>(c.weight) <= static_cast<std::uint8_t>(centroid_weight::linear) &&
      static_cast<std::uint8_t>(c.centre) <= static_cast<std::uint8_t>(centre_estimator::robust) &&
      (RIDGELINE_ENABLE_CENTRE_FIT || c.centre == centre_estimator::cog) &&
      static_cast<std::uint8_t>(c.axis) <= static_cast<std::uint8_t>(stripe_axis::cols) &&
      two_component_config_valid(c.two);
  return ok ? status::ok : status::invalid_argument;
}

/// The defaults with grey-level thresholds scaled from 8-bit to `bit_depth` bits.
constexpr extractor_config default_config_for_bit_depth(int bit_depth) noexcept {
  extractor_config c{};
  if (bit_depth > 8) {
    c.gradient_threshold_dn <<= (bit_depth - 8);
    c.k_min_dn <<= (bit_depth - 8);
  }
  return c;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CONFIG_HPP
