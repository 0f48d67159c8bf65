// One centre estimator alone, for the size report (scripts/cross-check): the centre of one
// candidate region by the estimator RIDGELINE_FW_CENTRE names (0 cog: region_centroid,
// 1 peak: region_peak_fit, 2 two: detail::region_centre_two, the cog and the two-component fit
// in single precision float, 3 robust: region_halo_fit (the float stripe-plus-halo fit, from
// region_half_level_centre); the values of
// ridgeline::centre_estimator), and nothing else. Linked with --gc-sections, its text is the
// code that estimator costs with what it falls back on (the peak fit and the robust centre call
// region_centroid for saturated or degenerate regions).
#include <cstdint>

#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/centre_fit.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/halo_fit.hpp"

#ifndef RIDGELINE_FW_CENTRE
#error "RIDGELINE_FW_CENTRE: 0 (cog), 1 (peak), 2 (two) or 3 (robust)"
#endif

// The entry point of the image (see cortex-m.ld). The line and the region come from the caller
// so that nothing can be folded; the result goes to a volatile.
volatile std::int32_t ridgeline_centre_q8;

extern "C" void ridgeline_centre_region(const std::uint8_t* line, std::int32_t size_px, std::int32_t first_px,
                                        std::int32_t last_px) {
  const ridgeline::density_weight<std::uint8_t> weight(8);
  ridgeline::subpixel x;
  std::uint32_t peak = 0;
#if RIDGELINE_FW_CENTRE == 0
  const bool ok = ridgeline::region_centroid(line, size_px, first_px, last_px, weight, 255u, x, &peak);
#elif RIDGELINE_FW_CENTRE == 1
  const bool ok = ridgeline::region_peak_fit(line, size_px, first_px, last_px, weight, false, 255u, x, &peak);
#elif RIDGELINE_FW_CENTRE == 2
  static ridgeline::stripe_width_tracker width;
  ridgeline::extractor_config cfg;
  cfg.centre = ridgeline::centre_estimator::two;
  width.reset(cfg.two);
  ridgeline::candidate c;
  ridgeline::candidate_counts counts;
  ridgeline::detail::width_sample sample;
  const bool ok = ridgeline::detail::region_centre_two(line, size_px, first_px, last_px, cfg, weight, 255u, width, c,
                                                      counts, sample);
  x = c.second_x;
  peak = c.second_amplitude_dn;
#elif RIDGELINE_FW_CENTRE == 3
  const bool ok = ridgeline::region_halo_fit(line, size_px, first_px, last_px, weight, 255u, x, &peak);
#else
#error "RIDGELINE_FW_CENTRE: 0 (cog), 1 (peak), 2 (two) or 3 (robust)"
#endif
  ridgeline_centre_q8 = ok ? x.q8 + static_cast<std::int32_t>(peak) : -1;
}
