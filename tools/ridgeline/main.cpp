// ridgeline: the host command-line tool. Subcommands: extract, simulate, demo, calibrate, map, volume,
// scan, help; stereo-calibrate and stereo-board-pairs (stereo_calib_cmd.cpp); sweep-calibrate and
// simulate-sweep-boards (sweep_calib_cmd.cpp); fuse (fuse_cmd.cpp).
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include "cli.hpp"

#ifndef RIDGELINE_TOOL_VERSION
#define RIDGELINE_TOOL_VERSION "unknown"
#endif

namespace ridgeline::cli {
int run_stereo_calibrate(int argc, char** argv);    // stereo_calib_cmd.cpp
int run_stereo_board_pairs(int argc, char** argv);  // stereo_calib_cmd.cpp
int run_sweep_calibrate(int argc, char** argv);       // sweep_calib_cmd.cpp
int run_simulate_sweep_boards(int argc, char** argv); // sweep_calib_cmd.cpp
}  // namespace ridgeline::cli

namespace {

using namespace ridgeline::cli;

int run_help(int argc, char** argv) {
  if (argc <= 2) {
    std::fputs(usage_text(""), stdout);
    return exit_ok;
  }
  if (argc > 3) return usage_error("help", "expected one command name");
  const std::string topic = argv[2];
  const char* text = usage_text(topic);
  if (text == nullptr) return usage_error("help", "unknown command '" + topic + "'");
  std::fputs(text, stdout);
  return exit_ok;
}

int dispatch(int argc, char** argv) {
  if (argc < 2) return usage_error("", "no command given");
  const std::string cmd = argv[1];
  if (cmd == "-h" || cmd == "--help") return run_help(1, argv);
  if (cmd == "--version") {
    std::printf("ridgeline %s\n", RIDGELINE_TOOL_VERSION);
    return exit_ok;
  }
  if (cmd == "help") return run_help(argc, argv);
  if (cmd == "extract") return run_extract(argc, argv);
  if (cmd == "simulate") return run_simulate(argc, argv);
  if (cmd == "demo") return run_demo(argc, argv);
  if (cmd == "calibrate") return run_calibrate(argc, argv);
  if (cmd == "map") return run_map(argc, argv);
  if (cmd == "volume") return run_volume(argc, argv);
  if (cmd == "scan") return run_scan(argc, argv);
  if (cmd == "receive") return run_receive(argc, argv);
  if (cmd == "grid") return run_grid(argc, argv);
  if (cmd == "simulate-grid") return run_simulate_grid(argc, argv);
  if (cmd == "fuse") return run_fuse(argc, argv);
  if (cmd == "stereo-calibrate") return run_stereo_calibrate(argc, argv);
  if (cmd == "stereo-board-pairs") return run_stereo_board_pairs(argc, argv);
  if (cmd == "photometric") return run_photometric(argc, argv);
  if (cmd == "separate") return run_separate(argc, argv);
  if (cmd == "sweep-calibrate") return run_sweep_calibrate(argc, argv);
  if (cmd == "simulate-sweep-boards") return run_simulate_sweep_boards(argc, argv);
  if (cmd == "simulate-sweep") return run_simulate_sweep(argc, argv);
  if (!cmd.empty() && cmd[0] == '-') return usage_error("", "unknown option '" + cmd + "'");
  return usage_error("", "unknown command '" + cmd + "'");
}

}  // namespace

int main(int argc, char** argv) {
  // Errors are values throughout; this only turns an exhausted heap (or a library exception)
  // into a message and status 1 instead of an abort.
  try {
    return dispatch(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fflush(stdout);
    std::fputs("ridgeline: out of memory\n", stderr);
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "ridgeline: internal error: %s\n", e.what());
  }
  return exit_bad_input;
}
