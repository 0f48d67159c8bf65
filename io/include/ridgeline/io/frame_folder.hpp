// ridgeline io library: the frame folder of a laser sweep (issue 15's interface; docs/sweep.md
// "Colour input"), read by `ridgeline separate` and `ridgeline fuse`: a directory holding the
// frames as files frame_<n>.ppm, n the frame number (a non-negative decimal number, leading
// zeros allowed: frame_7.ppm and frame_007.ppm are both frame 7).
//
// Other entries (other names, other extensions, "frame_.ppm", "frame_-1.ppm", "frame_1.PPM")
// are ignored. Errors: a directory that is missing, not a directory or cannot be listed; no
// frame at all; one frame number twice; a frame number above 2^31 - 1; an entry with a frame
// name that is not a regular file (a directory called frame_3.ppm).
#ifndef RIDGELINE_IO_FRAME_FOLDER_HPP
#define RIDGELINE_IO_FRAME_FOLDER_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

/// One frame of a frame folder.
struct frame_file {
  std::int32_t frame = 0;  ///< n of frame_<n>.ppm
  std::string path;        ///< the directory joined with the file name
};

/// The frame number of a file name "frame_<n>.ppm" (the name only, no directory), or -1 when
/// the name is not of that form; -2 when it is but n is above 2^31 - 1.
std::int64_t frame_number_of(const std::string& file_name);

/// Lists the frames of directory `dir`, sorted by frame number (numerically: frame_2 before
/// frame_10), into frames (replaced; unchanged on failure). Errors start with the directory:
/// io_error "DIR: no such directory", "DIR: not a directory", "DIR: cannot list: <reason>";
/// not_found "DIR: no frame_<n>.ppm files"; bad_format "DIR: frame 7 twice: frame_007.ppm
/// and frame_7.ppm", "DIR: frame_99999999999.ppm: frame number above 2147483647",
/// "DIR: frame_3.ppm is not a regular file".
outcome list_frame_folder(const std::string& dir, std::vector<frame_file>& frames);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_FRAME_FOLDER_HPP
