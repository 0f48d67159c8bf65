// ridgeline io library: binary PGM reading and writing (see pgm.hpp for the format rules; the
// tokenizer, the bounds and the byte sources are shared with PPM in netpbm.cpp).
#include "ridgeline/io/pgm.hpp"

#include <string>
#include <utility>
#include <vector>

#include "netpbm.hpp"

namespace ridgeline::io {

namespace {

static_assert(detail::same_kinds_as_netpbm<pgm_errc>(),
              "pgm_errc must list the kinds at the values of detail::netpbm_errc.");

constexpr detail::netpbm_format pgm_format{'5', 1, "PGM", pgm_max_side_px, pgm_max_pixels};

pgm_read_result to_result(detail::netpbm_raster&& raster) {
  pgm_read_result r;
  r.error = static_cast<pgm_errc>(raster.error);
  r.message = std::move(raster.message);
  if (!r.ok()) return r;
  pgm_image& img = r.image;
  img.width_px = static_cast<std::int32_t>(raster.width);
  img.height_px = static_cast<std::int32_t>(raster.height);
  img.maxval = raster.maxval;
  img.bit_depth = bit_depth_for_maxval(raster.maxval);
  img.pixels8 = std::move(raster.samples8);
  img.pixels16 = std::move(raster.samples16);
  return r;
}

}  // namespace

const char* to_string(pgm_errc e) noexcept {
  switch (e) {
    case pgm_errc::ok: return "ok";
    case pgm_errc::unreadable: return "unreadable";
    case pgm_errc::empty: return "empty";
    case pgm_errc::bad_magic: return "bad magic";
    case pgm_errc::bad_header: return "bad header";
    case pgm_errc::bad_maxval: return "bad maxval";
    case pgm_errc::bad_size: return "bad size";
    case pgm_errc::too_large: return "too large";
    case pgm_errc::truncated: return "truncated";
    case pgm_errc::bad_sample: return "bad sample";
  }
  return "unknown";
}

status to_status(pgm_errc e) noexcept {
  switch (e) {
    case pgm_errc::ok: return status::ok;
    case pgm_errc::unreadable: return status::io_error;
    case pgm_errc::empty:
    case pgm_errc::truncated: return status::truncated;
    case pgm_errc::too_large: return status::too_large;
    case pgm_errc::bad_magic:
    case pgm_errc::bad_header:
    case pgm_errc::bad_maxval:
    case pgm_errc::bad_size:
    case pgm_errc::bad_sample: break;
  }
  return status::bad_format;
}

int bit_depth_for_maxval(std::uint32_t maxval) noexcept {
  int bits = 0;
  while (maxval != 0) {
    ++bits;
    maxval >>= 1;
  }
  return bits;
}

image_view<std::uint8_t> pgm_image::view8() const noexcept {
  if (wide() || pixels8.empty()) return {};
  return image_view<std::uint8_t>(pixels8.data(), width_px, height_px, width_px, bit_depth);
}

image_view<std::uint16_t> pgm_image::view16() const noexcept {
  if (!wide() || pixels16.empty()) return {};
  return image_view<std::uint16_t>(pixels16.data(), width_px, height_px, width_px, bit_depth);
}

pgm_read_result read_pgm(const void* data, std::size_t size) {
  return to_result(detail::read_netpbm(data, size, pgm_format));
}

pgm_read_result read_pgm_file(const std::string& path) {
  return to_result(detail::read_netpbm_file(path, pgm_format));
}

template <typename Pixel>
outcome encode_pgm(image_view<Pixel> img, std::uint32_t maxval, std::vector<std::uint8_t>& out) {
  if (maxval < 1 || maxval > pgm_max_maxval)
    return outcome::failure(status::invalid_argument, "maxval " + std::to_string(maxval) + " is outside 1..65535");
  const std::int32_t w = img.width_px();
  const std::int32_t h = img.height_px();
  if (img.empty() || img.data() == nullptr) return outcome::failure(status::invalid_argument, "the image is empty");
  if (static_cast<std::uint32_t>(w) > pgm_max_side_px || static_cast<std::uint32_t>(h) > pgm_max_side_px ||
      std::uint64_t(w) * std::uint64_t(h) > pgm_max_pixels)
    return outcome::failure(status::invalid_argument, "the image is larger than PGM readers here accept");
  for (std::int32_t y = 0; y < h; ++y) {
    const Pixel* row = img.row_ptr(y);
    for (std::int32_t x = 0; x < w; ++x)
      if (row[x] > maxval)
        return outcome::failure(status::invalid_argument, "sample " + std::to_string(row[x]) + " at x " + std::to_string(x) +
                                ", y " + std::to_string(y) + " exceeds maxval " +
                                std::to_string(maxval));
  }
  const std::string header = detail::netpbm_header('5', w, h, maxval);
  const bool two = maxval >= 256;
  out.reserve(out.size() + header.size() +
              static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * (two ? 2u : 1u));
  out.insert(out.end(), header.begin(), header.end());
  for (std::int32_t y = 0; y < h; ++y) {
    const Pixel* row = img.row_ptr(y);
    for (std::int32_t x = 0; x < w; ++x) {
      const std::uint32_t v = row[x];
      if (two) out.push_back(static_cast<std::uint8_t>(v >> 8));
      out.push_back(static_cast<std::uint8_t>(v & 0xffu));
    }
  }
  return outcome::success();
}

template <typename Pixel>
outcome write_pgm_file(const std::string& path, image_view<Pixel> img, std::uint32_t maxval) {
  std::vector<std::uint8_t> bytes;
  outcome e = encode_pgm(img, maxval, bytes);
  if (!e.ok()) return e;
  return detail::write_bytes_file(path, bytes);
}

template outcome encode_pgm<std::uint8_t>(image_view<std::uint8_t>, std::uint32_t,
                                          std::vector<std::uint8_t>&);
template outcome encode_pgm<std::uint16_t>(image_view<std::uint16_t>, std::uint32_t,
                                           std::vector<std::uint8_t>&);
template outcome write_pgm_file<std::uint8_t>(const std::string&, image_view<std::uint8_t>,
                                              std::uint32_t);
template outcome write_pgm_file<std::uint16_t>(const std::string&, image_view<std::uint16_t>,
                                               std::uint32_t);

}  // namespace ridgeline::io
