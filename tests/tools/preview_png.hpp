// Tests: a reader for the preview PNGs (io/height_preview.hpp) that checks what a viewer
// checks: the signature, every chunk's CRC, IHDR (8-bit RGB, no interlace), the IDAT stream
// inflated by zlib, filter type 0 on every row. Used by height_preview_test.cpp and by the
// command-line tests of `scan` and `receive`.
#ifndef RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP
#define RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP

#include <zlib.h>

#include <cstdint>
#include <string>
#include <vector>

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
    uLong crc = crc32(0L, Z_NULL, 0);
    crc = crc32(crc, b + p + 4, len + 4);
    if (be32(data + len) != static_cast<std::uint32_t>(crc)) return img.error = type + ": bad CRC", img;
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
  uLongf raw_size = static_cast<uLongf>(raw.size());
  if (uncompress(raw.data(), &raw_size, z.data(), static_cast<uLong>(z.size())) != Z_OK || raw_size != raw.size())
    return img.error = "IDAT does not inflate to the image size", img;
  img.rgb.reserve(raw.size());
  for (std::int32_t y = 0; y < img.height_px; ++y) {
    const std::uint8_t* row = raw.data() + static_cast<std::size_t>(y) * stride;
    if (row[0] != 0) return img.error = "a row with a filter other than none", img;
    img.rgb.insert(img.rgb.end(), row + 1, row + stride);
  }
  return img;
}

}  // namespace preview_test

#endif  // RIDGELINE_TESTS_TOOLS_PREVIEW_PNG_HPP
