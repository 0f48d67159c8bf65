// Tests: a reader for the preview PNGs (io/height_preview.hpp) that checks what a viewer
// checks: the signature, every chunk's CRC (a CRC-32 of its own), IHDR (8-bit RGB, no
// interlace), the IDAT stream inflated by zlib (without zlib, RIDGELINE_TEST_HAS_ZLIB unset:
// stored blocks only, as the library writes then), filter type 0 on every row. Used by
// height_preview_test.cpp and by the command-line tests of `scan` and `receive`.
#ifndef RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP
#define RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP

#if defined(RIDGELINE_TEST_HAS_ZLIB)
#include <zlib.h>
#endif

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/height_preview.hpp"

namespace preview_test {

struct png_image {
  std::string error;  ///< empty when the file is a valid PNG of the expected kind
  std::int32_t width_px = 0, height_px = 0;
  std::vector<std::uint8_t> rgb;
  const std::uint8_t* at(std::int32_t x, std::int32_t y) const {
    return &rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(x)) * 3];
  }
};

inline std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

inline std::uint32_t crc32_of(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

// The zlib stream `z` inflated into `raw` (its size the image's); false when it does not.
inline bool inflate_into(const std::vector<std::uint8_t>& z, std::vector<std::uint8_t>& raw) {
#if defined(RIDGELINE_TEST_HAS_ZLIB)
  uLongf raw_size = static_cast<uLongf>(raw.size());
  return uncompress(raw.data(), &raw_size, z.data(), static_cast<uLong>(z.size())) == Z_OK && raw_size == raw.size();
#else
  std::size_t q = 2, at = 0;  // CMF, FLG, then stored blocks
  for (bool last = false; !last;) {
    if (q + 5 > z.size() || (z[q] >> 1) != 0) return false;
    last = (z[q] & 1) != 0;
    const std::size_t len = z[q + 1] | (std::size_t{z[q + 2]} << 8);
    q += 5;
    if (q + len > z.size() || at + len > raw.size()) return false;
    std::copy(z.begin() + static_cast<std::ptrdiff_t>(q), z.begin() + static_cast<std::ptrdiff_t>(q + len),
              raw.begin() + static_cast<std::ptrdiff_t>(at));
    q += len;
    at += len;
  }
  return at == raw.size();
#endif
}

inline png_image read_png(const std::string& bytes) {
  png_image img;
  const auto* b = reinterpret_cast<const std::uint8_t*>(bytes.data());
  const std::size_t n = bytes.size();
  static const std::uint8_t sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (n < 8 || std::string(bytes, 0, 8) != std::string(reinterpret_cast<const char*>(sig), 8))
    return img.error = "no PNG signature", img;
  std::size_t p = 8;
  std::vector<std::uint8_t> z;
  bool ihdr = false, iend = false;
  while (p + 12 <= n && !iend) {
    const std::uint32_t len = be32(b + p);
    if (p + 12 + len > n) return img.error = "chunk beyond the file", img;
    const std::string type(reinterpret_cast<const char*>(b + p + 4), 4);
    const std::uint8_t* data = b + p + 8;
    if (be32(data + len) != crc32_of(b + p + 4, len + 4)) return img.error = type + ": bad CRC", img;
    if (type == "IHDR") {
      if (len != 13) return img.error = "IHDR size", img;
      img.width_px = static_cast<std::int32_t>(be32(data));
      img.height_px = static_cast<std::int32_t>(be32(data + 4));
      if (data[8] != 8 || data[9] != 2 || data[12] != 0) return img.error = "not 8-bit RGB without interlace", img;
      ihdr = true;
    } else if (type == "IDAT") {
      z.insert(z.end(), data, data + len);
    } else if (type == "IEND") {
      iend = true;
    }
    p += 12 + len;
  }
  if (!ihdr || !iend) return img.error = "IHDR or IEND missing", img;
  const std::size_t stride = static_cast<std::size_t>(img.width_px) * 3 + 1;
  std::vector<std::uint8_t> raw(stride * static_cast<std::size_t>(img.height_px));
  if (!inflate_into(z, raw)) return img.error = "IDAT does not inflate to the image size", img;
  img.rgb.reserve(raw.size());
  for (std::int32_t y = 0; y < img.height_px; ++y) {
    const std::uint8_t* row = raw.data() + static_cast<std::size_t>(y) * stride;
    if (row[0] != 0) return img.error = "a row with a filter other than none", img;
    img.rgb.insert(img.rgb.end(), row + 1, row + stride);
  }
  return img;
}

/// What a preview shows, found by colour alone (no knowledge of the layout).
struct preview_look {
  std::size_t outline_px = 0, invalid_px = 0, text_px = 0, viridis_px = 0;
  /// The viridis index of the ground at the two ends of the middle row of the low-lying
  /// (index <= 60) pixels' bounding box: the median of the first and of the last 15 pixels of
  /// that row's runs of at least 40 viridis pixels (the map, not the colour bar; -1: none).
  int ground_left = -1, ground_right = -1;
};

inline preview_look look_at(const png_image& img) {
  namespace io = ridgeline::io;
  std::map<std::array<std::uint8_t, 3>, int> index;
  for (int k = 255; k >= 0; --k) index[io::viridis_table()[static_cast<std::size_t>(k)]] = k;
  auto idx = [&](std::int32_t x, std::int32_t y) {
    const std::uint8_t* p = img.at(x, y);
    const auto it = index.find({p[0], p[1], p[2]});
    return it == index.end() ? -1 : it->second;
  };
  preview_look l;
  std::int32_t y0 = img.height_px, y1 = -1;
  for (std::int32_t y = 0; y < img.height_px; ++y)
    for (std::int32_t x = 0; x < img.width_px; ++x) {
      const std::uint8_t* p = img.at(x, y);
      const std::array<std::uint8_t, 3> c{p[0], p[1], p[2]};
      l.outline_px += c == io::preview_colours::outline ? 1 : 0;
      l.invalid_px += c == io::preview_colours::invalid ? 1 : 0;
      l.text_px += c == io::preview_colours::text ? 1 : 0;
      const int i = idx(x, y);
      if (i >= 0) ++l.viridis_px;
      if (i >= 0 && i <= 60) y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  if (y1 < 0) return l;
  // The row's runs of viridis pixels of at least 40 px: the map's (the 24 px colour bar is not one).
  const std::int32_t y = (y0 + y1) / 2;
  std::vector<int> row;
  for (std::int32_t x = 0; x < img.width_px;) {
    std::int32_t e = x;
    while (e < img.width_px && idx(e, y) >= 0) ++e;
    if (e - x >= 40)
      for (std::int32_t k = x; k < e; ++k) row.push_back(idx(k, y));
    x = e + 1;
  }
  if (row.size() < 30) return l;
  auto median = [](std::vector<int> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  l.ground_left = median(std::vector<int>(row.begin(), row.begin() + 15));
  l.ground_right = median(std::vector<int>(row.end() - 15, row.end()));
  return l;
}

}  // namespace preview_test

#endif  // RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP
