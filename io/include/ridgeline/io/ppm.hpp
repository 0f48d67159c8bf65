// ridgeline io library: binary PPM (netpbm P6) reading and writing, the colour frames of the
// laser sweep (issue 15, docs/sweep.md "Colour input").
//
// Reading follows the netpbm specification (https://netpbm.sourceforge.net/doc/ppm.html) with
// the same header rules as the PGM reader (pgm.hpp): "P6", whitespace, width, whitespace,
// height, whitespace, maxval, exactly one whitespace byte, then width * height pixels of three
// samples (R, G, B), row by row, top row first: one byte per sample when maxval < 256, two
// bytes, most significant first, when maxval >= 256. Comments ('#' to CR/LF) count as
// whitespace before the raster; a comment directly after the maxval digits ends with the CR/LF
// that is the single whitespace byte. Only the first image of a stream is read.
//
// The header is never trusted: every number is range-checked and the size bounded
// (ppm_max_side_px, ppm_max_pixels) before a byte is allocated; file data is buffered as it
// arrives, so a header that promises more than the file holds costs no more memory than the
// file. The tokenizer, the bounds checks and the byte sources are the PGM reader's
// (io/src/netpbm.cpp).
#ifndef RIDGELINE_IO_PPM_HPP
#define RIDGELINE_IO_PPM_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/io/pgm.hpp"  // bit_depth_for_maxval, the error kinds' names

namespace ridgeline::io {

/// The largest width and the largest height the reader accepts, in px.
inline constexpr std::uint32_t ppm_max_side_px = 65535;
/// The largest number of pixels (width * height) the reader accepts: 2^26, 64 Mpx, at most
/// 384 MiB of 16-bit samples (three per pixel; PGM's 2^28 pixels would be 1.5 GiB).
inline constexpr std::uint64_t ppm_max_pixels = std::uint64_t{1} << 26;

/// Why reading a PPM failed (the kinds of pgm_errc).
enum class ppm_errc : std::uint8_t {
  ok = 0,
  unreadable,  ///< the file could not be opened or read (the message has the system's reason)
  empty,       ///< the input has no bytes at all
  bad_magic,   ///< not "P6": plain PPM (P3), PGM (P2, P5), PBM, PAM, or not a netpbm file
  bad_header,  ///< a header number is missing or not decimal, or the header ends early
  bad_maxval,  ///< maxval 0 or above 65535
  bad_size,    ///< width or height 0
  too_large,   ///< width or height above ppm_max_side_px, or more than ppm_max_pixels pixels
  truncated,   ///< fewer bytes of pixel data than the header announces
  bad_sample,  ///< a sample above maxval
};

/// A short name for the error code ("truncated", "bad magic", ...).
const char* to_string(ppm_errc e) noexcept;
/// The host error code (outcome.hpp): ok, io_error (unreadable), truncated (empty, truncated),
/// too_large, bad_format (every other kind).
status to_status(ppm_errc e) noexcept;

/// A colour image read from a PPM file, dense and interleaved R, G, B (stride 3 * width
/// samples). Exactly one of samples8 (maxval < 256) and samples16 (maxval >= 256) holds the
/// 3 * width * height samples, row by row.
struct ppm_image {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::uint32_t maxval = 0;  ///< 1..65535
  int bit_depth = 0;         ///< bit_depth_for_maxval(maxval) (pgm.hpp), 1..16
  std::vector<std::uint8_t> samples8;
  std::vector<std::uint16_t> samples16;

  /// True when the samples are 16-bit (maxval >= 256, samples16 holds them).
  bool wide() const noexcept { return maxval >= 256; }
  /// Views of the samples (rgb order, the image's bit depth); empty views when the other width
  /// holds the samples.
  rgb_view<std::uint8_t> view8() const noexcept;
  rgb_view<std::uint16_t> view16() const noexcept;
};

/// The result of reading: an image, or an error code with a precise message (for example
/// "truncated pixel data: expected 921600 bytes, found 1000", "sample 300 at x 1, y 0, channel g
/// exceeds maxval 255"). As for PGM the message does not name the file: the caller puts the
/// file name in front.
struct [[nodiscard]] ppm_read_result {
  ppm_errc error = ppm_errc::ok;
  std::string message;  ///< empty when ok
  ppm_image image;      ///< valid only when ok

  bool ok() const noexcept { return error == ppm_errc::ok; }
  status code() const noexcept { return to_status(error); }
  outcome as_outcome() const { return ok() ? outcome::success() : outcome::failure(code(), message); }
};

/// Reads the first PPM image of size bytes at data. Allocates only after the header passed
/// every check and the buffer was found to hold all the pixel data.
ppm_read_result read_ppm(const void* data, std::size_t size);

/// Reads the first PPM image of the file at path. Errors as read_ppm, plus unreadable (cannot
/// open, a directory, a read error) and empty.
ppm_read_result read_ppm_file(const std::string& path);

/// Encodes img as a binary PPM with maxval 2^bit_depth - 1 (255 for an 8-bit view, 4095 for a
/// 12-bit one): 1-byte samples for maxval < 256, 2-byte big-endian samples otherwise, always in
/// R, G, B order (a bgr view is reordered), only width_px pixels of each row (the stride is
/// honoured), appended to out. Fails with invalid_argument, leaving out unchanged, when the
/// view is empty, larger than the reader accepts, or a sample exceeds maxval (the message
/// names it: "sample 4096 at x 3, y 0, channel r exceeds maxval 4095").
template <typename Pixel>
outcome encode_ppm(rgb_view<Pixel> img, std::vector<std::uint8_t>& out);

/// encode_ppm() into a file (created or truncated). Fails as encode_ppm, or with io_error when
/// the file cannot be written (the message has the system's reason).
template <typename Pixel>
outcome write_ppm_file(const std::string& path, rgb_view<Pixel> img);

extern template outcome encode_ppm<std::uint8_t>(rgb_view<std::uint8_t>, std::vector<std::uint8_t>&);
extern template outcome encode_ppm<std::uint16_t>(rgb_view<std::uint16_t>, std::vector<std::uint8_t>&);
extern template outcome write_ppm_file<std::uint8_t>(const std::string&, rgb_view<std::uint8_t>);
extern template outcome write_ppm_file<std::uint16_t>(const std::string&, rgb_view<std::uint16_t>);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_PPM_HPP
