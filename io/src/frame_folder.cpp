// ridgeline io library: the frame folder of a laser sweep (see frame_folder.hpp).
#include "ridgeline/io/frame_folder.hpp"

#include <algorithm>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace ridgeline::io {

namespace fs = std::filesystem;

std::int64_t frame_number_of(const std::string& name) {
  const std::string prefix = "frame_", suffix = ".ppm";
  if (name.size() <= prefix.size() + suffix.size()) return -1;
  if (name.compare(0, prefix.size(), prefix) != 0) return -1;
  if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) return -1;
  std::int64_t n = 0;
  bool too_big = false;
  for (std::size_t i = prefix.size(); i < name.size() - suffix.size(); ++i) {
    const char c = name[i];
    if (c < '0' || c > '9') return -1;
    n = n * 10 + (c - '0');
    if (n > INT32_MAX) {
      too_big = true;
      n = INT32_MAX;  // keep scanning: a later non-digit still makes it no frame name
    }
  }
  return too_big ? -2 : n;
}

outcome list_frame_folder(const std::string& dir, std::vector<frame_file>& frames) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    return outcome::failure(status::io_error, dir + ": cannot list: " + ec.message());
  if (!fs::exists(st)) return outcome::failure(status::io_error, dir + ": no such directory");
  if (!fs::is_directory(st)) return outcome::failure(status::io_error, dir + ": not a directory");

  struct entry {
    std::int32_t frame;
    std::string name;
    std::string path;
  };
  std::vector<entry> found;
  fs::directory_iterator it(dir, ec);
  if (ec) return outcome::failure(status::io_error, dir + ": cannot list: " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    const std::int64_t n = frame_number_of(name);
    if (n == -1) continue;
    if (n == -2) return outcome::failure(status::bad_format, dir + ": " + name + ": frame number above 2147483647");
    std::error_code fe;
    if (!fs::is_regular_file(it->path(), fe))
      return outcome::failure(status::bad_format, dir + ": " + name + " is not a regular file");
    found.push_back({static_cast<std::int32_t>(n), name, it->path().string()});
  }
  if (ec) return outcome::failure(status::io_error, dir + ": cannot list: " + ec.message());
  if (found.empty()) return outcome::failure(status::not_found, dir + ": no frame_<n>.ppm files");
  // By number, then by name, so that the duplicate message is the same on every system.
  std::sort(found.begin(), found.end(), [](const entry& a, const entry& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.name < b.name;
  });
  for (std::size_t i = 1; i < found.size(); ++i)
    if (found[i].frame == found[i - 1].frame)
      return outcome::failure(status::bad_format, dir + ": frame " + std::to_string(found[i].frame) + " twice: " +
                                                      found[i - 1].name + " and " + found[i].name);
  std::vector<frame_file> out;
  out.reserve(found.size());
  for (entry& e : found) out.push_back({e.frame, std::move(e.path)});
  frames = std::move(out);
  return outcome::success();
}

}  // namespace ridgeline::io
