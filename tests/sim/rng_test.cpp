#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "ridgeline/sim/rng.hpp"

using ridgeline::sim::rng;
using ridgeline::sim::splitmix64_next;

TEST_SUITE_BEGIN("sim");

namespace {

// The published splitmix64 outputs for seed 1234567 (the reference sequence of Vigna's code).
constexpr std::uint64_t splitmix_third(std::uint64_t seed) {
  splitmix64_next(seed);
  splitmix64_next(seed);
  return splitmix64_next(seed);
}
static_assert(splitmix_third(1234567u) == 9817491932198370423ull,
              "splitmix64 must match the reference sequence");

constexpr std::uint64_t xoshiro_first(std::uint64_t seed) {
  rng g(seed);
  return g.next_u64();
}
// Computed by an independent (Python) implementation of splitmix64 seeding + xoshiro256**.
static_assert(xoshiro_first(42u) == 1546998764402558742ull, "xoshiro256** seeding must not change");

}  // namespace

TEST_CASE("sim rng: splitmix64 reference sequence") {
  std::uint64_t st = 1234567u;
  const std::uint64_t expected[] = {6457827717110365317ull, 3203168211198807973ull,
                                    9817491932198370423ull, 4593380528125082431ull,
                                    16408922859458223821ull};
  for (std::uint64_t e : expected) CHECK(splitmix64_next(st) == e);
}

TEST_CASE("sim rng: xoshiro256** sequence is fixed for a seed") {
  rng a(42u);
  CHECK(a.next_u64() == 1546998764402558742ull);
  CHECK(a.next_u64() == 6990951692964543102ull);
  CHECK(a.next_u64() == 12544586762248559009ull);
  CHECK(a.next_u64() == 17057574109182124193ull);
  rng z(0u);
  CHECK(z.next_u64() == 11091344671253066420ull);
  CHECK(z.next_u64() == 13793997310169335082ull);
}

TEST_CASE("sim rng: same seed same stream, different seed different stream") {
  rng a(7u), b(7u), c(8u);
  int differing = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t va = a.next_u64();
    CHECK(va == b.next_u64());
    if (va != c.next_u64()) ++differing;
  }
  CHECK(differing == 1000);
}

TEST_CASE("sim rng: uniform01 lies in [0, 1) with mean 1/2 and variance 1/12") {
  rng g(123u);
  const int n = 200000;
  double sum = 0.0, sum_sq = 0.0, lo = 1.0, hi = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = g.uniform01();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
    sum_sq += u * u;
    lo = u < lo ? u : lo;
    hi = u > hi ? u : hi;
  }
  const double mean = sum / n;
  const double var = sum_sq / n - mean * mean;
  CHECK(mean == doctest::Approx(0.5).epsilon(0.005));
  CHECK(var == doctest::Approx(1.0 / 12.0).epsilon(0.01));
  CHECK(lo < 1e-3);
  CHECK(hi > 1.0 - 1e-3);
}

TEST_CASE("sim rng: uniform_below and uniform_int stay in range and hit every value") {
  rng g(99u);
  int hits[7] = {};
  for (int i = 0; i < 70000; ++i) {
    const std::uint32_t v = g.uniform_below(7u);
    REQUIRE(v < 7u);
    ++hits[v];
  }
  for (int h : hits) CHECK(h == doctest::Approx(10000).epsilon(0.05));
  CHECK(g.uniform_below(0u) == 0u);
  CHECK(g.uniform_below(1u) == 0u);
  for (int i = 0; i < 1000; ++i) {
    const std::int32_t v = g.uniform_int(-3, 4);
    REQUIRE(v >= -3);
    REQUIRE(v <= 4);
  }
  CHECK(g.uniform_int(5, 5) == 5);
  CHECK(g.uniform_int(5, 2) == 5);
  const std::int32_t wide = g.uniform_int(INT32_MIN, INT32_MAX);
  (void)wide;  // must not overflow
}

TEST_CASE("sim rng: normal has mean 0, std 1, light tails, and is reproducible") {
  rng g(2024u);
  const int n = 200000;
  double sum = 0.0, sum_sq = 0.0, sum_4 = 0.0;
  int beyond_3 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = g.normal();
    sum += z;
    sum_sq += z * z;
    sum_4 += z * z * z * z;
    if (std::fabs(z) > 3.0) ++beyond_3;
  }
  const double mean = sum / n;
  const double var = sum_sq / n - mean * mean;
  CHECK(std::fabs(mean) < 0.01);
  CHECK(var == doctest::Approx(1.0).epsilon(0.01));
  CHECK(sum_4 / n == doctest::Approx(3.0).epsilon(0.03));  // kurtosis of a normal
  // P(|z| > 3) = 0.0027
  CHECK(beyond_3 == doctest::Approx(0.0027 * n).epsilon(0.15));

  rng a(5u), b(5u);
  for (int i = 0; i < 101; ++i) CHECK(a.normal(3.0, 2.0) == b.normal(3.0, 2.0));
}

TEST_CASE("sim rng: normal returns pairs, the spare from the same accepted point") {
  // Two successive deviates come from one point (u, v): z1 / z2 == u / v, and after the pair
  // the generator has consumed an even number of uniforms.
  rng g(11u);
  const double z1 = g.normal();
  const double z2 = g.normal();
  rng h(11u);
  double u = 0.0, v = 0.0, r2 = 0.0;
  do {
    u = 2.0 * h.uniform01() - 1.0;
    v = 2.0 * h.uniform01() - 1.0;
    r2 = u * u + v * v;
  } while (r2 >= 1.0 || r2 == 0.0);
  CHECK(z1 == doctest::Approx(u * std::sqrt(-2.0 * std::log(r2) / r2)));
  CHECK(z2 == doctest::Approx(v * std::sqrt(-2.0 * std::log(r2) / r2)));
  CHECK(g.next_u64() == h.next_u64());
}

TEST_SUITE_END();
