// ridgeline: all candidate regions of one line (equation 7) with their centres (equations 8, 9).
#ifndef RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP
#define RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP

#include <cstdint>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/candidate.hpp"
#include "ridgeline/extract/centre_fit.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"
#include "ridgeline/extract/halo_fit.hpp"
#include "ridgeline/extract/two_component.hpp"

namespace ridgeline {

/// What the candidate search of one line dropped, counted.
struct candidate_counts {
  std::uint32_t regions_too_wide = 0;  ///< regions wider than max_region_width_px (eq. 14, w > 20)
  std::uint32_t regions_flat = 0;      ///< regions with no weight above their edges
  std::uint32_t dropped_full = 0;      ///< regions lost because the candidate buffer was full
  /// centre_estimator::two: regions flagged (wider than, or skewed against, the single stripe)
  /// and so fitted with two components (not drops: they are kept, with one or two centres).
  std::uint32_t two_fitted = 0;
  /// Of those, the regions resolved into two components (the others kept their cog centre).
  std::uint32_t two_resolved = 0;

  constexpr void add(const candidate_counts& o) noexcept {
    regions_too_wide += o.regions_too_wide;
    regions_flat += o.regions_flat;
    dropped_full += o.dropped_full;
    two_fitted += o.two_fitted;
    two_resolved += o.two_resolved;
  }
};

namespace detail {

/// Keeps the buffer in x order; when full, the dimmest candidate makes room for a brighter one
/// (so that noise cannot push the stripe out) and one drop is counted either way.
inline void insert_candidate(vector_ref<candidate>& out, const candidate& c,
                             candidate_counts& counts) noexcept {
  if (out.full()) {
    ++counts.dropped_full;
    std::size_t weakest = 0;
    for (std::size_t i = 1; i < out.size(); ++i)
      if (out[i].peak_dn < out[weakest].peak_dn) weakest = i;
    if (out.size() == 0 || out[weakest].peak_dn >= c.peak_dn) return;
    for (std::size_t i = weakest; i + 1 < out.size(); ++i) out[i] = out[i + 1];
    out.pop_back();
  }
  store_candidate(c, out.unchecked_push_back(candidate{}));  // not `= c`: store_candidate's comment
  // Regions arrive in x order except after a replacement: restore order by one insertion step.
  for (std::size_t i = out.size() - 1; i > 0 && out[i].x < out[i - 1].x; --i) {
    const candidate t = out[i];
    out[i] = out[i - 1];
    out[i - 1] = t;
  }
}

/// The centre of region [b, d] of `line` as the configuration asks, over the brightest pixel
/// +- centroid_half_window_px when that is > 0 (the first of equal brightest pixels), else over
/// the whole region, by cfg.centre: cog (and two, whose fit region_centre_two adds on top) the centre of gravity of
/// equation 8 (region_centroid), peak the Gaussian log fit (region_peak_fit, its weights by
/// cfg.weight), robust the stripe-plus-halo fit from the half-level crossing midpoint (region_halo_fit). Both the
/// line extractor and the column stream centre their regions here. False: nothing above the
/// region's floor. With RIDGELINE_ENABLE_CENTRE_FIT 0 only cog is compiled in.
template <typename Pixel>
constexpr bool region_centre(const Pixel* line, std::int32_t size_px, std::int32_t b, std::int32_t d,
                             const extractor_config& cfg, density_weight<Pixel> weight, std::uint32_t saturation_dn,
                             subpixel& out, std::uint32_t* peak) noexcept {
  std::int32_t cb = b, cd = d;
  if (cfg.centroid_half_window_px > 0) {
    std::int32_t p = b;
    for (std::int32_t x = b + 1; x <= d; ++x)
      if (line[x] > line[p]) p = x;
    cb = p - cfg.centroid_half_window_px > b ? p - cfg.centroid_half_window_px : b;
    cd = p + cfg.centroid_half_window_px < d ? p + cfg.centroid_half_window_px : d;
  }
  switch (cfg.centre) {
#if RIDGELINE_ENABLE_CENTRE_FIT
    case centre_estimator::peak:
      return region_peak_fit(line, size_px, cb, cd, weight, cfg.weight == centroid_weight::linear, saturation_dn,
                             out, peak);
    case centre_estimator::robust:
      return region_halo_fit(line, size_px, cb, cd, weight, saturation_dn, out, peak);
#else
    case centre_estimator::peak:    // validate() rejects both in this build
    case centre_estimator::robust:
#endif
    case centre_estimator::cog:
    case centre_estimator::two:  // region_centre_two starts from this centre
      break;
  }
  return region_centroid(line, size_px, cb, cd, weight, saturation_dn, out, peak);
}

/// The width measurement one line offers stripe_width_tracker: its brightest region (by height
/// above the window's floor; the first of equal ones), when that region is not clipped, stands
/// at least 4 K (K = gradient_threshold_dn) above its floor (not a noise blob) and is one line:
/// either it looks single against the width in use (not flagged), or it was flagged and its
/// fit found one line of another width (two_fit_outcome::one_line; so a stripe wider than the
/// width in use, or than the default, is measured and not flagged for ever). A region resolved
/// into two, or flagged for its skew, is no sample. Only the brightest: a separate, dimmer
/// second line (a reflection far enough to have its own region, often wider) must not pull the
/// median.
struct width_sample {
  std::uint32_t height_dn = 0;  ///< the line's brightest region so far
  region_shape shape{};         ///< its shape
  bool measurable = false;      ///< it is bright enough and unclipped (the line offers a sample)
  bool usable = false;          ///< it is one line too (then add it at the line's end)

