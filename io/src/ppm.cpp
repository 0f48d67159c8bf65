// ridgeline io library: binary PPM reading and writing (see ppm.hpp for the format rules; the
// tokenizer, the bounds and the byte sources are the PGM reader's, netpbm.cpp).
#include "ridgeline/io/ppm.hpp"

#include <string>
#include <utility>
#include <vector>

#include "netpbm.hpp"

namespace ridgeline::io {

namespace {

static_assert(detail::same_kinds_as_netpbm<ppm_errc>(),
              "ppm_errc must list the kinds at the values of detail::netpbm_errc.");

constexpr detail::netpbm_format ppm_format{'6', 3, "PPM", ppm_max_side_px, ppm_max_pixels};

ppm_read_result to_result(detail::netpbm_raster&& raster) {
  ppm_read_result r;
  r.error = static_cast<ppm_errc>(raster.error);
  r.message = std::move(raster.message);
  if (!r.ok()) return r;
  ppm_image& img = r.image;
  img.width_px = static_cast<std::int32_t>(raster.width);
  img.height_px = static_cast<std::int32_t>(raster.height);
  img.maxval = raster.maxval;
  img.bit_depth = bit_depth_for_maxval(raster.maxval);
  img.samples8 = std::move(raster.samples8);
  img.samples16 = std::move(raster.samples16);
  return r;
}

}  // namespace

const char* to_string(ppm_errc e) noexcept { return to_string(static_cast<pgm_errc>(e)); }

status to_status(ppm_errc e) noexcept { return to_status(static_cast<pgm_errc>(e)); }

rgb_view<std::uint8_t> ppm_image::view8() const noexcept {
  if (wide() || samples8.empty()) return {};
  return rgb_view<std::uint8_t>(samples8.data(), width_px, height_px, 3 * width_px, bit_depth);
}

rgb_view<std::uint16_t> ppm_image::view16() const noexcept {
  if (!wide() || samples16.empty()) return {};
  return rgb_view<std::uint16_t>(samples16.data(), width_px, height_px, 3 * width_px, bit_depth);
}

ppm_read_result read_ppm(const void* data, std::size_t size) {
  return to_result(detail::read_netpbm(data, size, ppm_format));
}

ppm_read_result read_ppm_file(const std::string& path) {
  return to_result(detail::read_netpbm_file(path, ppm_format));
}

template <typename Pixel>
outcome encode_ppm(rgb_view<Pixel> img, std::vector<std::uint8_t>& out) {
  const std::int32_t w = img.width_px();
  const std::int32_t h = img.height_px();
  if (img.empty() || img.data() == nullptr) return outcome::failure(status::invalid_argument, "the image is empty");
  if (img.bit_depth() < 1 || img.bit_depth() > 16)
    return outcome::failure(status::invalid_argument, "bit depth " + std::to_string(img.bit_depth()) + " is outside 1..16");
  if (w < 0 || h < 0 || static_cast<std::uint32_t>(w) > ppm_max_side_px ||
      static_cast<std::uint32_t>(h) > ppm_max_side_px || std::uint64_t(w) * std::uint64_t(h) > ppm_max_pixels)
    return outcome::failure(status::invalid_argument, "the image is larger than PPM readers here accept");
  const std::uint32_t maxval = (std::uint32_t{1} << img.bit_depth()) - 1u;
  const rgb_channel order[3] = {rgb_channel::r, rgb_channel::g, rgb_channel::b};
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      for (rgb_channel c : order) {
        const std::uint32_t v = img.at(x, y, c);
        if (v > maxval)
          return outcome::failure(status::invalid_argument,
                                  "sample " + std::to_string(v) + " at x " + std::to_string(x) + ", y " +
                                      std::to_string(y) + ", channel " + to_string(c) + " exceeds maxval " +
                                      std::to_string(maxval) + " (bit depth " +
                                      std::to_string(img.bit_depth()) + ")");
      }
  const std::string header = detail::netpbm_header('6', w, h, maxval);
  const bool two = maxval >= 256;
  out.reserve(out.size() + header.size() +
              3u * static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * (two ? 2u : 1u));
  out.insert(out.end(), header.begin(), header.end());
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      for (rgb_channel c : order) {
        const std::uint32_t v = img.at(x, y, c);
        if (two) out.push_back(static_cast<std::uint8_t>(v >> 8));
        out.push_back(static_cast<std::uint8_t>(v & 0xffu));
      }
  return outcome::success();
}

template <typename Pixel>
outcome write_ppm_file(const std::string& path, rgb_view<Pixel> img) {
  std::vector<std::uint8_t> bytes;
  outcome e = encode_ppm(img, bytes);
  if (!e.ok()) return e;
  return detail::write_bytes_file(path, bytes);
}

template outcome encode_ppm<std::uint8_t>(rgb_view<std::uint8_t>, std::vector<std::uint8_t>&);
template outcome encode_ppm<std::uint16_t>(rgb_view<std::uint16_t>, std::vector<std::uint8_t>&);
template outcome write_ppm_file<std::uint8_t>(const std::string&, rgb_view<std::uint8_t>);
template outcome write_ppm_file<std::uint16_t>(const std::string&, rgb_view<std::uint16_t>);

}  // namespace ridgeline::io
