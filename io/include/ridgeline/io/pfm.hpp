// ridgeline io library: the Portable Float Map (PFM), the float images of `ridgeline
// photometric` (normals.pfm, 3 channels) and `ridgeline fuse` (depth.pfm, 1 channel); issue 15,
// docs/sweep.md "Colour input".
//
// The format (as netpbm's pfm, http://netpbm.sourceforge.net/doc/pfm.html, and Paul Debevec's
// original): "PF" (3 channels, R G B interleaved) or "Pf" (1 channel), whitespace, width,
// whitespace, height, whitespace, the scale: a decimal number whose sign gives the byte order
// (negative: little-endian, positive: big-endian) and whose magnitude is a scale factor that the
// reader reports and does not apply; then exactly one whitespace byte and width * height *
// channels IEEE-754 float32 samples, rows from the BOTTOM of the image up. Comments are not
// part of the format and are refused. Only the first image is read; bytes after it are ignored.
//
// In memory, everywhere in ridgeline, rows run from the TOP down (row 0 is the image's top row,
// as in image_view): the writer and the reader flip the rows, the caller never does.
#ifndef RIDGELINE_IO_PFM_HPP
#define RIDGELINE_IO_PFM_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

/// The largest width and the largest height the reader and the writer accept, in px.
inline constexpr std::uint32_t pfm_max_side_px = 65535;
/// The largest number of pixels (width * height): 2^26, as for PPM (at most 768 MiB of 3-channel
/// float samples; the reader never allocates more than the input's own size).
inline constexpr std::uint64_t pfm_max_pixels = std::uint64_t{1} << 26;

/// Why reading a PFM failed.
enum class pfm_errc : std::uint8_t {
  ok = 0,
  unreadable,  ///< the file could not be opened or read (the message has the system's reason)
  empty,       ///< the input has no bytes at all
  bad_magic,   ///< not "PF" or "Pf" (the message says what it is when it is a netpbm file)
  bad_header,  ///< a size is missing or not decimal, a comment, or the header ends early
  bad_scale,   ///< the scale is not a finite non-zero decimal number
  bad_size,    ///< width or height 0
  too_large,   ///< width or height above pfm_max_side_px, or more than pfm_max_pixels pixels
  truncated,   ///< fewer bytes of float data than the header announces
};

/// A short name for the error code ("truncated", "bad scale", ...).
const char* to_string(pfm_errc e) noexcept;
/// The host error code (outcome.hpp): ok, io_error (unreadable), truncated (empty, truncated),
/// too_large, bad_format (every other kind).
status to_status(pfm_errc e) noexcept;

/// A float image read from a PFM file.
struct pfm_image {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  int channels = 0;            ///< 1 ("Pf") or 3 ("PF")
  bool little_endian = true;   ///< the file's byte order (a negative scale)
  float scale = 1.0f;          ///< the magnitude of the scale field, not applied to the samples
  /// width * height * channels samples, TOP row first, channels interleaved: sample c of pixel
  /// (x, y) is samples[(y * width + x) * channels + c]. NaN and infinities as stored.
  std::vector<float> samples;
};

/// The result of reading: an image, or an error code with a precise message (for example
/// "truncated float data: expected 1228800 bytes, found 1000"). The message does not name the
/// file: the caller puts the file name in front.
struct [[nodiscard]] pfm_read_result {
  pfm_errc error = pfm_errc::ok;
  std::string message;  ///< empty when ok
  pfm_image image;      ///< valid only when ok

  bool ok() const noexcept { return error == pfm_errc::ok; }
  status code() const noexcept { return to_status(error); }
  outcome as_outcome() const { return ok() ? outcome::success() : outcome::failure(code(), message); }
};

/// Reads the first PFM image of size bytes at data, either byte order.
pfm_read_result read_pfm(const void* data, std::size_t size);

/// Reads the first PFM image of the file at path. Errors as read_pfm, plus unreadable and empty.
pfm_read_result read_pfm_file(const std::string& path);

/// Encodes a width x height image of `channels` (1 or 3) float samples per pixel as a PFM
/// appended to out: "Pf" or "PF", the size, scale -1 (little-endian), then the rows from the
/// bottom up. `samples` holds width * height * channels floats, TOP row first, channels
/// interleaved (as pfm_image::samples); `count` is their number, checked. Every value is
/// written bit for bit, NaN (unknown) and infinities included. Fails with invalid_argument,
/// leaving out unchanged, for channels other than 1 and 3, a size of 0 or above the reader's
/// limits, a null pointer, or a count that does not match.
outcome encode_pfm(std::int32_t width_px, std::int32_t height_px, int channels, const float* samples,
                   std::size_t count, std::vector<std::uint8_t>& out);

/// encode_pfm() into a file (created or truncated). Fails as encode_pfm, or with io_error when
/// the file cannot be written (the message has the system's reason).
outcome write_pfm_file(const std::string& path, std::int32_t width_px, std::int32_t height_px, int channels,
                       const float* samples, std::size_t count);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_PFM_HPP
