// The transparent part's reflection correction alone, for the size report (scripts/cross-check):
// correct_reflection (extract/reflection.hpp) over a frame's points with the default
// configuration, reflection_method::fit (the moments and, beyond their range, the least-squares
// fit in single precision float), and nothing else. Linked with --gc-sections, its text is what
// the correction costs.
#include <cstddef>
#include <cstdint>

#include "ridgeline/extract/reflection.hpp"

volatile std::uint32_t ridgeline_corrected_points;

// The entry point of the image (see cortex-m.ld): the frame and the points come from the caller.
extern "C" void ridgeline_correct_frame(const std::uint8_t* pixels, std::int32_t width_px, std::int32_t height_px,
                                       ridgeline::stripe_point* points, std::size_t count) {
  const auto view = ridgeline::image_view<std::uint8_t>::create(pixels, width_px, height_px, width_px, 8);
  if (!view) return;
  ridgeline::reflection_config cfg;
  cfg.side = ridgeline::reflection_side::after;
  ridgeline::reflection_stats st;
  if (ridgeline::correct_reflection(*view, ridgeline::stripe_axis::cols, points, count, cfg, &st) == ridgeline::status::ok)
    ridgeline_corrected_points = st.corrected_points;
}
