// ridgeline io library, internal (not installed): what the binary PGM (P5) and PPM (P6) readers
// and writers share: the byte sources (memory, file), the header tokenizer (whitespace,
// comments, decimal numbers, the one whitespace byte before the raster), the size and maxval
// bounds checked before anything is allocated, the sample check, and writing a whole file.
// pgm.cpp and ppm.cpp wrap it; pgm.hpp states the header rules.
#ifndef RIDGELINE_IO_SRC_NETPBM_HPP
#define RIDGELINE_IO_SRC_NETPBM_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io::detail {

/// The reading errors of both formats, in the order of pgm_errc and ppm_errc (which are
/// static_cast from it; pgm.cpp and ppm.cpp static_assert the order).
enum class netpbm_errc : std::uint8_t {
  ok = 0,
  unreadable,
  empty,
  bad_magic,
  bad_header,
  bad_maxval,
  bad_size,
  too_large,
  truncated,
  bad_sample,
};

/// True when the public error enum E (pgm_errc, ppm_errc) has every kind at the same value as
/// netpbm_errc, so that a static_cast converts one into the other.
template <typename E>
constexpr bool same_kinds_as_netpbm() noexcept {
  using N = netpbm_errc;
  const N n[] = {N::ok,         N::unreadable, N::empty,     N::bad_magic, N::bad_header,
                 N::bad_maxval, N::bad_size,   N::too_large, N::truncated, N::bad_sample};
  const E e[] = {E::ok,         E::unreadable, E::empty,     E::bad_magic, E::bad_header,
                 E::bad_maxval, E::bad_size,   E::too_large, E::truncated, E::bad_sample};
  for (int i = 0; i < 10; ++i)
    if (static_cast<int>(n[i]) != static_cast<int>(e[i])) return false;
  return true;
}

/// What differs between the formats.
struct netpbm_format {
  char magic_digit;          ///< '5' (PGM) or '6' (PPM)
  int channels;              ///< samples per pixel: 1 or 3
  const char* name;          ///< "PGM" or "PPM", for the messages
  std::uint32_t max_side_px; ///< the largest width and height
  std::uint64_t max_pixels;  ///< the largest width * height
};

/// The first image of a netpbm stream: width * height * channels samples, row by row, in
/// samples8 (maxval < 256) or samples16 (maxval >= 256).
struct netpbm_raster {
  netpbm_errc error = netpbm_errc::ok;
  std::string message;  ///< empty when ok; does not name the file
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t maxval = 0;
  std::vector<std::uint8_t> samples8;
  std::vector<std::uint16_t> samples16;
};

netpbm_raster read_netpbm(const void* data, std::size_t size, const netpbm_format& fmt);
netpbm_raster read_netpbm_file(const std::string& path, const netpbm_format& fmt);

/// The header "P<digit>\n<w> <h>\n<maxval>\n".
std::string netpbm_header(char magic_digit, std::int32_t width, std::int32_t height, std::uint32_t maxval);

/// Writes bytes to path (created or truncated); io_error with "cannot create: ..." or
/// "write error: ..." and the system's reason.
outcome write_bytes_file(const std::string& path, const std::vector<std::uint8_t>& bytes);

}  // namespace ridgeline::io::detail

#endif  // RIDGELINE_IO_SRC_NETPBM_HPP
