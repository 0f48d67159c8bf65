// Tests of fusion/anchor.hpp: the line weights, the row interpolation against a direct
// computation on random rows, the limits, and the column fill.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "ridgeline/fusion/anchor.hpp"
#include "ridgeline/sim/rng.hpp"

namespace anchor_test {

using namespace ridgeline;

static_assert(fusion::line_weights(0.0f, 5.0f).left == 1.0f, "weight 1 on the left line");
static_assert(fusion::line_weights(5.0f, 0.0f).right == 1.0f, "weight 1 on the right line");
static_assert(fusion::line_weights(1.0f, 3.0f).left == 0.75f, "the nearer line weighs more");

TEST_CASE("line weights sum to 1 and fall linearly with the distance") {
  sim::rng g(1521);
  for (int i = 0; i < 200; ++i) {
    const float dl = static_cast<float>(g.uniform(0.0, 50.0)), dr = static_cast<float>(g.uniform(0.0, 50.0));
    const fusion::pair_weights w = fusion::line_weights(dl, dr);
    CHECK(w.left + w.right == doctest::Approx(1.0f));
    CHECK(w.left * (dl + dr) == doctest::Approx(dr).epsilon(1e-5));
    CHECK(w.left >= 0.0f);
    CHECK(w.right >= 0.0f);
  }
  const fusion::pair_weights both0 = fusion::line_weights(0.0f, 0.0f);
  CHECK(both0.left == 1.0f);
}

TEST_CASE("interpolate_row reproduces a linear residual between lines and the line values on them") {
  sim::rng g(1522);
  for (int trial = 0; trial < 30; ++trial) {
    const int w = g.uniform_int(20, 200);
    const int count = g.uniform_int(2, 12);
    std::vector<fusion::row_sample> s(static_cast<std::size_t>(count));
    const double a = g.uniform(-1.0, 1.0), b = g.uniform(-0.01, 0.01);
    for (auto& q : s) {
      q.x_px = static_cast<float>(g.uniform(0.0, w - 1.0));
      q.value = static_cast<float>(a + b * q.x_px);  // a linear residual is reproduced exactly
    }
    fusion::sort_row_samples(s.data(), s.size());
    for (std::size_t i = 1; i < s.size(); ++i) REQUIRE(s[i - 1].x_px <= s[i].x_px);
    fusion::anchor_limits lim;
    lim.max_gap_px = 1e6f;
    lim.max_extrapolation_px = 0.0f;
    std::vector<float> out(static_cast<std::size_t>(w));
    REQUIRE(fusion::interpolate_row(s.data(), s.size(), w, out.data(), lim) == status::ok);
    for (int u = 0; u < w; ++u) {
      const bool inside = u >= s.front().x_px && u <= s.back().x_px;
      if (inside) {
        CHECK(out[static_cast<std::size_t>(u)] == doctest::Approx(a + b * u).epsilon(1e-4));
      } else {
        CHECK(std::isnan(out[static_cast<std::size_t>(u)]));
      }
    }
  }
}

TEST_CASE("interpolate_row: gaps, extrapolation and non-finite samples") {
  // Lines at 2 and 30 with values 1 and 3; gap limit 20 so they are not bridged.
  std::vector<fusion::row_sample> s = {{2.0f, 1.0f}, {10.0f, NAN}, {30.0f, 3.0f}};
  fusion::anchor_limits lim;
  lim.max_gap_px = 20.0f;
  lim.max_extrapolation_px = 4.0f;
  std::vector<float> out(40);
  REQUIRE(fusion::interpolate_row(s.data(), s.size(), 40, out.data(), lim) == status::ok);
  CHECK(out[0] == 1.0f);   // 2 px before the first line: held
  CHECK(out[6] == 1.0f);   // 4 px after it
  CHECK(std::isnan(out[7]));
  CHECK(std::isnan(out[16]));
  CHECK(out[26] == 3.0f);
  CHECK(out[34] == 3.0f);
  CHECK(std::isnan(out[35]));
  lim.max_gap_px = 28.0f;  // now bridged: linear from 1 at 2 to 3 at 30, the NaN sample skipped
  REQUIRE(fusion::interpolate_row(s.data(), s.size(), 40, out.data(), lim) == status::ok);
  CHECK(out[16] == doctest::Approx(2.0f));
  CHECK(fusion::interpolate_row(s.data(), s.size(), 0, out.data(), lim) == status::invalid_argument);
  lim.max_gap_px = -1.0f;
  CHECK(fusion::interpolate_row(s.data(), s.size(), 40, out.data(), lim) == status::invalid_argument);
  // No samples at all: every pixel unknown.
  lim.max_gap_px = 10.0f;
  REQUIRE(fusion::interpolate_row(nullptr, 0, 40, out.data(), lim) == status::ok);
  for (float v : out) CHECK(std::isnan(v));
}

TEST_CASE("fill_columns interpolates unknown rows between known ones and keeps the known values") {
  const int w = 7, h = 30;
  const std::size_t stride = 9;
  std::vector<float> f(stride * h, NAN), truth(stride * h, 0.0f);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) truth[static_cast<std::size_t>(v) * stride + static_cast<std::size_t>(u)] = 0.5f * u + 0.25f * v;
  // Known rows 3, 9, 10 and 25 (a gap of 15 between 10 and 25).
  for (int v : {3, 9, 10, 25})
    for (int u = 0; u < w; ++u) f[static_cast<std::size_t>(v) * stride + static_cast<std::size_t>(u)] = truth[static_cast<std::size_t>(v) * stride + static_cast<std::size_t>(u)];
  fusion::anchor_limits lim;
  lim.max_gap_px = 10.0f;
  lim.max_extrapolation_px = 3.0f;
  REQUIRE(fusion::fill_columns(f.data(), w, h, stride, lim) == status::ok);
  auto at = [&](int v, int u) { return f[static_cast<std::size_t>(v) * stride + static_cast<std::size_t>(u)]; };
  auto t = [&](int v, int u) { return truth[static_cast<std::size_t>(v) * stride + static_cast<std::size_t>(u)]; };
  for (int u = 0; u < w; ++u) {
    CHECK(std::isnan(at(0, u)) == false);  // 3 rows above row 3: extrapolated (held)
    CHECK(at(0, u) == t(3, u));
    for (int v = 4; v < 9; ++v) CHECK(at(v, u) == doctest::Approx(t(v, u)));
    CHECK(at(12, u) == t(10, u));  // gap 15 > 10: held from the nearer known row
    CHECK(std::isnan(at(17, u)));  // 7 from 10 and 8 from 25: beyond the extrapolation
    CHECK(at(23, u) == t(25, u));
    CHECK(at(28, u) == t(25, u));
    CHECK(std::isnan(at(29, u)));
    CHECK(at(9, u) == t(9, u));
  }
  CHECK(std::isnan(f[7]));  // the stride's padding is not touched
  CHECK(fusion::fill_columns(f.data(), w, h, 3, lim) == status::invalid_argument);
}

}  // namespace anchor_test
