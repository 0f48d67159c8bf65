// Tests of the fixed-point Steger baseline. Frames are synthesised here (pixel-integrated
// Gaussian stripes via std::erf, optional Gaussian noise), and a plain double-precision Steger
// (textbook sampled Gaussian derivative kernels, full Hessian at every pixel, no pre-filter) is
// implemented here as the independent reference.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/extract/steger.hpp"

using ridgeline::image_view;
using ridgeline::point_source;
using ridgeline::status;
using ridgeline::steger_config;
using ridgeline::steger_frame;
using ridgeline::steger_scratch;
using ridgeline::stripe_axis;
using ridgeline::stripe_point;

// The file's names in a namespace of their own: the unity builds put several test files in one
// translation unit (tests/CMakeLists.txt).
namespace steger_test {

namespace {

const double pi = std::acos(-1.0);

template <typename Pixel>
struct frame {
  int w = 0, h = 0;
  std::vector<Pixel> px;
  frame(int width, int height) : w(width), h(height), px(static_cast<std::size_t>(width * height)) {}
  Pixel& at(int x, int y) { return px[static_cast<std::size_t>(y * w + x)]; }
  Pixel at(int x, int y) const { return px[static_cast<std::size_t>(y * w + x)]; }
  image_view<Pixel> view(int bit_depth = static_cast<int>(sizeof(Pixel) * 8)) const {
    return image_view<Pixel>(px.data(), w, h, w, bit_depth);
  }
  frame transposed() const {
    frame t(h, w);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) t.at(y, x) = at(x, y);
    return t;
  }
};

/// A straight stripe crossing every row: centre x_c(y) = x0 + slope * y, Gaussian profile of
/// sigma across the stripe (so sigma * sqrt(1 + slope^2) along a row), integrated over each
/// pixel's width along the row, continuous peak amp over bg, plus Gaussian noise.
template <typename Pixel>
frame<Pixel> stripe_frame(int w, int h, double x0, double slope, double sigma, double amp, double bg,
                          double noise_sigma = 0.0, unsigned seed = 1) {
  frame<Pixel> f(w, h);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_sigma > 0 ? noise_sigma : 1.0);
  const double sx = sigma * std::sqrt(1.0 + slope * slope);
  const double k = 1.0 / (std::sqrt(2.0) * sx);
  const double scale = amp * std::sqrt(2.0 * pi) * sx;
  const double vmax = static_cast<double>((1u << (sizeof(Pixel) * 8)) - 1u);
  for (int y = 0; y < h; ++y) {
    const double c = x0 + slope * y;
    for (int x = 0; x < w; ++x) {
      double v = bg + scale * 0.5 * (std::erf((x + 0.5 - c) * k) - std::erf((x - 0.5 - c) * k));
      if (noise_sigma > 0) v += noise(rng);
      v = std::fmin(std::fmax(std::round(v), 0.0), vmax);
      f.at(x, y) = static_cast<Pixel>(v);
    }
  }
  return f;
}

