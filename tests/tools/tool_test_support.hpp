// Helpers for the host tool tests: a scratch directory per test, files, and running the
// `ridgeline` executable as a child process (tests may allocate and use the OS freely).
// run_tool needs RIDGELINE_CLI_PATH (tests/tools/CMakeLists.txt defines it for the tool tests).
#ifndef RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP
#define RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP

#include <doctest/doctest.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#ifndef RIDGELINE_TOOLS_TEST_WORK_DIR
#error "RIDGELINE_TOOLS_TEST_WORK_DIR must name a scratch directory (tests/tools/CMakeLists.txt)."
#endif

extern char** environ;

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

#ifdef RIDGELINE_CLI_PATH
/// The outcome of one run of the tool.
struct run_result {
  bool exited = false;  ///< false: killed by a signal (a crash)
  int status = -1;      ///< the exit status when exited, else -1
  int signal = 0;       ///< the signal otherwise
  std::string out;
  std::string err;
};

/// Runs `ridgeline args...`, stdout and stderr captured in files of the scratch directory,
/// stdin from `stdin_path` when it is not empty.
inline run_result run_tool(const std::vector<std::string>& args, const std::string& stdin_path = "") {
  static int counter = 0;
  const fs::path dir = fs::path(RIDGELINE_TOOLS_TEST_WORK_DIR) / "runs";
  fs::create_directories(dir);
  const std::string out_path = (dir / ("run" + std::to_string(counter) + ".out")).string();
  const std::string err_path = (dir / ("run" + std::to_string(counter) + ".err")).string();
  ++counter;
  std::vector<std::string> argv_s{RIDGELINE_CLI_PATH};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!stdin_path.empty()) posix_spawn_file_actions_addopen(&actions, 0, stdin_path.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv_s[0].c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE_MESSAGE(rc == 0, "cannot start " << argv_s[0]);
  int wstatus = 0;
  REQUIRE(waitpid(pid, &wstatus, 0) == pid);
  run_result r;
  r.exited = WIFEXITED(wstatus);
  r.status = r.exited ? WEXITSTATUS(wstatus) : -1;
  r.signal = WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0;
  r.out = read_file(out_path);
  r.err = read_file(err_path);
  return r;
}
#endif

}  // namespace tool_test

#endif  // RIDGELINE_TESTS_TOOLS_TOOL_TEST_SUPPORT_HPP