  void add_to(stripe_width_tracker& t) const noexcept {
    if (measurable) t.offer();
    if (usable) t.add(single_sigma_px(shape));
  }
};

/// centre_estimator::two for region [b, d] of `line`: the region's centre as region_centre
/// gives it (cog), then, over the region widened by cfg.two.margin_px (at most
/// mean_filter_width_px / 2 + 1) on each side, its shape (measure_region_shape). Then:
/// - a clipped region (a pixel at or above saturation_dn) keeps its cog centre (the model does
///   not hold on clipped pixels);
/// - a region whose spread is within (1 + flag_spread) of what a lone stripe of the width in use
///   (width.sigma_px()) shows in the same window (single_spread_px2) and whose |skewness| is
///   within flag_skew keeps its cog centre;
/// - a region flagged for its width alone whose kurtosis is within one_line_kurtosis_permille
///   of a lone stripe's (floor_cut_kurtosis at its own width) is one wider line: cog, no fit;
/// - any other region is fitted (fit_two_components; ++counts.two_fitted; the comparison with
///   one line of free width, min_gain_z_permille, only for a region that is not skewed: one
///   Gaussian line is symmetric, and the comparison doubles the fit's cost): resolved, out.x is
///   the brighter component's centre and out.second_x the other's, with their heights
///   (++counts.two_resolved); any other outcome keeps the cog centre.
/// Every region is offered as the line's width sample (`sample`, see width_sample).
/// out.x, peak_dn (via region_centre), second_x, amplitude_dn and second_amplitude_dn are set;
/// first_px and width_px are the caller's. False: nothing above the region's floor.
template <typename Pixel>
inline bool region_centre_two(const Pixel* line, std::int32_t size_px, std::int32_t b, std::int32_t d,
                              const extractor_config& cfg, density_weight<Pixel> weight, std::uint32_t saturation_dn,
                              const stripe_width_tracker& width, candidate& out, candidate_counts& counts,
                              width_sample& sample) noexcept {
  std::uint32_t peak = 0;
  if (!region_centre(line, size_px, b, d, cfg, weight, saturation_dn, out.x, &peak)) return false;
  out.peak_dn = static_cast<std::uint16_t>(peak);
  out.second_x = out.x;
  out.amplitude_dn = 0;
  out.second_amplitude_dn = 0;
  const std::int32_t h = cfg.mean_filter_width_px / 2;
  const std::int32_t m = cfg.two.margin_px < h + 1 ? cfg.two.margin_px : h + 1;
  const std::int32_t lo = b - m > 0 ? b - m : 0;
  const std::int32_t hi = d + m < size_px - 1 ? d + m : size_px - 1;
  region_shape sh{};
  if (!measure_region_shape(line, size_px, lo, hi, sh)) return true;
  const std::uint32_t height = sh.peak_dn - sh.floor_dn;
  out.amplitude_dn = static_cast<std::uint16_t>(height);
  const bool clipped = peak >= saturation_dn;
  const bool skewed = std::fabs(sh.skew()) > static_cast<float>(cfg.two.flag_skew_permille) / 1000.0f;
  const bool brightest = height > sample.height_dn;
  const bool measurable = !clipped && height >= 4u * static_cast<std::uint32_t>(cfg.gradient_threshold_dn);
  if (brightest) {
    sample.height_dn = height;
    sample.shape = sh;
    sample.measurable = measurable;
    sample.usable = false;
  }
  if (clipped) return true;
  const float ref = single_spread_px2(sh, width.sigma_px());
  const bool wide = sh.spread_px2 > ref * (1.0f + static_cast<float>(cfg.two.flag_spread_permille) / 1000.0f);
  if (!wide && !skewed) {
    sample.usable = sample.usable || (brightest && measurable);
    return true;
  }
  // Wide but symmetric, and as peaked as one line: one wider line, without a fit.
  if (!skewed && cfg.two.one_line_kurtosis_permille > 0) {
    const float own = single_sigma_px(sh);
    const float expected = detail::floor_cut_kurtosis_u(detail::floor_cut_u(sh, own * own));
    if (sh.kurtosis() >= expected - static_cast<float>(cfg.two.one_line_kurtosis_permille) / 1000.0f) {
      if (brightest && measurable) sample.usable = true;
      return true;
    }
  }
  ++counts.two_fitted;
  const two_fit f = fit_two_components(line, size_px, lo, hi, width.sigma_px(), sh, ref,
                                       static_cast<float>(cfg.two.min_separation_permille) / 1000.0f,
                                       static_cast<float>(cfg.two.min_separation_z_permille) / 1000.0f,
                                       skewed ? 0.0f : static_cast<float>(cfg.two.min_gain_z_permille) / 1000.0f);
  // One line of another width than the one in use: a measurement of the stripe's width (how
  // the width follows a stripe that became wider than the one in use, or the default).
  if (f.outcome == two_fit_outcome::one_line && brightest && measurable) sample.usable = true;
  if (!f.resolved()) return true;
  ++counts.two_resolved;
  auto dn = [](float a) noexcept {
    return static_cast<std::uint16_t>(a >= 65535.0f ? 65535.0f : (a > 0.0f ? a + 0.5f : 0.0f));
  };
  out.x = f.m1;
  out.second_x = f.m2;
  out.amplitude_dn = dn(f.a1_dn);
  out.second_amplitude_dn = dn(f.a2_dn);
  return true;
}

template <typename Pixel>
struct region_builder {
  enum class phase : std::uint8_t { idle, rising, falling };

