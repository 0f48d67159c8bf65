// ridgeline io library: the laser planes file (issue 15's interface; docs/sweep.md "Colour
// input"), the per-frame laser planes of a sweep (sweep::frame_plane, sweep/types.hpp) as CSV:
//
//   frame,nx,ny,nz,d_mm
//   0,0.96592582628906831,0,-0.25881904510252074,-12.5
//   ...
//
// one line per frame: the plane n . X = d_mm in the camera frame (X right, Y down, Z forward,
// mm), for frame_<frame>.ppm. The dialect of io/csv.hpp: no quoting, LF line ends (a CR before
// the LF is accepted), a last line without LF accepted, no empty lines.
//
// Rules (the reader names the line of the first broken one; the writer refuses them too):
//  - the first line is exactly the header "frame,nx,ny,nz,d_mm";
//  - five fields per line; frame a non-negative whole decimal number (at most 2^31 - 1), the
//    others decimal numbers, finite;
//  - |n| within laser_planes_norm_tolerance of 1: the plane is normalised (n and d_mm divided by
//    |n|, the same plane), otherwise refused;
//  - no frame number twice; at least one plane.
// The planes keep the file's order (the writer writes them in the given order).
#ifndef RIDGELINE_IO_LASER_PLANES_FILE_HPP
#define RIDGELINE_IO_LASER_PLANES_FILE_HPP

#include <string>
#include <string_view>
#include <vector>

#include "ridgeline/io/outcome.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline::io {

/// The header line (without the newline).
inline constexpr const char* laser_planes_csv_header = "frame,nx,ny,nz,d_mm";
/// The largest | |n| - 1 | accepted (and corrected by normalising).
inline constexpr double laser_planes_norm_tolerance = 1e-3;

/// The CSV text of planes (numbers as %.17g: they read back bit for bit). Fails with
/// invalid_argument (out unchanged) for no planes, or a plane that breaks the rules above; the
/// message names its index ("planes[3]: frame 7 appears twice").
outcome format_laser_planes_csv(const std::vector<sweep::frame_plane>& planes, std::string& out);

/// Parses a laser planes file's text into planes (replaced; unchanged on failure). Errors are
/// bad_format and name the line: "line 4: frame 7 appears again (first on line 2)",
/// "line 3: |n| = 0.5, not 1 within 0.001", "line 2: expected 5 fields (frame,nx,ny,nz,d_mm),
/// found 4", "line 1: expected the header ...", "line 5: negative frame number -1",
/// "line 2: nz \"abc\" is not a number", "line 2: d_mm is not finite".
outcome parse_laser_planes_csv(std::string_view text, std::vector<sweep::frame_plane>& planes);

/// Writes the file. Errors start with the path.
outcome write_laser_planes_file(const std::string& path, const std::vector<sweep::frame_plane>& planes);

/// Reads the file; errors start with the path ("lasers.csv: line 3: ..."). planes unchanged on
/// failure.
outcome read_laser_planes_file(const std::string& path, std::vector<sweep::frame_plane>& planes);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_LASER_PLANES_FILE_HPP
