// The colour views of the core (core/rgb_view.hpp): checked construction and its failures,
// at() and pixel() against addresses computed by hand, rgb and bgr sample offsets, strides
// that are not a multiple of 3 (V4L2 bytesperline), the planar view's planes, and the
// mutable view.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/core/rgb_view.hpp"

namespace rgb_view_test {

using ridgeline::mutable_rgb_view;
using ridgeline::planar_rgb_view;
using ridgeline::rgb_channel;
using ridgeline::rgb_order;
using ridgeline::rgb_view;
using ridgeline::status;

constexpr rgb_channel channels[3] = {rgb_channel::r, rgb_channel::g, rgb_channel::b};

// A distinct value per sample address, so a wrong offset cannot read the right value.
template <typename Pixel>
std::vector<Pixel> numbered(std::size_t n, unsigned mask) {
  std::vector<Pixel> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<Pixel>((i * 37u + 11u) & mask);
  return v;
}


TEST_CASE("rgb_view: checked construction refuses bad arguments") {
  const std::uint8_t d[12] = {};
  CHECK(rgb_view<std::uint8_t>::create(d, 2, 2, 6).has_value());
  CHECK(rgb_view<std::uint8_t>::create(d, 2, 2, 5).error() == status::invalid_argument);   // stride < 3 w
  CHECK(rgb_view<std::uint8_t>::create(d, -1, 2, 6).error() == status::invalid_argument);  // negative
  CHECK(rgb_view<std::uint8_t>::create(d, 2, -1, 6).error() == status::invalid_argument);
  CHECK(rgb_view<std::uint8_t>::create(nullptr, 2, 2, 6).error() == status::invalid_argument);
  CHECK(rgb_view<std::uint8_t>::create(nullptr, 0, 0, 0).has_value());  // empty: no data needed
  CHECK(rgb_view<std::uint8_t>::create(d, 2, 2, 6, 9).error() == status::invalid_argument);
  CHECK(rgb_view<std::uint8_t>::create(d, 2, 2, 6, 0).error() == status::invalid_argument);
  CHECK(rgb_view<std::uint8_t>::create(d, INT32_MAX / 3 + 1, 1, INT32_MAX).error() == status::invalid_argument);
  const std::uint16_t w[12] = {};
  CHECK(rgb_view<std::uint16_t>::create(w, 2, 2, 6, 16).has_value());
  CHECK(rgb_view<std::uint16_t>::create(w, 2, 2, 6, 12).value().bit_depth() == 12);
  CHECK(rgb_view<std::uint16_t>::create(w, 2, 2, 6, 17).error() == status::invalid_argument);
  const auto v = rgb_view<std::uint16_t>::create(w, 2, 1, 7, 10, rgb_order::bgr);
  REQUIRE(v.has_value());
  CHECK(v->order() == rgb_order::bgr);
  CHECK(v->stride_samples() == 7);
  CHECK_FALSE(v->empty());
  CHECK(rgb_view<std::uint8_t>().empty());
  CHECK(rgb_view<std::uint8_t>::create(d, 0, 3, 0).value().empty());
}

TEST_CASE("rgb_view: from_bytes_per_line takes whole samples only, the stride need not be 3 w") {
  std::vector<std::uint16_t> d(64);
  // 3 px of 16-bit samples, bytesperline 22: 11 samples per row, not a multiple of 3.
  const auto v = rgb_view<std::uint16_t>::from_bytes_per_line(d.data(), 3, 2, 22);
  REQUIRE(v.has_value());
  CHECK(v->stride_samples() == 11);
  CHECK(v->row_ptr(1) == d.data() + 11);
  CHECK(rgb_view<std::uint16_t>::from_bytes_per_line(d.data(), 3, 2, 23).error() == status::invalid_argument);
  CHECK(rgb_view<std::uint16_t>::from_bytes_per_line(d.data(), 3, 2, 16).error() == status::invalid_argument);  // < 9 samples
  CHECK(rgb_view<std::uint16_t>::from_bytes_per_line(d.data(), 3, 2, -2).error() == status::invalid_argument);
  std::vector<std::uint8_t> e(64);
  const auto b = rgb_view<std::uint8_t>::from_bytes_per_line(e.data(), 3, 2, 10, 8, rgb_order::bgr);
  REQUIRE(b.has_value());
  CHECK(b->stride_samples() == 10);
  CHECK(b->order() == rgb_order::bgr);
}

TEST_CASE_TEMPLATE("rgb_view: at() and pixel() read the sample at y * stride + 3 x + offset", Pixel, std::uint8_t,
                   std::uint16_t) {
  const std::int32_t w = 5, h = 4, stride = 3 * w + 2;  // 17: not a multiple of 3
  const std::vector<Pixel> d = numbered<Pixel>(static_cast<std::size_t>(stride * h), 0xffu);
  for (rgb_order order : {rgb_order::rgb, rgb_order::bgr}) {
    const rgb_view<Pixel> v(d.data(), w, h, stride, 8, order);
    for (int c = 0; c < 3; ++c) {
      const int offset = order == rgb_order::rgb ? c : 2 - c;
      CHECK(v.sample_offset(channels[c]) == offset);
    }
    for (std::int32_t y = 0; y < h; ++y) {
      CHECK(v.row_ptr(y) == d.data() + y * stride);
      for (std::int32_t x = 0; x < w; ++x) {
        const Pixel* p = d.data() + y * stride + 3 * x;
        const Pixel r = order == rgb_order::rgb ? p[0] : p[2];
        const Pixel b = order == rgb_order::rgb ? p[2] : p[0];
        CHECK(v.at(x, y, rgb_channel::r) == r);
        CHECK(v.at(x, y, rgb_channel::g) == p[1]);
        CHECK(v.at(x, y, rgb_channel::b) == b);
        const auto px = v.pixel(x, y);
        CHECK(px.r == r);
        CHECK(px.g == p[1]);
        CHECK(px.b == b);
        CHECK(px[rgb_channel::r] == r);
        CHECK(px[rgb_channel::b] == b);
      }
    }
  }
}

TEST_CASE("planar_rgb_view: checked construction and one grey plane per channel") {
  const std::int32_t w = 3, h = 2, stride = 4;
  const std::vector<std::uint16_t> r = numbered<std::uint16_t>(8, 0x0fffu);
  std::vector<std::uint16_t> g(8), b(8);
  for (std::size_t i = 0; i < 8; ++i) {
    g[i] = static_cast<std::uint16_t>(1000 + i);
    b[i] = static_cast<std::uint16_t>(2000 + 3 * i);
  }
  using view = planar_rgb_view<std::uint16_t>;
  CHECK(view::create(r.data(), g.data(), b.data(), w, h, 2, 12).error() == status::invalid_argument);  // stride < w
  CHECK(view::create(r.data(), nullptr, b.data(), w, h, stride, 12).error() == status::invalid_argument);
  CHECK(view::create(r.data(), g.data(), b.data(), -1, h, stride, 12).error() == status::invalid_argument);
  CHECK(view::create(r.data(), g.data(), b.data(), w, h, stride, 0).error() == status::invalid_argument);
  CHECK(view::create(nullptr, nullptr, nullptr, 0, 0, 0).has_value());
  const auto v = view::create(r.data(), g.data(), b.data(), w, h, stride, 12);
  REQUIRE(v.has_value());
  CHECK(v->bit_depth() == 12);
  CHECK(v->stride_px() == stride);
  const std::vector<std::uint16_t>* planes[3] = {&r, &g, &b};
  for (int c = 0; c < 3; ++c) {
    const ridgeline::image_view<std::uint16_t> p = v->plane(channels[c]);
    CHECK(p.width_px() == w);
    CHECK(p.height_px() == h);
    CHECK(p.stride_px() == stride);
    CHECK(p.bit_depth() == 12);
    CHECK(p.data() == planes[c]->data());
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t x = 0; x < w; ++x) {
        const std::uint16_t want = (*planes[c])[static_cast<std::size_t>(y * stride + x)];
        CHECK(p.at(x, y) == want);
        CHECK(v->at(x, y, channels[c]) == want);
      }
  }
  const auto px = v->pixel(2, 1);
  CHECK(px.r == r[6]);
  CHECK(px.g == g[6]);
  CHECK(px.b == b[6]);
}

