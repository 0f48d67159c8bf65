// The extractor alone, for the size report: one stripe_extractor<std::uint8_t> and push_line()
// with a sink, and nothing else (no start-up code, no output). Linked with --gc-sections, its
// text is the code a firmware pays for extraction, its bss the extractor's state.
#include <cstdint>

#include "profile_format.hpp"

#if !RIDGELINE_ENABLE_CENTRE_FIT
// ridgeline_extractor_only_cog.elf (CMakeLists.txt): the same with the centre estimators of
// extract/centre_fit.hpp compiled out, the size report's "cog only" column. Such a build must
// reject them, as a value, not centre with cog in their place.
namespace {
constexpr ridgeline::extractor_config with_centre(ridgeline::centre_estimator e) noexcept {
  ridgeline::extractor_config c{};
  c.centre = e;
  return c;
}
}  // namespace
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::peak)) == ridgeline::status::invalid_argument,
              "a build without the centre fits rejects the peak estimator");
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::robust)) ==
                  ridgeline::status::invalid_argument,
              "a build without the centre fits rejects the robust estimator");
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::cog)) == ridgeline::status::ok,
              "cog is always there");
#endif

namespace {
ridgeline_fw::extractor_type extractor;
}

// The entry point of the image (see cortex-m.ld). The results go to a volatile so that the
// compiler cannot drop the work; the line comes from the caller so it cannot be folded.
volatile std::int32_t ridgeline_checksum;

extern "C" void ridgeline_extract_lines(const std::uint8_t* pixels, std::int32_t width_px,
                                        std::int32_t height_px) {
  auto sink = [](std::int32_t row, const ridgeline::stripe_point& p) noexcept {
    ridgeline_checksum = ridgeline_checksum + row + p.x.q8 + p.peak + p.width_px;
  };
  (void)extractor.configure(ridgeline_fw::firmware_config());
  (void)extractor.begin(width_px, 8);
  for (std::int32_t y = 0; y < height_px; ++y)
    (void)extractor.push_line(ridgeline::line_view<std::uint8_t>{pixels + y * width_px, width_px}, sink);
  (void)extractor.finish(sink);
}
