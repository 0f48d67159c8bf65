#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/extract/centroid.hpp"

using namespace ridgeline;

namespace {
std::vector<std::uint8_t> gaussian_line(int n, double x0, double peak, double sigma, double bg, double scale_max = 255) {
  std::vector<std::uint8_t> v(static_cast<std::size_t>(n));
  for (int x = 0; x < n; ++x) {
    const double a = (x - 0.5 - x0) / (sigma * std::sqrt(2.0));
    const double b = (x + 0.5 - x0) / (sigma * std::sqrt(2.0));
    double val = bg + peak * sigma * std::sqrt(2.0 * M_PI) * 0.5 * (std::erf(b) - std::erf(a));
    val = std::fmin(std::round(val), scale_max);
    v[static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(val);
  }
  return v;
}

// The documented formula in double: weights w(I) - w(T) with T the brighter outside neighbour.
double reference_centroid(const std::vector<std::uint8_t>& line, int first, int last) {
  auto w = [](double i) { const double u = i / 256.0; return 4096.0 / 7.0 * (u < 0.75 ? u / (1 - u) : 3 + 16 * (u - 0.75)); };
  const double t = std::fmax(line[static_cast<std::size_t>(first - 1)], line[static_cast<std::size_t>(last + 1)]);
  double sw = 0, swx = 0;
  for (int x = first; x <= last; ++x) {
    const double wf = std::fmax(w(line[static_cast<std::size_t>(x)]) - w(t), 0.0);
    sw += wf;
    swx += wf * x;
  }
  return swx / sw;
}
}  // namespace

TEST_CASE("centroid: integer equation 8 matches the double formula within the weight rounding") {
  const density_weight<std::uint8_t> w(8);
  for (double x0 : {20.0, 20.25, 20.5, 20.73, 21.1}) {
    const auto line = gaussian_line(48, x0, 180, 2.0, 12);
    subpixel c{};
    REQUIRE(region_centroid(line.data(), 48, 15, 26, w, 255, c));
    CAPTURE(x0);
    CHECK(std::fabs(c.px() - reference_centroid(line, 15, 26)) < 1.5 / 256.0);
  }
}

TEST_CASE("centroid: unbiased on a noise-free stripe whatever the sub-pixel phase") {
  const density_weight<std::uint8_t> w(8);
  for (int k = 0; k < 16; ++k) {
    const double x0 = 30.0 + k / 16.0;
    const auto line = gaussian_line(64, x0, 200, 2.0, 10);
    // Region bounds as equation 7 would give them: asymmetric around x0 for most phases.
    subpixel c{};
    REQUIRE(region_centroid(line.data(), 64, static_cast<std::int32_t>(x0) - 5, static_cast<std::int32_t>(x0) + 5, w, 255, c));
    CAPTURE(x0);
    CHECK(std::fabs(c.px() - x0) < 0.03);
  }
}

TEST_CASE("centroid: a clipped stripe still gives its centre") {
  const density_weight<std::uint8_t> w(8);
  for (double x0 : {40.0, 40.3, 40.5, 40.8}) {
    const auto line = gaussian_line(80, x0, 700, 2.0, 10);  // about 6 px clipped at 255
    int sat = 0;
    for (auto v : line) sat += v == 255;
    REQUIRE(sat >= 5);
    subpixel c{};
    REQUIRE(region_centroid(line.data(), 80, 33, 47, w, 255, c));
    CAPTURE(x0);
    CHECK(std::fabs(c.px() - x0) < 0.06);
  }
}

TEST_CASE("centroid: saturated regions use the half-level flank crossings") {
  // Hand-worked: floor T = max(10, 10) = 10, level = (10 + 255 + 1) / 2 = 133.
  // Left: 60 -> 200 between x = 3 and 4: 3 + (133 - 60) / 140. Right: 180 -> 20 between 8 and 9:
  // 8 + (180 - 133) / 160. Centre = mean.
  const std::uint8_t line[12] = {10, 10, 10, 60, 200, 255, 255, 255, 180, 20, 10, 10};
  subpixel c{};
  REQUIRE(region_centroid(line, 12, 3, 9, density_weight<std::uint8_t>(8), 255, c));
  const double expected = 0.5 * ((3 + 73.0 / 140.0) + (8 + 47.0 / 160.0));
  CHECK(std::fabs(c.px() - expected) <= 1.0 / 256);
  // A lower saturation level makes the same region saturated from 200 up.
  subpixel c2{};
  REQUIRE(region_centroid(line, 12, 3, 9, density_weight<std::uint8_t>(8), 200, c2));
  const double level = (10 + 200 + 1) / 2;  // 105
  const double expected2 = 0.5 * ((3 + (level - 60) / 140.0) + (8 + (180 - level) / 160.0));
  CHECK(std::fabs(c2.px() - expected2) <= 1.0 / 256);
}

TEST_CASE("centroid: a region with nothing above its edges is no stripe") {
  const density_weight<std::uint8_t> w(8);
  const std::uint8_t flat[10] = {50, 50, 50, 50, 50, 50, 50, 50, 50, 50};
  subpixel c = subpixel::from_px(3);
  CHECK_FALSE(region_centroid(flat, 10, 2, 7, w, 255, c));
  CHECK(c == subpixel::from_px(3));
}
