// A user's program: finds the brightest pixel of each row of a small image and keeps the
// positions in a fixed-capacity vector. Exits 0 when every result is as expected.
#include <cstdint>
#include <cstdio>

#include <ridgeline/core/fixed_vector.hpp>
#include <ridgeline/core/image_view.hpp>
#include <ridgeline/core/result.hpp>
#include <ridgeline/core/status.hpp>

static_assert(__cplusplus >= 201703L, "the ridgeline target must bring C++17 with it");

int main() {
  // 3 rows of 5 pixels in rows of 6 (one padding pixel per row).
  static const std::uint8_t pixels[3 * 6] = {
      0, 9, 1, 0, 0, 255,  //
      0, 0, 8, 2, 0, 255,  //
      7, 1, 0, 0, 0, 255,  //
  };
  const auto image = ridgeline::image_view<std::uint8_t>::create(pixels, 5, 3, 6);
  if (!image) return 1;

  ridgeline::fixed_vector<std::int32_t, 2> peaks;  // one too small on purpose
  for (std::int32_t y = 0; y < image->height_px(); ++y) {
    const auto row = image->row(y);
    std::int32_t best = 0;
    for (std::int32_t x = 1; x < row.size_px; ++x)
      if (row[x] > row[best]) best = x;
    (void)peaks.try_push_back(best);
  }
  if (peaks.size() != 2 || peaks[0] != 1 || peaks[1] != 2 || peaks.overflow_count() != 1) return 2;

  const auto bad = ridgeline::image_view<std::uint8_t>::create(pixels, 7, 3, 6);
  if (bad || bad.error() != ridgeline::status::invalid_argument) return 3;

  std::printf("consumer: peaks %d %d, %u lost, stride check: %s\n", static_cast<int>(peaks[0]),
              static_cast<int>(peaks[1]), static_cast<unsigned>(peaks.overflow_count()),
              ridgeline::to_string(bad.error()));
  return 0;
}
