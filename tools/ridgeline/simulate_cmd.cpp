// ridgeline simulate: synthetic frames to PGM files, ground truth to CSV.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"
#include "methods.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/pgm.hpp"
#include "scenes.hpp"

namespace ridgeline::cli {

namespace {

constexpr const char* command = "simulate";

int output_error(const std::string& path, const std::string& reason) { return input_error(command, path, reason); }

}  // namespace

int run_simulate(int argc, char** argv) {
  // A calibration data set (calib_cmds.cpp) when --calib is given.
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") break;
    if (arg == "--calib" || arg.compare(0, 8, "--calib=") == 0) {
      bool help = false;
      for (int k = 2; k < argc; ++k) help = help || std::string(argv[k]) == "--help" || std::string(argv[k]) == "-h";
      if (help) {
        std::fputs(usage_text(command), stdout);
        return exit_ok;
      }
      return run_simulate_calib(argc, argv);
    }
  }
  const std::vector<option_spec> specs = {{"scenario", true}, {"frames", true}, {"width", true},
                                          {"height", true},   {"seed", true},   {"out", true},
                                          {"list", false}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  if (a.has("list")) {
    for (sim::scenario_id id : sim::all_scenarios) std::printf("%s\n", sim::to_string(id));
    return exit_ok;
  }

  const std::string* name = a.last("scenario");
  if (name == nullptr) return usage_error(command, "--scenario is required (see --list)");
  sim::scenario_id id{};
  if (!parse_scenario(*name, id))
    return usage_error(command, "unknown scenario '" + *name + "' (one of " + scenario_names() + ")");
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out DIR is required");

  std::int64_t frames = 10, width = 640, height = 480, seed = 1;
  if (const io::outcome r = parse_int_options(a, {int_option{"frames", 1, 100000, &frames}, int_option{"width", 1, tool_max_line_px, &width},
                           int_option{"height", 1, tool_max_line_px, &height},
                           int_option{"seed", 0, INT64_MAX, &seed}}); !r.ok()) return usage_error(command, r.error);

  const sim::stripe_scenario s =
      sim::make_scenario(id, static_cast<int>(width), static_cast<int>(height));
  if (sim::validate(s) != status::ok)
    return usage_error(command, "scenario '" + *name + "' cannot be rendered at " + std::to_string(width) +
                                    " x " + std::to_string(height) + " px");

  std::error_code ec;
  const std::filesystem::path dir(*out_dir);
  std::filesystem::create_directories(dir, ec);
  if (ec) return output_error(*out_dir, "cannot create the directory: " + ec.message());

  // At least 4 digits, more when needed, so that a shell glob lists frames in order.
  int digits = 1;
  for (std::int64_t n = frames - 1; n >= 10; n /= 10) ++digits;
  if (digits < 4) digits = 4;

  sim_frame f;
  std::string truth = std::string(io::point_csv_header) + "\n";
  const std::uint32_t maxval = sim::full_scale_dn(s.bit_depth);
  for (std::int64_t n = 0; n < frames; ++n) {
    if (f.render(s, static_cast<std::uint64_t>(seed) + static_cast<std::uint64_t>(n)) != status::ok)
      return usage_error(command, "scenario '" + *name + "' cannot be rendered");
    std::string number = std::to_string(n);
    if (number.size() < static_cast<std::size_t>(digits))
      number.insert(0, static_cast<std::size_t>(digits) - number.size(), '0');
    const std::string file = "frame_" + number + ".pgm";
    const std::string path = (dir / file).string();
    const io::outcome o = f.wide() ? io::write_pgm_file(path, f.view16(), maxval)
                                     : io::write_pgm_file(path, f.view8(), maxval);
    if (!o.ok()) return output_error(path, o.error);
    for (std::size_t row = 0; row < f.truth.size(); ++row) {
      truth += std::to_string(n);
      truth.push_back(',');
      truth += std::to_string(row);
      truth.push_back(',');
      if (f.truth[row].present) io::append_fixed(truth, f.truth[row].x_px, 6);
      truth.push_back('\n');
    }
  }

  const std::string truth_path = (dir / "truth.csv").string();
  std::FILE* t = std::fopen(truth_path.c_str(), "wb");
  if (t == nullptr) return output_error(truth_path, "cannot create the file");
  const bool written = std::fwrite(truth.data(), 1, truth.size(), t) == truth.size();
  if (std::fclose(t) != 0 || !written) return output_error(truth_path, "write error");

  std::printf("ridgeline simulate: %lld frame%s of '%s', %lld x %lld px, %d-bit, in %s (truth.csv)\n",
              static_cast<long long>(frames), frames == 1 ? "" : "s", name->c_str(),
              static_cast<long long>(width), static_cast<long long>(height), s.bit_depth,
              out_dir->c_str());
  return exit_ok;
}

}  // namespace ridgeline::cli