/// Textbook Steger in double precision, axis rows. Returns per row the crossing x, or NaN.
/// Same acceptance rules as the library (documented there): eigenvalue below -min_curvature,
/// of the larger magnitude, normal within 45 degrees of the row, |t n| <= 1/2 per component,
/// most negative eigenvalue per row, x = x_pixel + t / n_x. Edges replicated. The kernels'
/// only difference from the library's: no zero-sum correction of g'' (fine on a dark background).
template <typename Pixel>
std::vector<double> reference_steger(const frame<Pixel>& f, double sigma, double min_curvature,
                                     double max_offset = 0.5) {
  const int hw = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> g0(static_cast<std::size_t>(2 * hw + 1)), g1(g0.size()), g2(g0.size());
  for (int k = -hw; k <= hw; ++k) {
    const double g = std::exp(-k * k / (2 * sigma * sigma)) / (std::sqrt(2 * pi) * sigma);
    g0[static_cast<std::size_t>(k + hw)] = g;
    g1[static_cast<std::size_t>(k + hw)] = -k / (sigma * sigma) * g;
    const double s2 = sigma * sigma;
    g2[static_cast<std::size_t>(k + hw)] = (k * k / (s2 * s2) - 1 / s2) * g;
  }
  auto clampi = [](int i, int n) { return i < 0 ? 0 : (i >= n ? n - 1 : i); };
  // (I * kx * ky)(x, y) = sum I(x - i, y - j) kx(i) ky(j): a true convolution.
  auto conv = [&](const std::vector<double>& kx, const std::vector<double>& ky) {
    std::vector<double> tmp(f.px.size()), out(f.px.size());
    for (int y = 0; y < f.h; ++y)
      for (int x = 0; x < f.w; ++x) {
        double s = 0;
        for (int j = -hw; j <= hw; ++j)
          s += ky[static_cast<std::size_t>(j + hw)] * f.at(x, clampi(y - j, f.h));
        tmp[static_cast<std::size_t>(y * f.w + x)] = s;
      }
    for (int y = 0; y < f.h; ++y)
      for (int x = 0; x < f.w; ++x) {
        double s = 0;
        for (int i = -hw; i <= hw; ++i)
          s += kx[static_cast<std::size_t>(i + hw)] *
               tmp[static_cast<std::size_t>(y * f.w + clampi(x - i, f.w))];
        out[static_cast<std::size_t>(y * f.w + x)] = s;
      }
    return out;
  };
  const auto rx = conv(g1, g0), ry = conv(g0, g1);
  const auto rxx = conv(g2, g0), rxy = conv(g1, g1), ryy = conv(g0, g2);
  std::vector<double> result(static_cast<std::size_t>(f.h), std::nan(""));
  for (int y = 0; y < f.h; ++y) {
    double best = 0;
    for (int x = 0; x < f.w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * f.w + x);
      const double a = rxx[i], b = rxy[i], c = ryy[i];
      if (a + c > 0) continue;
      const double lambda = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
      if (!(lambda < -min_curvature)) continue;
      double nx = a <= c ? lambda - c : b, ny = a <= c ? b : lambda - a;
      const double norm = std::hypot(nx, ny);
      if (norm == 0) continue;
      nx /= norm;
      ny /= norm;
      if (nx < 0) { nx = -nx; ny = -ny; }
      if (nx < std::fabs(ny)) continue;
      const double t = -(rx[i] * nx + ry[i] * ny) / (a * nx * nx + 2 * b * nx * ny + c * ny * ny);
      if (std::fabs(t * nx) > max_offset || std::fabs(t * ny) > max_offset) continue;
      if (std::isnan(result[static_cast<std::size_t>(y)]) || lambda < best) {
        best = lambda;
        result[static_cast<std::size_t>(y)] = x + t / nx;
      }
    }
  }
  return result;
}

template <typename Pixel, std::size_t N>
std::vector<stripe_point> run(const frame<Pixel>& f, const steger_config& cfg, steger_scratch<N>& s,
                              stripe_axis axis = stripe_axis::rows, int bit_depth = sizeof(Pixel) * 8) {
  std::vector<stripe_point> out(static_cast<std::size_t>(axis == stripe_axis::rows ? f.h : f.w));
  const status st = steger_frame(f.view(bit_depth), axis, cfg, s, out.data(), out.size());
  REQUIRE(st == status::ok);
  return out;
}

steger_scratch<256> scratch;  // 4 KiB per row buffer: static, as a firmware would have it

}  // namespace

// Configuration-time kernels, checked at compile time.
namespace {
constexpr ridgeline::steger_kernels k2 = ridgeline::detail::make_steger_kernels(512);
constexpr std::int64_t sum_even(const std::array<std::int32_t, 17>& w, int h, int power) {
  std::int64_t s = power == 0 ? w[0] : 0;
  for (int k = 1; k <= h; ++k) {
    std::int64_t kp = 1;
    for (int p = 0; p < power; ++p) kp *= k;
    s += 2 * kp * w[static_cast<std::size_t>(k)];
  }
  return s;
}
static_assert(k2.half_width_px == 6, "sigma 2 px: half-width ceil(3 sigma) = 6");
static_assert(sum_even(k2.g, 6, 0) > 4096 * 995 / 1000 && sum_even(k2.g, 6, 0) <= 4096,
              "g sums to 4096 less the Gaussian's tails beyond 3 sigma");
static_assert(sum_even(k2.g2, 6, 0) == 0, "g2 sums to exactly 0");
// Truncation at 3 sigma drops about 3 % of the first and second moments.
static_assert(sum_even(k2.g1, 6, 1) > 4096 * 2 * 97 / 100 && sum_even(k2.g1, 6, 1) < 4096 * 2,
              "sum k g1[k] = 4096 sigma to 3 %");
static_assert(sum_even(k2.g2, 6, 2) > 8192 * 4 * 96 / 100 && sum_even(k2.g2, 6, 2) < 8192 * 4,
              "sum k^2 g2[k] = 2 * 4096 sigma^2 to 4 %");
static_assert(ridgeline::detail::isqrt_u64(0) == 0 && ridgeline::detail::isqrt_u64(15) == 3 &&
                  ridgeline::detail::isqrt_u64(16) == 4 &&
                  ridgeline::detail::isqrt_u64(~std::uint64_t{0}) == 0xFFFFFFFFu,
              "isqrt_u64 is floor(sqrt)");
static_assert(ridgeline::detail::exp_neg_q30(0) == (1u << 30), "exp(0) = 1");
static_assert(ridgeline::detail::exp_neg_q30(744261118u) == (1u << 29), "exp(-ln 2) = 1/2");
static_assert(ridgeline::detail::mul_div_round_u64(~std::uint64_t{0}, 1u << 20, 1u << 21) ==
                  (std::uint64_t{1} << 63),
              "128-bit intermediate");
}  // namespace

TEST_CASE("steger: configuration range") {
  CHECK(steger_config::create(127).error() == status::invalid_argument);
  CHECK(steger_config::create(1366).error() == status::invalid_argument);
  CHECK(steger_config::create(512, -1).error() == status::invalid_argument);
  CHECK(steger_config::create(512, ridgeline::steger_max_curvature_q8 + 1).error() ==
        status::invalid_argument);
  CHECK(steger_config::create(512, 256, 0).error() == status::invalid_argument);
  CHECK(steger_config::create(512, 256, 257).error() == status::invalid_argument);
  for (std::int32_t s = ridgeline::steger_min_sigma_q8; s <= ridgeline::steger_max_sigma_q8; s += 7) {
    const auto cfg = steger_config::create(s);
    REQUIRE(cfg.has_value());
    CHECK(cfg->half_width_px() <= ridgeline::steger_max_half_width_px);
    CHECK(cfg->kernels().max_l1_norm() <= ridgeline::steger_max_kernel_l1);
  }
  const steger_config def;
  CHECK(def.sigma_q8() == 512);
  CHECK(def.min_curvature_q8() == 256);
}

TEST_CASE("steger: a vertical stripe of sigma 2 px at fractional offsets") {
  const steger_config cfg = steger_config::create(512).value();
  double max_err = 0;
  for (double offset : {0.0, 0.2, 0.37, 0.45, 0.81, -0.3}) {
    const double c = 50.0 + offset;
    const auto f = stripe_frame<std::uint8_t>(100, 40, c, 0.0, 2.0, 200.0, 10.0);
    for (const stripe_point& p : run(f, cfg, scratch)) {
      REQUIRE(p.source == point_source::measured);
      const double err = std::fabs(p.x.px() - c);
      CHECK(err < 0.05);
      max_err = std::fmax(max_err, err);
      CHECK(p.peak >= 190);
      CHECK(p.width_px > 0);
    }
  }
  MESSAGE("steger vertical stripe, 8-bit: max |error| ", max_err, " px");
}

TEST_CASE("steger: a ridge exactly between two pixels needs an offset limit above 1/2 px") {
  // The Taylor step overshoots (t = d / (1 - d^2 / sigma_total^2)), so at d = 1/2 neither pixel
  // passes Steger's |t n| <= 1/2: documented, and closed by a slightly larger limit.
  const auto f = stripe_frame<std::uint8_t>(100, 20, 50.5, 0.0, 2.0, 200.0, 10.0);
  for (const stripe_point& p : run(f, steger_config::create(512).value(), scratch))
    CHECK(p.source == point_source::none);
  for (const stripe_point& p : run(f, steger_config::create(512, 256, 144).value(), scratch)) {
    REQUIRE(p.source == point_source::measured);
    CHECK(std::fabs(p.x.px() - 50.5) < 0.05);
  }
  CHECK(std::isnan(reference_steger(f, 2.0, 1.0, 0.5)[10]));
  CHECK(std::fabs(reference_steger(f, 2.0, 1.0, 0.5625)[10] - 50.5) < 0.05);
}

TEST_CASE("steger: a tilted stripe (0.3 px per row)") {
  const steger_config cfg = steger_config::create(512).value();
  const int h = 64;
  const auto f = stripe_frame<std::uint8_t>(128, h, 40.17, 0.3, 2.0, 200.0, 10.0);
  const auto pts = run(f, cfg, scratch);
  const int hw = cfg.half_width_px();
  double max_err = 0, max_border_err = 0;
  for (int y = 0; y < h; ++y) {
    const stripe_point& p = pts[static_cast<std::size_t>(y)];
    REQUIRE(p.source == point_source::measured);
    const double err = std::fabs(p.x.px() - (40.17 + 0.3 * y));
    if (y >= hw && y < h - hw) {
      CHECK(err < 0.05);
      max_err = std::fmax(max_err, err);
    } else {
      max_border_err = std::fmax(max_border_err, err);  // replicated edge rows bend the ridge
    }
  }
  MESSAGE("steger tilted stripe: max |error| ", max_err, " px (interior), ", max_border_err,
          " px (within ", hw, " rows of the top or bottom edge)");
}

TEST_CASE("steger: flat frames have no line points") {
  const steger_config cfg;
  for (int level : {0, 77, 255}) {
    frame<std::uint8_t> f(60, 20);
    for (auto& v : f.px) v = static_cast<std::uint8_t>(level);
    for (const stripe_point& p : run(f, cfg, scratch)) CHECK(p.source == point_source::none);
  }
  // A linear ramp has no curvature either.
  frame<std::uint16_t> ramp(60, 20);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 60; ++x) ramp.at(x, y) = static_cast<std::uint16_t>(1000 * x + 7 * y);
  for (const stripe_point& p : run(ramp, cfg, scratch)) CHECK(p.source == point_source::none);
}

TEST_CASE("steger: argument errors") {
  const steger_config cfg;
  steger_scratch<64> small;
  const frame<std::uint8_t> f(100, 50), tall(50, 100);
  std::vector<stripe_point> out(100);
  stripe_point* o = out.data();
  const auto rows = stripe_axis::rows, cols = stripe_axis::cols;
  CHECK(steger_frame(f.view(), rows, cfg, small, o, out.size()) == status::too_large);
  // axis cols: the lines are columns of 50 px, which fit.
  CHECK(steger_frame(f.view(), cols, cfg, small, o, out.size()) == status::ok);
  CHECK(steger_frame(tall.view(), cols, cfg, small, o, out.size()) == status::too_large);
  CHECK(steger_frame(f.view(), rows, cfg, scratch, o, 49) == status::invalid_argument);
  CHECK(steger_frame(f.view(), rows, cfg, scratch, o, 50) == status::ok);
  CHECK(steger_frame(f.view(), cols, cfg, scratch, o, 99) == status::invalid_argument);
  CHECK(steger_frame(f.view(), rows, cfg, scratch, nullptr, 50) == status::invalid_argument);
  // No lines: nothing to write.
  CHECK(steger_frame(image_view<std::uint8_t>(), rows, cfg, scratch, nullptr, 0) == status::ok);
}

TEST_CASE("steger: fixed point agrees with a double-precision Steger on a noisy frame") {
  const steger_config cfg = steger_config::create(512, 256).value();
  int both = 0, only_fixed = 0, only_ref = 0;
  double max_diff = 0, sum_diff = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const auto f =
        stripe_frame<std::uint8_t>(160, 96, 60.4 + seed, 0.12 * seed, 1.8, 120.0, 30.0, 4.0, seed);
    const auto pts = run(f, cfg, scratch);
    const auto ref = reference_steger(f, 2.0, 1.0);
    for (std::size_t y = 0; y < pts.size(); ++y) {
      const bool fixed_found = pts[y].valid(), ref_found = !std::isnan(ref[y]);
      if (fixed_found && ref_found) {
        ++both;
        const double d = std::fabs(pts[y].x.px() - ref[y]);
        CHECK(d < 0.02);
        max_diff = std::fmax(max_diff, d);
        sum_diff += d;
      } else if (fixed_found) {
        ++only_fixed;
      } else if (ref_found) {
        ++only_ref;
      }
    }
  }
  CHECK(both >= 380);
  CHECK(only_fixed + only_ref <= 4);
  MESSAGE("steger fixed vs double on noisy frames: ", both, " rows, max |diff| ", max_diff,
          " px, mean ", sum_diff / both, " px; found by one only: ", only_fixed, " fixed, ", only_ref,
          " ref");
}

TEST_CASE("steger: axis cols equals axis rows on the transposed image") {
  const steger_config cfg = steger_config::create(400).value();
  const auto f = stripe_frame<std::uint8_t>(90, 70, 30.6, -0.2, 1.6, 150.0, 20.0, 3.0, 9);
  const auto t = f.transposed();  // 70 x 90, the stripe now crosses every column
  const auto by_rows = run(f, cfg, scratch, stripe_axis::rows);
  const auto by_cols = run(t, cfg, scratch, stripe_axis::cols);
  REQUIRE(by_rows.size() == by_cols.size());
  int found = 0;
  for (std::size_t i = 0; i < by_rows.size(); ++i) {
    CHECK(by_rows[i].x == by_cols[i].x);
    CHECK(by_rows[i].peak == by_cols[i].peak);
    CHECK(by_rows[i].width_px == by_cols[i].width_px);
    CHECK(by_rows[i].source == by_cols[i].source);
    found += by_rows[i].valid() ? 1 : 0;
  }
  CHECK(found == 70);
}

TEST_CASE("steger: 16-bit frames (12-bit and 16-bit data)") {
  // 0.5625 px offset limit: the slow drift (0.05 px per row) crosses a pixel midpoint.
  const steger_config cfg = steger_config::create(512, 256, 144).value();
  for (int bits : {12, 16}) {
    const double amp = bits == 12 ? 3000.0 : 60000.0, bg = bits == 12 ? 100.0 : 2000.0;
    double max_err = 0;
    for (double offset : {0.0, 0.3, 0.64}) {
      const double c = 70.0 + offset;
      const auto f = stripe_frame<std::uint16_t>(140, 24, c, 0.05, 2.0, amp, bg);
      const auto pts = run(f, cfg, scratch, stripe_axis::rows, bits);
      for (std::size_t y = 0; y < pts.size(); ++y) {
        REQUIRE(pts[y].valid());
        const double err = std::fabs(pts[y].x.px() - (c + 0.05 * static_cast<double>(y)));
        if (y >= 6 && y < pts.size() - 6) {
          CHECK(err < 0.05);
          max_err = std::fmax(max_err, err);
        }
      }
    }
    MESSAGE("steger ", bits, "-bit data: max |error| ", max_err, " px");
  }
}

}  // namespace steger_test
