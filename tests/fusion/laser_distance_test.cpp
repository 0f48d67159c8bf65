// Tests of fusion/laser_distance.hpp: the two-pass exact distance transform against brute force
// on random masks of random sizes and densities, and its argument checks.
#include <doctest/doctest.h>

#include <cstdint>
#include <vector>

#include "ridgeline/fusion/laser_distance.hpp"
#include "ridgeline/sim/rng.hpp"

namespace laser_distance_test {

using namespace ridgeline;

std::uint32_t brute_force(const std::vector<std::uint8_t>& m, int w, int h, int u, int v) {
  std::uint64_t best = fusion::no_laser_distance2;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (m[static_cast<std::size_t>(y * w + x)]) {
        const std::uint64_t d = static_cast<std::uint64_t>((x - u) * (x - u) + (y - v) * (y - v));
        if (d < best) best = d;
      }
  return static_cast<std::uint32_t>(best);
}

TEST_CASE("squared_laser_distance equals brute force on random masks") {
  sim::rng g(1511);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = g.uniform_int(1, 48), h = g.uniform_int(1, 40);
    const double density = trial % 4 == 0 ? 0.002 : g.uniform(0.0, 0.2);
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(w * h), 0);
    for (auto& b : mask) b = g.uniform01() < density ? static_cast<std::uint8_t>(g.uniform_int(1, 255)) : 0;
    if (trial % 5 == 1) {  // laser-like: one point per row on a slanted line
      for (auto& b : mask) b = 0;
      for (int v = 0; v < h; ++v) mask[static_cast<std::size_t>(v * w + (v * 3 / 2 + trial) % w)] = 1;
    }
    // Strides larger than the width on both sides.
    const std::size_t in_stride = static_cast<std::size_t>(w + trial % 3), out_stride = static_cast<std::size_t>(w + 2);
    std::vector<std::uint8_t> in(in_stride * static_cast<std::size_t>(h), 7);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) in[static_cast<std::size_t>(v) * in_stride + static_cast<std::size_t>(u)] = mask[static_cast<std::size_t>(v * w + u)];
    // The padding bytes of a stride hold 7 (non-zero): they must be ignored.
    std::vector<std::uint32_t> out(out_stride * static_cast<std::size_t>(h), 12345u);
    std::vector<std::int64_t> scratch(fusion::laser_distance_scratch_count(w, h));
    REQUIRE(fusion::squared_laser_distance(in.data(), w, h, in_stride, out.data(), out_stride, scratch.data(),
                                           scratch.size()) == status::ok);
    int wrong = 0;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u)
        if (out[static_cast<std::size_t>(v) * out_stride + static_cast<std::size_t>(u)] != brute_force(mask, w, h, u, v)) ++wrong;
    CHECK_MESSAGE(wrong == 0, "trial " << trial << " (" << w << " x " << h << ")");
    // The padding of the output is not touched.
    if (h > 0) CHECK(out[static_cast<std::size_t>(w)] == 12345u);
  }
}

TEST_CASE("an image without laser pixels is far everywhere; a single pixel gives exact squares") {
  std::vector<std::uint8_t> m(6 * 5, 0);
  std::vector<std::uint32_t> out(6 * 5, 0);
  std::vector<std::int64_t> scratch(fusion::laser_distance_scratch_count(6, 5));
  REQUIRE(fusion::squared_laser_distance(m.data(), 6, 5, 6, out.data(), 6, scratch.data(), scratch.size()) == status::ok);
  for (std::uint32_t d : out) CHECK(d == fusion::no_laser_distance2);
  m[2 * 6 + 4] = 1;
  REQUIRE(fusion::squared_laser_distance(m.data(), 6, 5, 6, out.data(), 6, scratch.data(), scratch.size()) == status::ok);
  CHECK(out[0] == 4u * 4u + 2u * 2u);
  CHECK(out[2 * 6 + 4] == 0u);
  CHECK(out[4 * 6 + 5] == 1u + 4u);
}

TEST_CASE("squared_laser_distance rejects bad arguments without writing") {
  std::vector<std::uint8_t> m(4 * 4, 1);
  std::vector<std::uint32_t> out(4 * 4, 9u);
  std::vector<std::int64_t> scratch(fusion::laser_distance_scratch_count(4, 4));
  CHECK(fusion::squared_laser_distance(m.data(), 0, 4, 4, out.data(), 4, scratch.data(), scratch.size()) == status::invalid_argument);
  CHECK(fusion::squared_laser_distance(m.data(), 4, 4, 3, out.data(), 4, scratch.data(), scratch.size()) == status::invalid_argument);
  CHECK(fusion::squared_laser_distance(m.data(), 4, 4, 4, out.data(), 3, scratch.data(), scratch.size()) == status::invalid_argument);
  CHECK(fusion::squared_laser_distance(m.data(), 4, 4, 4, out.data(), 4, scratch.data(), scratch.size() - 1) == status::invalid_argument);
  CHECK(fusion::squared_laser_distance(nullptr, 4, 4, 4, out.data(), 4, scratch.data(), scratch.size()) == status::invalid_argument);
  CHECK(fusion::squared_laser_distance(m.data(), 40000, 4, 40000, out.data(), 40000, scratch.data(), scratch.size()) == status::invalid_argument);
  for (std::uint32_t d : out) CHECK(d == 9u);
}

}  // namespace laser_distance_test
