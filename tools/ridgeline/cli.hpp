// ridgeline command-line tool: what the subcommands share (exit codes, argument parsing,
// messages).
#ifndef RIDGELINE_TOOLS_CLI_HPP
#define RIDGELINE_TOOLS_CLI_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/outcome.hpp"

namespace ridgeline::calib {
struct dot_grid_board;
}  // namespace ridgeline::calib

namespace ridgeline::cli {

/// Exit statuses of every subcommand.
enum exit_code : int {
  exit_ok = 0,
  exit_bad_input = 1,  ///< a bad or unreadable input file, a frame too large, an output error
  exit_usage = 2,      ///< bad command line: unknown subcommand or option, bad option value
};

/// One option a subcommand accepts: "--name" alone (a flag) or with a value ("--name V" or
/// "--name=V").
struct option_spec {
  const char* name;  ///< without the leading "--"
  bool takes_value;
};

/// A parsed command line: options in the order given, and the other arguments.
struct parsed_args {
  std::vector<std::pair<std::string, std::string>> options;
  std::vector<std::string> positionals;
  bool help = false;  ///< -h or --help was given

  bool has(const char* name) const;
  /// The value of the last occurrence of --name, or nullptr.
  const std::string* last(const char* name) const;
  /// Every value of --name, in order.
  std::vector<std::string> all(const char* name) const;
};

/// Parses argv[first..argc). "--" ends the options ("-" alone is a positional argument).
/// Returns an empty string, or the usage error ("unknown option '--x'", "option '--out' needs
/// a value").
std::string parse_args(int argc, char** argv, int first, const std::vector<option_spec>& specs,
                       parsed_args& out);

/// The start of every subcommand: parse_args from argv[2], then --help. Returns -1 when the
/// command should go on (options in `out`), else the exit status to return: exit_usage after
/// printing a usage error (also for a positional argument unless `positionals` is true),
/// exit_ok after printing the command's help.
int parse_command_args(int argc, char** argv, const char* command, const std::vector<option_spec>& specs,
                       parsed_args& out, bool positionals = false);

/// Parses a decimal integer in [lo, hi] (the whole string). Success, or invalid_argument with
/// the error for option `name` ("--frames: expected an integer in 1..100000, got 'x'").
io::outcome parse_int_option(const std::string& text, const char* name, std::int64_t lo,
                             std::int64_t hi, std::int64_t& out);
/// One integer option of a table: --name, its range, and where the value goes (left as it is
/// when the option is absent).
struct int_option {
  const char* name;
  std::int64_t lo, hi;
  std::int64_t* value;
};
/// Parses every option of `table` present in `a` (the last occurrence wins). Success or the
/// first error, as parse_int_option.
io::outcome parse_int_options(const parsed_args& a, const std::vector<int_option>& table);

/// Parses a finite decimal number in [lo, hi], as parse_int_option.
io::outcome parse_double_option(const std::string& text, const char* name, double lo, double hi,
                                double& out);

/// The usage text of a subcommand ("extract", "simulate", "demo", "calibrate", "map", "help"), or of the whole tool
/// for "" (the text of `ridgeline --help`). nullptr for an unknown subcommand.
const char* usage_text(const std::string& command);

/// Prints "ridgeline <command>: <message>" and a pointer to the help on stderr; returns
/// exit_usage.
int usage_error(const char* command, const std::string& message);

/// Prints "ridgeline <command>: <path>: <reason>" on stderr (after flushing what stdout holds, so
/// the lines already printed come first); returns exit_bad_input.
int input_error(const char* command, const std::string& path, const std::string& reason);

/// Prints "ridgeline <command>: <message>" on stderr (after flushing stdout, as input_error) for
/// a bad input whose message names the file itself; returns exit_bad_input.
int bad_input(const char* command, const std::string& message);

int run_extract(int argc, char** argv);
int run_simulate(int argc, char** argv);
int run_demo(int argc, char** argv);
// calib_cmds.cpp (status 2 "not available" in a build without Eigen)
int run_calibrate(int argc, char** argv);
int run_map(int argc, char** argv);
/// simulate --calib auto|two-step (run_simulate hands over when --calib is given).
int run_simulate_calib(int argc, char** argv);
/// volume_cmd.cpp: datum plane, segmentation and region volumes of a depth map.
int run_volume(int argc, char** argv);
/// scan_cmd.cpp: the whole chain on recorded or simulated frames (status 2 without Eigen).
int run_scan(int argc, char** argv);
/// receive_cmd.cpp: scans from a head over TCP or serial (status 2 without the port layer).
int run_receive(int argc, char** argv);
/// grid_cmd.cpp: the laser-grid stereo pipeline and its simulator (status 2 without Eigen).
int run_grid(int argc, char** argv);
int run_simulate_grid(int argc, char** argv);
/// The usage texts of "grid" and "simulate-grid" (nullptr for other commands).
const char* grid_usage_text(const std::string& command);
/// fuse_cmd.cpp: the whole laser-sweep chain (status 2 without ridgeline::host) and its usage
/// text (nullptr for other commands).
int run_fuse(int argc, char** argv);
const char* fuse_usage_text(const std::string& command);
/// separate_cmd.cpp: laser separation of a sweep's colour frames (issue 15).
int run_separate(int argc, char** argv);
const char* separate_usage_text(const std::string& command);
/// sweep_sim_cmd.cpp: the laser-sweep simulator (status 2 without Eigen) and its usage text
/// (nullptr for other commands).
int run_simulate_sweep(int argc, char** argv);
const char* sweep_sim_usage_text(const std::string& command);
/// stereo_calib_cmd.cpp: the usage text of "stereo-calibrate" and "stereo-board-pairs" (nullptr
/// for other commands).
const char* stereo_usage_text(const std::string& command);
/// sweep_calib_cmd.cpp: the usage text of "sweep-calibrate" and "simulate-sweep-boards"
/// (nullptr for other commands).
const char* sweep_calib_usage_text(const std::string& command);

/// photometric_cmd.cpp: normals from one RGB image and a lights file (status 2 without Eigen),
/// and its usage text (nullptr for other commands).
int run_photometric(int argc, char** argv);
const char* photometric_usage_text(const std::string& command);
/// calib_cmds.cpp (builds with Eigen only): a board spec "dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM]"
/// (3..64 rows and columns, at most 512 dots; the diameter defaults to half the pitch), as
/// `calibrate` and `stereo-calibrate` read --board. False when malformed or out of range.
bool parse_board(const std::string& spec, calib::dot_grid_board& b);

}  // namespace ridgeline::cli

#endif  // RIDGELINE_TOOLS_CLI_HPP
