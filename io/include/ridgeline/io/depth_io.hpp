// ridgeline io library: depth maps to and from files.
//
// - The exchange form, a directory holding depth.pgm and depth.json. depth.pgm is a 16-bit
//   binary PGM (maxval 65535), one sample per cell, row j (scan position) = image row j:
//   sample v encodes height_um = z_offset_um + v * z_scale_um for v in 1..65535, and v = 0 an
//   invalid cell (depth_invalid_um). depth.json, the sidecar:
//     {"format": "ridgeline-depth-map", "version": 1, "image": "depth.pgm",
//      "width": W, "height": H, "dx_um": .., "dy_um": .., "x0_um": .., "y0_um": ..,
//      "z_offset_um": .., "z_scale_um": .., "invalid": 0}
//   all integers. The writer picks the smallest integer scale that spans the map's heights
//   (scale 1, so exact, for a range up to 65534 um); the reader gives the map back cell for cell.
// - A colour preview (PNG, RGB 8-bit; viridis from the lowest to the highest height, invalid
//   cells black), written without zlib: stored deflate blocks, CRC-32 per chunk, Adler-32.
// - Point clouds of the valid cells in mm: ASCII PLY (x y z) and CSV (x_mm,y_mm,z_mm).
#ifndef RIDGELINE_IO_DEPTH_IO_HPP
#define RIDGELINE_IO_DEPTH_IO_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

inline constexpr const char* depth_map_format_name = "ridgeline-depth-map";
/// The version this code writes and reads; another version is rejected.
inline constexpr int depth_map_format_version = 1;
inline constexpr const char* depth_map_json_name = "depth.json";
inline constexpr const char* depth_map_pgm_name = "depth.pgm";
/// The largest side the reader accepts (the depth_map limit), cells.
inline constexpr std::int32_t depth_map_max_side_cells = 32767;

/// A depth map that owns its cells (dense: stride = width).
struct depth_map_data {
  std::int32_t width_cells = 0;
  std::int32_t height_cells = 0;
  std::int32_t dx_um = 1;
  std::int32_t dy_um = 1;
  std::int32_t x0_um = 0;
  std::int32_t y0_um = 0;
  std::vector<std::int32_t> heights_um;  ///< width * height, row by row

  /// A view of the cells (valid while heights_um is neither resized nor destroyed).
  depth_map view() noexcept;
  /// A dense copy of any map view.
  static depth_map_data copy_of(const depth_map& map);
};

/// The linear map of heights to 16-bit samples: height_um = z_offset_um + v * z_scale_um,
/// v = 1..65535; v = 0 is invalid.
struct depth_encoding {
  std::int64_t z_offset_um = 0;
  std::int64_t z_scale_um = 1;  ///< >= 1
  /// The largest |decoded - original| height of the map it was chosen for, um (0: exact).
  std::int64_t max_error_um = 0;
};

/// The encoding for `map`: the smallest scale with (max - min) / scale <= 65534 and offset
/// min - scale, so the lowest height is v = 1. A map without valid cells gets offset 0,
/// scale 1.
depth_encoding choose_depth_encoding(const depth_map& map) noexcept;

/// The 16-bit PGM of `map` with encoding `enc` (appended to out). Fails when the map is empty
/// or larger than depth_map_max_side_cells, the scale is < 1, or a height falls outside
/// v = 1..65535 (the message names the cell).
outcome encode_depth_pgm(const depth_map& map, const depth_encoding& enc, std::vector<std::uint8_t>& out);
/// The sidecar JSON text for `map` and `enc`.
std::string format_depth_json(const depth_map& map, const depth_encoding& enc);

/// The geometry and encoding the sidecar holds.
struct depth_json_info {
  std::int32_t width_cells = 0, height_cells = 0;
  std::int32_t dx_um = 0, dy_um = 0, x0_um = 0, y0_um = 0;
  depth_encoding encoding{};
  std::string image = depth_map_pgm_name;
};
/// Parses and checks a sidecar: a JSON object with the format name, version 1, every field
/// present and an integer in range (width / height 1..32767, dx / dy >= 1, scale >= 1, invalid
/// 0, the whole 1..65535 range decoding inside int32). Unknown fields are ignored. Errors name
/// the field, or give line and column for a syntax error.
outcome parse_depth_json(const std::string& text, depth_json_info& out);

/// A map from the sidecar's text and the PGM's bytes: the PGM must be 16-bit with maxval 65535
/// and the size the sidecar states. Errors say which of the two is wrong.
outcome decode_depth_map(const std::string& json_text, const void* pgm, std::size_t pgm_size,
                         depth_map_data& out);

/// Writes DIR/depth.pgm and DIR/depth.json (DIR is created when missing) with
/// choose_depth_encoding(map); `used`, when given, receives the encoding. Fails as
/// encode_depth_pgm, or when a file cannot be written (the message names it).
outcome write_depth_map_dir(const std::string& dir, const depth_map& map, depth_encoding* used = nullptr);
/// Reads DIR/depth.json and the image it names (DIR/depth.pgm). Errors start with the file
/// name ("depth.json: missing field \"dx_um\"", "depth.pgm: truncated pixel data: ...").
outcome read_depth_map_dir(const std::string& dir, depth_map_data& out);

/// The 256-entry viridis colour table (RGB), index 0 the lowest height.
const std::array<std::array<std::uint8_t, 3>, 256>& viridis_table() noexcept;

struct depth_png_options {
  /// The heights mapped to the ends of the colour table; with auto_range the lowest and
  /// highest valid heights of the map. Heights outside are clamped.
  bool auto_range = true;
  std::int32_t z_min_um = 0;
  std::int32_t z_max_um = 0;
  std::array<std::uint8_t, 3> invalid_rgb{{0, 0, 0}};
};
/// A PNG (RGB, 8 bits per channel, one pixel per cell, row j = image row j), uncompressed
/// (stored deflate blocks), appended to out. Fails for an empty map or a bad range (max < min
/// without auto_range).
outcome encode_depth_png(const depth_map& map, const depth_png_options& opt, std::vector<std::uint8_t>& out);
outcome write_depth_png_file(const std::string& path, const depth_map& map, const depth_png_options& opt = {});
/// The same PNG writer for any RGB image: `rgb` holds width_px * height_px * 3 bytes, row by
/// row (R, G, B per pixel). Fails for an empty image or more than 4 GiB of pixel data.
outcome encode_rgb_png(std::int32_t width_px, std::int32_t height_px, const std::uint8_t* rgb,
                       std::vector<std::uint8_t>& out);
outcome write_rgb_png_file(const std::string& path, std::int32_t width_px, std::int32_t height_px,
                           const std::uint8_t* rgb);

/// ASCII PLY: "element vertex N" (N valid cells), properties float x y z, then "x y z" per
/// valid cell in mm (3 decimals: exact to the um), row by row.
std::string format_depth_ply(const depth_map& map);
outcome write_depth_ply_file(const std::string& path, const depth_map& map);
/// CSV point list: header x_mm,y_mm,z_mm, then one line per valid cell, row by row (invalid
/// cells are left out; the grid position follows from x and y).
std::string format_depth_csv(const depth_map& map);
outcome write_depth_csv_file(const std::string& path, const depth_map& map);

/// Adler-32 of a byte buffer (RFC 1950), as the PNG writer uses it.
std::uint32_t adler32(const std::uint8_t* data, std::size_t size) noexcept;

/// Writes bytes to a file (created or truncated); the message has the system's reason.
outcome write_bytes_file(const std::string& path, const void* data, std::size_t size);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_DEPTH_IO_HPP
