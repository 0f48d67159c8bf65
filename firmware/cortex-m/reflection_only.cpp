// The transparent part's reflection correction alone, for the size report (scripts/cross-check):
// correct_reflection (extract/reflection.hpp) over a frame's points and their region records
// (extract/region_record.hpp, made by the extractor) with the default
// configuration, reflection_method::fit (the moments and, beyond their range, the least-squares
// fit in single precision float), and nothing else. Linked with --gc-sections, its text is what
// the correction costs.
#include <cstddef>
#include <cstdint>

#include "ridgeline/extract/reflection.hpp"

volatile std::uint32_t ridgeline_corrected_points;

// The entry point of the image (see cortex-m.ld): the points and their records come from the
// caller.
extern "C" void ridgeline_correct_frame(ridgeline::stripe_point* points,
                                       const ridgeline::region_record<ridgeline::region_record_full_samples>* regions,
                                       std::size_t count) {
  ridgeline::reflection_config cfg;
  cfg.side = ridgeline::reflection_side::after;
  ridgeline::reflection_stats st;
  if (ridgeline::correct_reflection(points, regions, count, cfg, &st) == ridgeline::status::ok)
    ridgeline_corrected_points = st.corrected_points;
}
