#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "ridgeline/extract/density_weight.hpp"

using ridgeline::density_weight;
using ridgeline::density_weight_max;

namespace {
// Equation 9 generalised, w(u) = u / (1 - u) up to u = 3/4, continued by its tangent there
// (3 + 16 (u - 3/4)), scaled so that w = 7 is 4096: computed here in double, independently of
// the integer table.
double reference_weight(double value_dn, int bit_depth) {
  const double u = std::fmin(value_dn / std::ldexp(1.0, bit_depth), 1.0);
  const double w = u < 0.75 ? u / (1.0 - u) : 3.0 + 16.0 * (u - 0.75);
  return 4096.0 * w / 7.0;
}
}  // namespace

TEST_CASE("density weight: 8-bit table follows equation 9 below the knee") {
  const density_weight<std::uint8_t> w(8);
  for (int v = 0; v < 256; ++v) {
    CAPTURE(v);
    CHECK(std::fabs(double(w(static_cast<std::uint32_t>(v))) - reference_weight(v, 8)) <= 0.5);
  }
  // Equation 9's own ratio below the knee: w(180) / w(150) = (180/76) / (150/106).
  CHECK(double(w(180)) / double(w(150)) == doctest::Approx((180.0 / 76.0) / (150.0 / 106.0)).epsilon(0.002));
}

TEST_CASE("density weight: bounded, smooth through the knee, monotonic") {
  const density_weight<std::uint8_t> w8(8);
  CHECK(w8(255) <= density_weight_max);
  CHECK(w8(255) > density_weight_max - 40);
  for (std::uint32_t v = 1; v < 256; ++v) CHECK(w8(v) > w8(v - 1));
  // Across the knee (192) the step equals the tangent's: 16 / 256 of w per DN -> 4096 * 16 / 7 / 256.
  CHECK(std::abs(int(w8(193)) - int(w8(192)) - 37) <= 1);
  CHECK(std::abs(int(w8(192)) - int(w8(191)) - 37) <= 2);
  const density_weight<std::uint16_t> w12(12);
  CHECK(std::abs(int(w12(4095)) - int(w8(255))) <= 40);  // same normalised scale (u = 4095/4096 vs 255/256)
  CHECK(w12(5000) == w12(4095));  // out-of-range data is clamped, not read past the table
}

TEST_CASE("density weight: 10, 12 and 16-bit data use the normalised level") {
  for (int bits : {10, 12, 16}) {
    const density_weight<std::uint16_t> w(bits);
    const double full = std::ldexp(1.0, bits);
    for (double u : {0.05, 0.25, 0.5, 0.7}) {
      const auto v = static_cast<std::uint32_t>(u * full);
      CAPTURE(bits);
      CAPTURE(u);
      // The 12-bit index quantises 16-bit data to 1/4096 of full scale.
      const double tol = bits > 12 ? 2.0 : 0.5;
      CHECK(std::fabs(double(w(v)) - reference_weight(v, bits)) <= tol);
    }
  }
}

TEST_CASE("density weight: the table is a compile-time constant") {
  constexpr density_weight<std::uint8_t> w(8);
  static_assert(w(0) == 0, "zero grey level has zero weight");
  static_assert(w(255) <= density_weight_max, "full scale is bounded");
  static_assert(w(100) < w(101), "weights grow with the grey level");
}