TEST_CASE("mutable_rgb_view: writes land at the rgb offsets and its view reads them back") {
  std::vector<std::uint8_t> d(2 * 8, 0);
  const mutable_rgb_view<std::uint8_t> m{d.data(), 2, 2, 8, 8};
  m.at(1, 1, rgb_channel::b) = 42;
  m.at(0, 1, rgb_channel::r) = 7;
  m.at(1, 0, rgb_channel::g) = 9;
  CHECK(d[8 + 3 + 2] == 42);
  CHECK(d[8 + 0] == 7);
  CHECK(d[3 + 1] == 9);
  const rgb_view<std::uint8_t> v = m.view();
  CHECK(v.order() == rgb_order::rgb);
  CHECK(v.stride_samples() == 8);
  CHECK(v.at(1, 1, rgb_channel::b) == 42);
  CHECK(v.at(0, 1, rgb_channel::r) == 7);
  CHECK(v.pixel(1, 0).g == 9);
}

TEST_CASE("rgb_channel: names and indices") {
  CHECK(ridgeline::rgb_channel_count == 3);
  CHECK(static_cast<int>(rgb_channel::b) == 2);
  CHECK(std::string(to_string(rgb_channel::r)) == "r");
  CHECK(std::string(to_string(rgb_channel::g)) == "g");
  CHECK(std::string(to_string(rgb_channel::b)) == "b");
}

}  // namespace rgb_view_test
