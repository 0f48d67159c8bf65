// ridgeline io library: binary PGM (netpbm P5) reading and writing.
//
// Reading follows the netpbm specification (https://netpbm.sourceforge.net/doc/pgm.html):
//   "P5", whitespace, width, whitespace, height, whitespace, maxval, exactly one whitespace byte,
//   then width * height samples, row by row, top row first: one byte each when maxval < 256,
//   two bytes, most significant first, when maxval >= 256.
// Whitespace is blank, TAB, CR or LF. A comment runs from '#' to the next CR or LF and counts
// as whitespace anywhere before the raster; as in libnetpbm, a comment directly after the
// maxval digits ends with the CR/LF that is then the single whitespace byte before the raster.
// A netpbm file may hold several images one after the other: only the first is read and any
// bytes after it are ignored.
//
// The reader never trusts the header: every number is range-checked, and the image size is
// bounded (pgm_max_side_px, pgm_max_pixels) before a byte is allocated; pixel data read from a
// file is buffered as it arrives, so a header that promises more data than the file holds costs
// no more memory than the file itself.
#ifndef RIDGELINE_IO_PGM_HPP
#define RIDGELINE_IO_PGM_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

/// The largest width and the largest height the reader accepts, in px.
inline constexpr std::uint32_t pgm_max_side_px = 65535;
/// The largest number of pixels (width * height) the reader accepts: 2^28, 256 Mpx, at most
/// 512 MiB of 16-bit samples.
inline constexpr std::uint64_t pgm_max_pixels = std::uint64_t{1} << 28;
/// The largest maxval the format allows.
inline constexpr std::uint32_t pgm_max_maxval = 65535;

/// Why reading a PGM failed.
enum class pgm_errc : std::uint8_t {
  ok = 0,
  unreadable,  ///< the file could not be opened or read (the message has the system's reason)
  empty,       ///< the input has no bytes at all
  bad_magic,   ///< not "P5": plain PGM (P2), PBM, PPM, PAM, or not a netpbm file
  bad_header,  ///< a header number is missing or not decimal, or the header ends early
  bad_maxval,  ///< maxval 0 or above 65535
  bad_size,    ///< width or height 0
  too_large,   ///< width or height above pgm_max_side_px, or more than pgm_max_pixels pixels
  truncated,   ///< fewer bytes of pixel data than the header announces
  bad_sample,  ///< a sample above maxval
};

/// A short name for the error code ("truncated", "bad magic", ...).
const char* to_string(pgm_errc e) noexcept;
/// The host error code (outcome.hpp) of a reading error: ok, io_error (unreadable), truncated
/// (empty, truncated), too_large, bad_format (every other kind).
status to_status(pgm_errc e) noexcept;

/// The number of bits needed to hold maxval (1 -> 1, 255 -> 8, 4095 -> 12, 65535 -> 16);
/// 0 for maxval 0.
int bit_depth_for_maxval(std::uint32_t maxval) noexcept;

/// A grey image read from a PGM file, dense (stride = width). Exactly one of pixels8 (maxval <
/// 256) and pixels16 (maxval >= 256) holds the width * height samples, row by row.
struct pgm_image {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::uint32_t maxval = 0;  ///< 1..65535
  int bit_depth = 0;         ///< bit_depth_for_maxval(maxval), 1..16
  std::vector<std::uint8_t> pixels8;
  std::vector<std::uint16_t> pixels16;

  /// True when the samples are 16-bit (maxval >= 256, pixels16 holds them).
  bool wide() const noexcept { return maxval >= 256; }
  /// Views of the samples with the image's bit depth; empty views when the other width holds
  /// the samples.
  image_view<std::uint8_t> view8() const noexcept;
  image_view<std::uint16_t> view16() const noexcept;
};

/// The result of reading: an image, or an error code with a precise message (for example
/// "truncated pixel data: expected 307200 bytes, found 1000"). The message does not name the
/// file: the caller knows it.
struct [[nodiscard]] pgm_read_result {
  pgm_errc error = pgm_errc::ok;
  std::string message;  ///< empty when ok
  pgm_image image;      ///< valid only when ok

  bool ok() const noexcept { return error == pgm_errc::ok; }
  /// The host error code of error (to_status).
  status code() const noexcept { return to_status(error); }
  /// The same failure as an outcome, the one error shape of the host (empty image dropped).
  outcome as_outcome() const { return ok() ? outcome::success() : outcome::failure(code(), message); }
};

/// Reads the first PGM image of size bytes at data. Allocates only after the header passed
/// every check and the buffer was found to hold all the pixel data.
pgm_read_result read_pgm(const void* data, std::size_t size);

/// Reads the first PGM image of the file at path. Errors as read_pgm, plus unreadable (cannot
/// open, a directory, a read error) and empty.
pgm_read_result read_pgm_file(const std::string& path);

/// Encodes img as a binary PGM with the given maxval: 1-byte samples for maxval < 256, 2-byte
/// big-endian samples otherwise, appended to out. Fails, leaving out unchanged, when maxval is
/// outside 1..65535, the image is empty or larger than the reader accepts, or a sample exceeds
/// maxval.
template <typename Pixel>
outcome encode_pgm(image_view<Pixel> img, std::uint32_t maxval, std::vector<std::uint8_t>& out);

/// encode_pgm() into a file (created or truncated). Fails as encode_pgm, or when the file
/// cannot be written (the message has the system's reason).
template <typename Pixel>
outcome write_pgm_file(const std::string& path, image_view<Pixel> img, std::uint32_t maxval);

extern template outcome encode_pgm<std::uint8_t>(image_view<std::uint8_t>, std::uint32_t,
                                                 std::vector<std::uint8_t>&);
extern template outcome encode_pgm<std::uint16_t>(image_view<std::uint16_t>, std::uint32_t,
                                                  std::vector<std::uint8_t>&);
extern template outcome write_pgm_file<std::uint8_t>(const std::string&, image_view<std::uint8_t>,
                                                     std::uint32_t);
extern template outcome write_pgm_file<std::uint16_t>(const std::string&,
                                                      image_view<std::uint16_t>, std::uint32_t);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_PGM_HPP
