// Test helpers for the simulator tests: owning frames (tests may allocate) and an independent
// model of a pixel-integrated Gaussian.
#ifndef RIDGELINE_TESTS_SIM_SIM_TEST_SUPPORT_HPP
#define RIDGELINE_TESTS_SIM_SIM_TEST_SUPPORT_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ridgeline/sim/stripe_frame.hpp"

namespace sim_test {

using ridgeline::mutable_image_view;
using ridgeline::status;
using ridgeline::sim::stripe_scenario;
using ridgeline::sim::truth_row;

/// An 8-bit image that owns its pixels (for the calibration and scan renderers).
struct owned_image {
  std::int32_t w, h;
  std::vector<std::uint8_t> px;
  owned_image(std::int32_t width, std::int32_t height)
      : w(width), h(height), px(static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {}
  mutable_image_view<std::uint8_t> view() { return mutable_image_view<std::uint8_t>{px.data(), w, h, w, 8}; }
  double at(std::int32_t x, std::int32_t y) const { return px[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)]; }
};

/// A frame that owns its pixels and truth.
template <typename Pixel>
struct owned_frame {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::vector<Pixel> pixels;
  std::vector<truth_row> truth;

  explicit owned_frame(const stripe_scenario& s)
      : width_px(s.width_px), height_px(s.height_px),
        pixels(static_cast<std::size_t>(s.width_px) * static_cast<std::size_t>(s.height_px)),
        truth(static_cast<std::size_t>(s.height_px)) {}

  mutable_image_view<Pixel> view(int bit_depth) {
    return mutable_image_view<Pixel>{pixels.data(), width_px, height_px, width_px, bit_depth};
  }
  status render(const stripe_scenario& s, std::uint64_t seed) {
    return ridgeline::sim::render_stripe_frame<Pixel>(s, seed, view(s.bit_depth), truth.data(),
                                                      truth.size());
  }
  Pixel at(std::int32_t x, std::int32_t y) const {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_px) +
                  static_cast<std::size_t>(x)];
  }
  double value(std::int32_t x, std::int32_t y) const { return static_cast<double>(at(x, y)); }
};

/// The integral of a unit-height Gaussian over [x - 0.5, x + 0.5] by composite Simpson's rule
/// (independent of the erf formula used by the simulator).
inline double simpson_pixel_gaussian(double x_px, double centre_px, double sigma_px) {
  const int n = 200;  // even
  const double a = x_px - 0.5;
  const double h = 1.0 / n;
  double sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double t = (a + i * h - centre_px) / sigma_px;
    const double f = std::exp(-0.5 * t * t);
    sum += (i == 0 || i == n) ? f : (i % 2 ? 4.0 * f : 2.0 * f);
  }
  return sum * h / 3.0;
}

/// Intensity-weighted centroid of (value - background) over [first, last] of row y.
template <typename Pixel>
double centroid_px(const owned_frame<Pixel>& f, std::int32_t y, std::int32_t first,
                   std::int32_t last, double background_dn) {
  double sw = 0.0, swx = 0.0;
  for (std::int32_t x = first < 0 ? 0 : first; x <= last && x < f.width_px; ++x) {
    const double w = f.value(x, y) - background_dn;
    sw += w;
    swx += w * x;
  }
  return swx / sw;
}

}  // namespace sim_test

#endif  // RIDGELINE_TESTS_SIM_SIM_TEST_SUPPORT_HPP
