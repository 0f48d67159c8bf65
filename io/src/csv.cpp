// ridgeline io library: CSV helpers (see csv.hpp).
#include "ridgeline/io/csv.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace ridgeline::io {

void append_q8(std::string& out, std::int32_t q8) {
  // |q8| in 64 bits so that INT32_MIN is fine; 1/256 = 0.00390625, so the fraction in units
  // of 1e-8 is frac * 390625 (< 1e8), an exact 8-digit decimal.
  const bool negative = q8 < 0;
  const std::uint64_t mag = negative ? std::uint64_t(-std::int64_t{q8}) : std::uint64_t(q8);
  const std::uint64_t whole = mag >> 8;
  std::uint64_t frac = (mag & 0xffu) * 390625u;
  if (negative) out.push_back('-');
  out += std::to_string(whole);
  if (frac == 0) return;
  char digits[9];
  for (int i = 7; i >= 0; --i) {
    digits[i] = static_cast<char>('0' + frac % 10u);
    frac /= 10u;
  }
  int n = 8;
  while (n > 0 && digits[n - 1] == '0') --n;
  out.push_back('.');
  out.append(digits, static_cast<std::size_t>(n));
}

std::string format_q8(std::int32_t q8) {
  std::string s;
  append_q8(s, q8);
  return s;
}

void append_fixed(std::string& out, double v, int decimals) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  if (n <= 0) return;
  std::string s(buf, static_cast<std::size_t>(n < static_cast<int>(sizeof buf) ? n : sizeof buf - 1));
  if (s.find('.') != std::string::npos) {
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  out += s;
}

std::string format_fixed(double v, int decimals) {
  std::string s;
  append_fixed(s, v, decimals);
  return s;
}

std::vector<std::string_view> split_csv_line(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return fields;
    }
    fields.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

namespace {

bool parse_int(std::string_view s, std::int64_t& out) {
  if (s.empty() || s.size() > 18) return false;
  std::int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = v;
  return true;
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty() || s.size() > 63) return false;
  char buf[64];
  s.copy(buf, s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf, &end);
  if (end != buf + s.size() || errno == ERANGE) return false;
  out = v;
  return true;
}

}  // namespace

outcome parse_point_csv(std::string_view text, std::vector<point_row>& rows) {
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (line != point_csv_header)
        return outcome::failure(status::bad_format, where + "expected the header \"" + point_csv_header + "\"");
      continue;
    }
    const std::vector<std::string_view> f = split_csv_line(line);
    if (f.size() != 3) return outcome::failure(status::bad_format, where + "expected 3 fields, found " + std::to_string(f.size()));
    point_row r;
    if (!parse_int(f[0], r.frame)) return outcome::failure(status::bad_format, where + "bad frame index");
    if (!parse_int(f[1], r.row)) return outcome::failure(status::bad_format, where + "bad row index");
    r.has_x = !f[2].empty();
    if (r.has_x && !parse_double(f[2], r.x)) return outcome::failure(status::bad_format, where + "bad x value");
    rows.push_back(r);
  }
  if (line_no == 0) return outcome::failure(status::bad_format, "empty table (no header)");
  return outcome::success();
}

}  // namespace ridgeline::io
