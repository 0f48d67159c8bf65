// Helpers for the host tool tests: a scratch directory per test, files, and running the
// `ridgeline` executable as a child process (tests may allocate and use the OS freely).
#ifndef RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP
#define RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#ifndef RIDGELINE_TOOLS_TEST_WORK_DIR
#error "RIDGELINE_TOOLS_TEST_WORK_DIR must name a scratch directory (tests/tools/CMakeLists.txt)."
#endif

namespace tool_test {

namespace fs = std::filesystem;

/// A fresh, empty directory under the build tree's scratch directory.
inline fs::path fresh_dir(const std::string& name) {
  const fs::path p = fs::path(RIDGELINE_TOOLS_TEST_WORK_DIR) / name;
  std::error_code ec;
  fs::remove_all(p, ec);
  fs::create_directories(p);
  return p;
}

inline std::vector<std::uint8_t> bytes_of(const std::string& s) {
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

inline void write_file(const fs::path& p, const std::string& content) {
  std::ofstream f(p, std::ios::binary);
  f.write(content.data(), static_cast<std::streamsize>(content.size()));
}

inline void write_file(const fs::path& p, const std::vector<std::uint8_t>& content) {
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(content.data()), static_cast<std::streamsize>(content.size()));
}

inline std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

}  // namespace tool_test

#endif  // RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP
