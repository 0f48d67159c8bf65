// ridgeline io library: the small CSV dialect the tools write and read.
//
// Point tables have the header `frame,row,x` and one line per image line: the 0-based frame
// index, the line index (a row, or a column for axis cols) and the stripe centre in px (pixel
// centres at integers), empty when the line has no point. No quoting: fields never contain
// commas. Lines end with LF; a CR before the LF is accepted when reading.
#ifndef RIDGELINE_IO_CSV_HPP
#define RIDGELINE_IO_CSV_HPP

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

/// The header line of a point table (without the newline).
inline constexpr const char* point_csv_header = "frame,row,x";

/// Appends q8 / 256 px in exact decimal, shortest form: 1/256 px needs up to 8 fractional
/// digits (2047.99609375), "-0.5", "12", "0" (integer arithmetic, no rounding anywhere).
void append_q8(std::string& out, std::int32_t q8);
std::string format_q8(std::int32_t q8);

/// Appends v with `decimals` fractional digits (printf %.*f), trailing zeros and a trailing
/// point removed ("1.5", "2", "-0.25"); "nan" / "inf" as printf writes them.
void append_fixed(std::string& out, double v, int decimals);
std::string format_fixed(double v, int decimals);

/// The comma-separated fields of one line (no quoting; "a,,b" gives three fields).
std::vector<std::string_view> split_csv_line(std::string_view line);

/// One line of a point table.
struct point_row {
  std::int64_t frame = 0;
  std::int64_t row = 0;
  bool has_x = false;  ///< false when the x field is empty
  double x = 0.0;      ///< px
};

/// Parses a whole point table (header `frame,row,x` first; a final line without LF is
/// accepted, empty lines are not). Fails with the line number and the reason on the first bad
/// line; rows then holds the lines before it.
outcome parse_point_csv(std::string_view text, std::vector<point_row>& rows);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_CSV_HPP