  const Pixel* line;
  std::int32_t size_px;
  const extractor_config& cfg;  // the widest region, and how regions are centred (region_centre)
  std::uint32_t saturation_dn;
  density_weight<Pixel> weight;
  vector_ref<candidate>& out;
  candidate_counts& counts;
  stripe_width_tracker* width_tracker;  // centre_estimator::two's width; null: centred as cog
  phase state = phase::idle;
  width_sample sample{};  // the line's width measurement (centre_estimator::two)
  std::int32_t b = 0;
  std::int32_t d = 0;

  void emit() noexcept {
    state = phase::idle;
    const std::int32_t width = d - b + 1;
    if (width > cfg.max_region_width_px) {
      ++counts.regions_too_wide;
      return;
    }
    if (RIDGELINE_ENABLE_CENTRE_FIT != 0 && cfg.centre == centre_estimator::two && width_tracker != nullptr) {
      candidate c{};
      if (!region_centre_two(line, size_px, b, d, cfg, weight, saturation_dn, *width_tracker, c, counts, sample)) {
        ++counts.regions_flat;
        return;
      }
      c.first_px = b;
      c.width_px = static_cast<std::uint16_t>(width);
      insert_candidate(out, c, counts);
      return;
    }
    subpixel x{};
    std::uint32_t peak = 0;
    if (!region_centre(line, size_px, b, d, cfg, weight, saturation_dn, x, &peak)) {
      ++counts.regions_flat;
      return;
    }
    // Every field given: no zeroing first (a call to memset at -Os on Cortex-M).
    insert_candidate(out, candidate{x, b, static_cast<std::uint16_t>(width), static_cast<std::uint16_t>(peak), x, 0, 0},
                     counts);
  }
  // I_b - I_a >= K at a = x - 1, b = x.
  void rising(std::int32_t x) noexcept {
    if (state == phase::falling) emit();
    if (state == phase::idle) {
      b = x;
      state = phase::rising;
    } else if (x - b >= cfg.max_region_width_px) {
      b = x;  // a rise that never fell within the widest region: start again here
    }
  }
  // I_d - I_e >= K at d = x - 1, e = x.
  void falling(std::int32_t x) noexcept {
    if (state == phase::rising) {
      d = x - 1;
      state = phase::falling;
    } else if (state == phase::falling) {
      if (x - 1 - b < cfg.max_region_width_px) {
        d = x - 1;  // the fall goes on
      } else {
        emit();  // a late fall belongs to no rise
      }
    }
  }
  // A run of rising steps at x0 .. x1 (consecutive), as rising(x) for each: after the first,
  // the region is rising and only restarts where a rise outlasts the widest region.
  void rising_run(std::int32_t x0, std::int32_t x1) noexcept {
    rising(x0);
    while (x1 - b >= cfg.max_region_width_px) b += cfg.max_region_width_px;
  }
  // A run of falling steps at x0 .. x1, as falling(x) for each: the fall goes on up to
  // x = b + max_region_width_px, and a later one emits the region (then, idle, the rest of the
  // run does nothing).
  void falling_run(std::int32_t x0, std::int32_t x1) noexcept {
    if (state == phase::idle) return;
    if (state == phase::rising) {
      d = x0 - 1;
      state = phase::falling;
      ++x0;
    }
    if (x0 > x1) return;
    const std::int32_t last = b + cfg.max_region_width_px;  // the last x that continues the fall
    if (x1 <= last) {
      d = x1 - 1;
      return;
    }
    if (x0 <= last) d = last - 1;
    emit();
  }
  /// The events of one word of samples: bit k of `rising` / `falling` is a step at x_base + k
  /// (the two masks disjoint), taken in x order a run of equal steps at a time (the stripe's
  /// flanks are runs of several samples each).
  template <typename Mask>
  void events(std::int32_t x_base, Mask rising_bits, Mask falling_bits) noexcept {
    static_assert(sizeof(Mask) >= sizeof(unsigned), "event masks are unsigned words of 32 or 64 bits");
    constexpr int width = static_cast<int>(8 * sizeof(Mask));
    Mask bits = rising_bits | falling_bits;
    while (bits != 0) {
      const int k = mask_ctz(bits);
      const bool up = ((rising_bits >> k) & 1u) != 0;
      const Mask run = (up ? rising_bits : falling_bits) >> k;
      const int n = ~run == 0 ? width - k : mask_ctz(static_cast<Mask>(~run));
      const Mask span = n >= width ? static_cast<Mask>(~Mask{0}) : static_cast<Mask>((Mask{1} << n) - 1u);
      bits &= static_cast<Mask>(~(span << k));
      if (up) rising_run(x_base + k, x_base + k + n - 1);
      else falling_run(x_base + k, x_base + k + n - 1);
    }
  }
  void finish() noexcept {
    if (state == phase::falling) emit();
    state = phase::idle;
    // Only centre_estimator::two fills the sample (region_centre_two); a cog-only build has none.
    if (RIDGELINE_ENABLE_CENTRE_FIT != 0 && width_tracker != nullptr) sample.add_to(*width_tracker);
  }
};

}  // namespace detail

/// Finds the candidate regions of one line and appends their centres to `out` in x order
/// (`out` is cleared first; its overflow_count() is not used: drops are in `counts`).
///
/// The mean filter of width w = cfg.mean_filter_width_px is applied implicitly: the step between
/// neighbouring w-wide box means is (I[x+h] - I[x-1-h]) / w, so equation 7's test becomes
/// I[x+h] - I[x-1-h] >= K*w on raw pixels, exact in integers and with no filtered copy of the
/// line. Region bounds are in the filtered line's coordinates; the centroid reads raw pixels
/// (a box filter adds nothing to a linear centre of gravity and would blur the peak that
/// equation 9 emphasises).
///
/// `saturation_dn` is the level at which pixels count as clipped (see centroid.hpp).
/// `gradient_threshold_dn` is K (the automatic threshold's value, or cfg.gradient_threshold_dn
/// as the overload without it passes), >= 1.
/// `width`: for cfg.centre == centre_estimator::two, the single stripe's width in use and the
/// frame's measurement of it (detail::region_centre_two); null: such regions are centred as
/// cog (second_x = x, amplitudes 0). Unused for the other estimators.
/// Preconditions: validate(cfg) == ok, `line` holds `size_px` pixels.
template <typename Pixel>
inline void find_candidates(const Pixel* line, std::int32_t size_px, const extractor_config& cfg,
                            std::int32_t gradient_threshold_dn, density_weight<Pixel> weight,
                            std::uint32_t saturation_dn, vector_ref<candidate>& out,
                            candidate_counts& counts, stripe_width_tracker* width = nullptr) noexcept {
  out.clear();
  const std::int32_t w = cfg.mean_filter_width_px;
  const std::int32_t h = w / 2;
  const std::int32_t kw = gradient_threshold_dn * w;
  // Samples x = h + 1 ... size_px - 1 - h compare box sums that lie wholly inside the line.
  const std::int32_t count = size_px - w;
  if (count <= 0) return;
  if (kw > static_cast<std::int32_t>((1u << (8 * sizeof(Pixel))) - 1u)) return;  // no step that large

  detail::region_builder<Pixel> rb{line, size_px, cfg, saturation_dn, weight, out, counts, width};
  const Pixel* hi = line + w;  // hi[j] = I[x + h] for x = h + 1 + j
  const Pixel* lo = line;      // lo[j] = I[x - 1 - h]
  const std::int32_t x0 = h + 1;
  // Events in x order: words come in increasing j, and rising and falling bits are disjoint;
  // the region builder takes them a run of equal steps at a time.
  detail::scan_events(hi, lo, count, kw, [&](std::int32_t j_base, auto rising, auto falling) noexcept {
    rb.events(x0 + j_base, rising, falling);
  });
  rb.finish();
}

/// find_candidates with K = cfg.gradient_threshold_dn (threshold_mode::fixed).
template <typename Pixel>
inline void find_candidates(const Pixel* line, std::int32_t size_px, const extractor_config& cfg,
                            density_weight<Pixel> weight, std::uint32_t saturation_dn,
                            vector_ref<candidate>& out, candidate_counts& counts,
                            stripe_width_tracker* width = nullptr) noexcept {
  find_candidates(line, size_px, cfg, cfg.gradient_threshold_dn, weight, saturation_dn, out, counts, width);
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP
