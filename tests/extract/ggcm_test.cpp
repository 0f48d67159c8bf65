// Tests of the grey-level centre of gravity baseline. Expectations are computed here in double
// precision from the same synthetic pixels (pixel-integrated Gaussians via std::erf).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/extract/ggcm.hpp"

using ridgeline::ggcm_config;
using ridgeline::ggcm_frame;
using ridgeline::ggcm_line;
using ridgeline::image_view;
using ridgeline::line_view;
using ridgeline::point_source;
using ridgeline::status;
using ridgeline::stripe_axis;
using ridgeline::stripe_point;

namespace {

/// The fraction of a unit-area Gaussian (centre c, sigma) that falls on pixel i (pixel i covers
/// [i - 1/2, i + 1/2]).
double pixel_fraction(int i, double c, double sigma) {
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  return 0.5 * (std::erf((i + 0.5 - c) * k) - std::erf((i - 0.5 - c) * k));
}

/// bg + a pixel-integrated Gaussian stripe whose continuous peak is amp, rounded to Pixel.
template <typename Pixel>
std::vector<Pixel> stripe_line(int n, double c, double sigma, double amp, double bg) {
  std::vector<Pixel> px(static_cast<std::size_t>(n));
  const double scale = amp * std::sqrt(2.0 * std::acos(-1.0)) * sigma;
  for (int i = 0; i < n; ++i) px[static_cast<std::size_t>(i)] =
      static_cast<Pixel>(std::lround(bg + scale * pixel_fraction(i, c, sigma)));
  return px;
}

/// The textbook formula in double: sum max(I - T, 0) x / sum max(I - T, 0).
template <typename Pixel>
double reference_centroid(const std::vector<Pixel>& px, double threshold) {
  double s0 = 0, s1 = 0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    const double w = px[i] > threshold ? px[i] - threshold : 0.0;
    s0 += w;
    s1 += w * static_cast<double>(i);
  }
  return s1 / s0;
}

template <typename Pixel>
line_view<Pixel> view_of(const std::vector<Pixel>& px) {
  return line_view<Pixel>{px.data(), static_cast<std::int32_t>(px.size())};
}

}  // namespace

TEST_CASE_TEMPLATE("ggcm: a symmetric stripe on a zero background gives its centre", Pixel,
                   std::uint8_t, std::uint16_t) {
  const double amp = sizeof(Pixel) == 1 ? 250.0 : 60000.0;
  double max_err = 0;
  for (double offset : {0.0, 0.25, 0.5, 0.73}) {
    const double c = 150.0 + offset;
    const auto px = stripe_line<Pixel>(300, c, 2.5, amp, 0.0);
    const stripe_point p = ggcm_line(view_of(px), ggcm_config{});
    REQUIRE(p.source == point_source::measured);
    const double err = std::fabs(p.x.px() - c);
    CHECK(err < 0.01);
    max_err = std::fmax(max_err, err);
    CHECK(p.peak == *std::max_element(px.begin(), px.end()));
  }
  MESSAGE("ggcm max |error| on zero background (", sizeof(Pixel) * 8, "-bit): ", max_err, " px");
}

TEST_CASE("ggcm: without background subtraction the result is pulled towards the line middle") {
  const double c = 60.3, bg = 20.0;
  const auto px = stripe_line<std::uint8_t>(256, c, 2.0, 200.0, bg);

  const stripe_point plain = ggcm_line(view_of(px), ggcm_config{});
  const double ref = reference_centroid(px, 0.0);
  REQUIRE(plain.source == point_source::measured);
  CHECK(std::fabs(plain.x.px() - ref) <= 1.0 / 256.0);
  CHECK(ref - c > 10.0);  // biased towards 127.5 by tens of pixels
  CHECK(plain.width_px == 256);
  MESSAGE("ggcm unsubtracted: true ", c, ", reference ", ref, ", fixed point ", plain.x.px());

  ggcm_config cfg;
  cfg.threshold_dn = 20;
  const stripe_point sub = ggcm_line(view_of(px), cfg);
  REQUIRE(sub.source == point_source::measured);
  CHECK(std::fabs(sub.x.px() - reference_centroid(px, 20.0)) <= 1.0 / 256.0);
  CHECK(std::fabs(sub.x.px() - c) < 0.02);
  CHECK(sub.width_px < 20);
}

TEST_CASE("ggcm: empty and flat lines") {
  CHECK(ggcm_line(line_view<std::uint8_t>{nullptr, 0}, ggcm_config{}).source == point_source::none);

  const std::vector<std::uint8_t> zeros(100, 0);
  CHECK(ggcm_line(view_of(zeros), ggcm_config{}).source == point_source::none);

  const std::vector<std::uint8_t> flat(101, 50);
  ggcm_config at_level;
  at_level.threshold_dn = 50;
  CHECK(ggcm_line(view_of(flat), at_level).source == point_source::none);

  // Without a threshold a flat line is "measured" at its middle: the baseline has no notion of
  // a stripe.
  const stripe_point mid = ggcm_line(view_of(flat), ggcm_config{});
  CHECK(mid.source == point_source::measured);
  CHECK(mid.x.q8 == 50 * 256);
  CHECK(mid.peak == 50);
  CHECK(mid.width_px == 101);
}

TEST_CASE("ggcm: 16-bit lines of the maximum length do not overflow") {
  std::vector<std::uint16_t> full(static_cast<std::size_t>(ridgeline::ggcm_max_line_px), 65535);
  stripe_point p = ggcm_line(view_of(full), ggcm_config{});
  REQUIRE(p.source == point_source::measured);
  CHECK(p.x.q8 == 32767 * 256);
  CHECK(p.peak == 65535);
  CHECK(p.width_px == 65535);

  // All weight on the last pixel.
  std::vector<std::uint16_t> last(full.size(), 0);
  last.back() = 65535;
  p = ggcm_line(view_of(last), ggcm_config{});
  CHECK(p.x.q8 == 65534 * 256);
  CHECK(p.width_px == 1);

  // Random 16-bit data: compare with exact integer sums (they fit 64 bits in the test).
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> dist(0, 65535);
  for (auto& v : full) v = static_cast<std::uint16_t>(dist(rng));
  ggcm_config cfg;
  cfg.threshold_dn = 30000;
  std::uint64_t s0 = 0, s1 = 0;
  for (std::size_t i = 0; i < full.size(); ++i) {
    const std::uint64_t w = full[i] > 30000 ? full[i] - 30000u : 0u;
    s0 += w;
    s1 += w * i;
  }
  p = ggcm_line(view_of(full), cfg);
  CHECK(std::fabs(p.x.q8 - 256.0 * static_cast<double>(s1) / static_cast<double>(s0)) <= 0.5 + 1e-6);

  // One pixel too long.
  full.push_back(1);
  CHECK(ggcm_line(view_of(full), ggcm_config{}).source == point_source::none);
}

TEST_CASE("ggcm: a frame by rows, with a stride, matches ggcm_line row by row") {
  const int w = 40, h = 9, stride = 48;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(stride * h), 255);  // padding is bright
  for (int y = 0; y < h; ++y) {
    const auto row = stripe_line<std::uint8_t>(w, 10.0 + 2.3 * y, 1.5, 200.0, 5.0);
    std::copy(row.begin(), row.end(), img.begin() + y * stride);
  }
  const auto view = image_view<std::uint8_t>::create(img.data(), w, h, stride).value();
  ggcm_config cfg;
  cfg.threshold_dn = 5;
  std::vector<stripe_point> out(static_cast<std::size_t>(h));
  REQUIRE(ggcm_frame(view, stripe_axis::rows, cfg, out.data(), out.size()) == status::ok);
  for (int y = 0; y < h; ++y) {
    const stripe_point ref = ggcm_line(view.row(y), cfg);
    CHECK(out[static_cast<std::size_t>(y)].x == ref.x);
    CHECK(std::fabs(ref.x.px() - (10.0 + 2.3 * y)) < 0.02);
  }
}

TEST_CASE_TEMPLATE("ggcm: axis cols equals axis rows on the transposed image", Pixel, std::uint8_t,
                   std::uint16_t) {
  const int w = 37, h = 23;  // the image; the transposed one is h x w
  std::vector<Pixel> img(static_cast<std::size_t>(w * h)), tr(img.size());
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> noise(0, 12);
  for (int x = 0; x < w; ++x) {
    const auto col = stripe_line<Pixel>(h, 8.0 + 0.31 * x, 2.0, 150.0, 0.0);
    for (int y = 0; y < h; ++y) {
      const Pixel v = static_cast<Pixel>(col[static_cast<std::size_t>(y)] + noise(rng));
      img[static_cast<std::size_t>(y * w + x)] = v;
      tr[static_cast<std::size_t>(x * h + y)] = v;
    }
  }
  // One all-dark column gives a none point in both.
  for (int y = 0; y < h; ++y) {
    img[static_cast<std::size_t>(y * w + 5)] = 0;
    tr[static_cast<std::size_t>(5 * h + y)] = 0;
  }
  ggcm_config cfg;
  cfg.threshold_dn = 12;
  std::vector<stripe_point> by_cols(static_cast<std::size_t>(w)), by_rows(static_cast<std::size_t>(w));
  REQUIRE(ggcm_frame(image_view<Pixel>(img.data(), w, h, w), stripe_axis::cols, cfg, by_cols.data(),
                     by_cols.size()) == status::ok);
  REQUIRE(ggcm_frame(image_view<Pixel>(tr.data(), h, w, h), stripe_axis::rows, cfg, by_rows.data(),
                     by_rows.size()) == status::ok);
  for (std::size_t i = 0; i < by_cols.size(); ++i) {
    CHECK(by_cols[i].x == by_rows[i].x);
    CHECK(by_cols[i].peak == by_rows[i].peak);
    CHECK(by_cols[i].width_px == by_rows[i].width_px);
    CHECK(by_cols[i].source == by_rows[i].source);
  }
  CHECK(by_cols[5].source == point_source::none);
  CHECK(by_cols[0].source == point_source::measured);
}

TEST_CASE("ggcm: frame argument errors") {
  std::vector<std::uint8_t> img(20 * 10, 1);
  const image_view<std::uint8_t> view(img.data(), 20, 10, 20);
  std::vector<stripe_point> out(20);
  CHECK(ggcm_frame(view, stripe_axis::rows, ggcm_config{}, out.data(), 9) == status::invalid_argument);
  CHECK(ggcm_frame(view, stripe_axis::rows, ggcm_config{}, out.data(), 10) == status::ok);
  CHECK(ggcm_frame(view, stripe_axis::cols, ggcm_config{}, out.data(), 19) == status::invalid_argument);
  CHECK(ggcm_frame(view, stripe_axis::cols, ggcm_config{}, out.data(), 20) == status::ok);
  CHECK(ggcm_frame(view, stripe_axis::rows, ggcm_config{}, nullptr, 10) == status::invalid_argument);
  // An empty frame has no lines: nothing to write, ok.
  CHECK(ggcm_frame(image_view<std::uint8_t>(), stripe_axis::rows, ggcm_config{}, nullptr, 0) ==
        status::ok);

  // A column longer than ggcm_max_line_px.
  std::vector<std::uint8_t> tall(65536, 1);
  const image_view<std::uint8_t> tall_view(tall.data(), 1, 65536, 1);
  CHECK(ggcm_frame(tall_view, stripe_axis::cols, ggcm_config{}, out.data(), 1) == status::too_large);
}

TEST_CASE("ggcm: the vector path for 8-bit lines equals the scalar sums exactly") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 1500);
    std::vector<std::uint8_t> line(static_cast<std::size_t>(n));
    for (auto& v : line) v = static_cast<std::uint8_t>(rng() % 256);
    const std::uint32_t t = rng() % 300;
    const auto a = ridgeline::detail::ggcm_accumulate_u8(line.data(), n, t);
    const auto b = ridgeline::detail::ggcm_accumulate(line.data(), n, 1, t);
    CAPTURE(n);
    CAPTURE(t);
    REQUIRE(a.s0 == b.s0);
    REQUIRE(a.s1 == b.s1);
    REQUIRE(a.count == b.count);
    REQUIRE(a.peak == b.peak);
  }
}
