// ridgeline io library: the stereo calibration file, a versioned human-readable JSON document
// (format "ridgeline-stereo-calibration", version 1; issue 14's interface) that
// `ridgeline stereo-calibrate` writes and `ridgeline grid` reads:
//
//   {"format": "ridgeline-stereo-calibration", "version": 1,
//    "left":  {"image": {"width_px": W, "height_px": H},
//              "camera": {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2", "k3", "p1", "p2"}},
//    "right": {... the same ...},
//    "right_from_left": {"R": [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]],
//                        "t_mm": [x, y, z]},
//    "report": {"name": number, ...}}
//
// `image` and `camera` are exactly the calibration file's objects (calib_file.hpp; OpenCV's
// Brown-Conrady convention, calib/types.hpp). X_right = R X_left + t_mm; the world frame is the
// left camera's (X right, Y down, Z forward, mm). "report" is optional (a departure from the
// issue's listing, which has none): named figures of the calibration for people (RMS per
// camera, sigmas); readers need none of it. Unknown members are ignored. Needs Eigen (compiled
// into ridgeline::io only when ridgeline::calib exists).
#ifndef RIDGELINE_IO_STEREO_FILE_HPP
#define RIDGELINE_IO_STEREO_FILE_HPP

#include <string>
#include <utility>
#include <vector>

#include "ridgeline/io/outcome.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"

namespace ridgeline::io {

inline constexpr const char* stereo_calibration_format_name = "ridgeline-stereo-calibration";
/// The major version this code writes and reads; another version is rejected (unsupported).
inline constexpr int stereo_calibration_format_version = 1;
/// A read R must satisfy |R^T R - I|_F <= this and det R > 0.
inline constexpr double stereo_rotation_tolerance = 1e-6;

/// The contents of a stereo calibration file.
struct stereo_calibration_file {
  stereo::stereo_rig rig{};
  /// The optional "report": named figures (numbers), in order. Entries of other kinds are
  /// skipped on reading.
  std::vector<std::pair<std::string, double>> figures;
};

/// The JSON text of f (numbers as %.17g: they read back bit for bit). Fails (bad_format) when a
/// number is not finite, invalid_argument when an image size is <= 0.
outcome format_stereo_calibration_json(const stereo_calibration_file& f, std::string& out);

/// Parses a stereo calibration file's text. Errors name the problem, not the file: syntax
/// errors with line and column; "not a stereo calibration file" (wrong "format");
/// "unsupported version N" (status unsupported); a missing member or one of the wrong kind by
/// its full name ("missing field \"left.camera.k1\"", "field \"right.camera.fx_px\" must be a
/// number"); sizes not integers in 1..65535; fx_px or fy_px <= 0; R not 3 x 3, not a rotation
/// within stereo_rotation_tolerance; t_mm not 3 numbers or zero (the cameras coincide).
/// All failures are bad_format except the version's.
outcome parse_stereo_calibration_json(const std::string& text, stereo_calibration_file& out);

/// Writes the JSON file. Errors start with the path.
outcome write_stereo_calibration_file(const std::string& path, const stereo_calibration_file& f);

/// Reads a stereo calibration file; errors start with the path
/// ("rig.json: field \"right_from_left.R\" is not a rotation ..."). `out` is unchanged on
/// failure.
outcome read_stereo_calibration_file(const std::string& path, stereo_calibration_file& out);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_STEREO_FILE_HPP
