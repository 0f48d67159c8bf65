// ridgeline io library: the laser planes file (see laser_planes_file.hpp).
#include "ridgeline/io/laser_planes_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#define RIDGELINE_IO_JSON_READER_NO_CAMERA
#include "json_reader.hpp"  // read_whole, write_whole
#include "ridgeline/io/csv.hpp"

namespace ridgeline::io {

namespace {

using sweep::frame_plane;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// Empty when the plane's numbers are finite and |n| is within the tolerance of 1; sets `len`.
std::string check_plane(const double n[3], double d_mm, double& len) {
  const char* names[] = {"nx", "ny", "nz"};
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(n[i])) return std::string(names[i]) + " is not finite";
  if (!std::isfinite(d_mm)) return "d_mm is not finite";
  len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(std::fabs(len - 1.0) <= laser_planes_norm_tolerance))
    return "|n| = " + num(len) + ", not 1 within " + num(laser_planes_norm_tolerance);
  return {};
}

// A whole decimal number (digits only; the sign is handled by the caller).
bool parse_frame(std::string_view s, std::int64_t& out) {
  if (s.empty() || s.size() > 12) return false;
  std::int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = v;
  return true;
}

// A decimal number, the whole field (strtod also reads "nan" and "inf": the caller checks
// finiteness and says so).
bool parse_number(std::string_view s, double& out) {
  if (s.empty() || s.size() > 63) return false;
  char buf[64];
  s.copy(buf, s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf, &end);
  if (end != buf + s.size()) return false;
  out = v;  // an overflow is an infinity, which the caller refuses as not finite
  return true;
}

}  // namespace

outcome format_laser_planes_csv(const std::vector<frame_plane>& planes, std::string& out) {
  if (planes.empty()) return outcome::failure(status::invalid_argument, "no laser planes to write");
  std::map<std::int32_t, std::size_t> first;
  std::string text = std::string(laser_planes_csv_header) + "\n";
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const frame_plane& p = planes[i];
    const std::string where = "planes[" + std::to_string(i) + "]: ";
    if (p.frame < 0)
      return outcome::failure(status::invalid_argument, where + "negative frame number " + std::to_string(p.frame));
    if (!first.emplace(p.frame, i).second)
      return outcome::failure(status::invalid_argument, where + "frame " + std::to_string(p.frame) +
                                                            " appears twice (first in planes[" +
                                                            std::to_string(first[p.frame]) + "])");
    double len = 0.0;
    const std::string e = check_plane(p.n, p.d_mm, len);
    if (!e.empty()) return outcome::failure(status::invalid_argument, where + e);
    char line[160];
    std::snprintf(line, sizeof line, "%d,%.17g,%.17g,%.17g,%.17g\n", static_cast<int>(p.frame), p.n[0], p.n[1],
                  p.n[2], p.d_mm);
    text += line;
  }
  out = std::move(text);
  return outcome::success();
}

outcome parse_laser_planes_csv(std::string_view text, std::vector<frame_plane>& planes) {
  auto bad = [](std::size_t line_no, const std::string& what) {
    return outcome::failure(status::bad_format, "line " + std::to_string(line_no) + ": " + what);
  };
  if (text.empty()) return outcome::failure(status::bad_format, "empty file (no header)");
  std::vector<frame_plane> out;
  std::map<std::int32_t, std::size_t> first_line;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_no == 1) {
      if (line != laser_planes_csv_header) {
        std::string shown(line.substr(0, 60));
        return bad(1, std::string("expected the header \"") + laser_planes_csv_header + "\", found \"" + shown +
                          (line.size() > 60 ? "...\"" : "\""));
      }
      continue;
    }
    if (line.empty()) return bad(line_no, "empty line");
    const std::vector<std::string_view> f = split_csv_line(line);
    if (f.size() != 5)
      return bad(line_no, "expected 5 fields (frame,nx,ny,nz,d_mm), found " + std::to_string(f.size()));
    std::int64_t frame = 0;
    if (!f[0].empty() && f[0][0] == '-' && parse_frame(f[0].substr(1), frame))
      return bad(line_no, "negative frame number " + std::string(f[0]));
    if (!parse_frame(f[0], frame)) return bad(line_no, "frame \"" + std::string(f[0]) + "\" is not a whole number");
    if (frame > INT32_MAX) return bad(line_no, "frame " + std::string(f[0]) + " is above 2147483647");
    const char* names[] = {"nx", "ny", "nz", "d_mm"};
    double v[4];
    for (int k = 0; k < 4; ++k)
      if (!parse_number(f[static_cast<std::size_t>(k) + 1], v[k]))
        return bad(line_no, std::string(names[k]) + " \"" + std::string(f[static_cast<std::size_t>(k) + 1]) +
                                "\" is not a number");
    double len = 0.0;
    const std::string e = check_plane(v, v[3], len);
    if (!e.empty()) return bad(line_no, e);
    frame_plane p;
    p.frame = static_cast<std::int32_t>(frame);
    for (int k = 0; k < 3; ++k) p.n[k] = v[k] / len;
    p.d_mm = v[3] / len;
    const auto seen = first_line.emplace(p.frame, line_no);
    if (!seen.second)
      return bad(line_no, "frame " + std::to_string(p.frame) + " appears again (first on line " +
                              std::to_string(seen.first->second) + ")");
    out.push_back(p);
  }
  if (out.empty()) return bad(line_no, "no laser planes after the header");
  planes = std::move(out);
  return outcome::success();
}

outcome write_laser_planes_file(const std::string& path, const std::vector<frame_plane>& planes) {
  std::string text;
  const outcome o = format_laser_planes_csv(planes, text);
  if (!o.ok()) return outcome::failure(o.code, path + ": " + o.error);
  return detail::write_whole(path, text.data(), text.size());
}

outcome read_laser_planes_file(const std::string& path, std::vector<frame_plane>& planes) {
  std::string text;
  const outcome o = detail::read_whole(path, text);
  if (!o.ok()) return o;
  const outcome p = parse_laser_planes_csv(text, planes);
  if (!p.ok()) return outcome::failure(p.code, path + ": " + p.error);
  return outcome::success();
}

}  // namespace ridgeline::io
