// ridgeline io library: the calibration file, a versioned human-readable JSON document
// (format "ridgeline-calibration", version 1; tools/README.md describes every field), and
// reading either it or the binary flash blob (calib_blob.hpp) by content. Needs Eigen
// (compiled into ridgeline::io only when ridgeline::calib exists).
#ifndef RIDGELINE_IO_CALIB_FILE_HPP
#define RIDGELINE_IO_CALIB_FILE_HPP

#include <string>
#include <utility>
#include <vector>

#include "ridgeline/calib/output_frame.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

inline constexpr const char* calibration_format_name = "ridgeline-calibration";
/// The major version this code writes and reads; another major version is rejected.
inline constexpr int calibration_format_version = 1;

/// One estimated parameter of the report: its value and standard deviation.
struct calib_parameter {
  std::string name;
  double value = 0.0;
  double sigma = 0.0;  ///< NaN: the data do not determine it (written as null)
};

/// The contents of a calibration file.
struct calibration_file {
  calib::sensor_calibration cal{};
  std::string method = "auto";  ///< "auto", "two-step", or "truth" (a simulator's ground truth)
  /// The world frame of cal.world_to_camera ("world_frame" in the JSON). A file without the
  /// field (written before it existed) and a blob, which has no room for it, read as board.
  calib::output_frame frame = calib::output_frame::board;
  /// The report: named figures (numbers) and parameters with standard deviations, in order.
  std::vector<std::pair<std::string, double>> figures;
  std::vector<calib_parameter> parameters;
  /// Text entries of the report (the distortion model, what was fixed and why, warnings).
  std::vector<std::pair<std::string, std::string>> notes;
};

/// The JSON text of f (numbers as %.17g: they read back bit for bit). Fails when a number is
/// not finite.
outcome format_calibration_json(const calibration_file& f, std::string& out);
/// Parses a calibration file's text; errors name the problem (syntax errors with line and
/// column), not the file.
outcome parse_calibration_json(const std::string& text, calibration_file& out);

/// Writes the JSON file, or the 228-byte flash blob.
outcome write_calibration_json_file(const std::string& path, const calibration_file& f);
outcome write_calibration_blob_file(const std::string& path, const calib::sensor_calibration& cal);

/// Reads a calibration file of either form, told apart by content: the blob starts with the
/// magic "RLCB", anything else is read as JSON. A blob gives method "blob" and no report.
/// Errors start with the path ("cal.json: line 3, column 7: expected ':'").
outcome read_calibration_file(const std::string& path, calibration_file& out);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_CALIB_FILE_HPP
