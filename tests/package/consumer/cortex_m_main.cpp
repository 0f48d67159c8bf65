// A user's Cortex-M firmware in miniature, built by check_library_json.py --cross-cxx from the
// files library.json exports and nothing else: the whole-frame and the streaming extractor on a
// small frame with a stripe down the middle. It is linked for a Cortex-M target, not run (that
// is firmware/cortex-m's job); the link proves no exported header needs a file left out or a
// hosted-only library.
#include <cstdint>

#include <ridgeline/core/image_view.hpp>
#include <ridgeline/extract/extractor.hpp>
#include <ridgeline/extract/stripe_point.hpp>

namespace {

constexpr std::int32_t width_px = 48;
constexpr std::int32_t height_px = 16;
std::uint8_t frame[width_px * height_px];
ridgeline::frame_extractor<std::uint8_t, 64> whole_frame;
ridgeline::stripe_extractor<std::uint8_t> streaming;
ridgeline::stripe_point points[height_px];

}  // namespace

// Read by a debugger; volatile so that the work is not optimised away.
volatile std::int32_t consumer_result;

int main() {
  for (std::int32_t y = 0; y < height_px; ++y)
    for (std::int32_t x = 0; x < width_px; ++x)
      frame[y * width_px + x] = static_cast<std::uint8_t>(x >= 22 && x <= 25 ? 200 : 10);
  const auto image = ridgeline::image_view<std::uint8_t>::create(frame, width_px, height_px, width_px);
  if (!image) return 1;
  if (whole_frame.extract(*image, points, height_px) != ridgeline::status::ok) return 2;

  std::int32_t sum_q8 = 0;
  auto sink = [&sum_q8](std::int32_t, const ridgeline::stripe_point& p) noexcept { sum_q8 += p.x.q8; };
  if (streaming.begin(width_px, 8) != ridgeline::status::ok) return 3;
  for (std::int32_t y = 0; y < height_px; ++y) (void)streaming.push_line(image->row(y), sink);
  (void)streaming.finish(sink);
  consumer_result = sum_q8 + points[0].x.q8;
  return 0;
}
