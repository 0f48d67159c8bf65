// ridgeline extract: stripe centres of PGM files as CSV.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "methods.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/extract/steger.hpp"
#include "ridgeline/io/pgm.hpp"

namespace ridgeline::cli {

namespace {

constexpr const char* command = "extract";

// Reads the method options into s; returns the usage error or "".
std::string settings_from(const parsed_args& a, method_settings& s) {
  std::int64_t v = 0;
  double d = 0.0;
  if (const std::string* m = a.last("method"))
    if (!parse_method(*m, s.method)) return "unknown method '" + *m + "' (dwmf, ggcm or steger)";
  if (const std::string* ax = a.last("axis")) {
    if (*ax == "rows")
      s.axis = stripe_axis::rows;
    else if (*ax == "cols")
      s.axis = stripe_axis::cols;
    else
      return "unknown axis '" + *ax + "' (rows or cols)";
  }
  if (const std::string* k = a.last("k"))
    if (const io::outcome r = parse_k_option(*k, s); !r.ok()) return r.error;
  if (const std::string* f = a.last("filter")) {
    if (const io::outcome r = parse_int_option(*f, "filter", 1, max_mean_filter_width_px, v); !r.ok()) return r.error;
    if (v % 2 == 0) return "--filter: the mean filter width must be odd, got " + *f;
    s.mean_filter_width_px = static_cast<std::int32_t>(v);
  }
  if (const std::string* p = a.last("policy"))
    if (!parse_policy(*p, s.policy)) return "unknown policy '" + *p + "' (best, strongest, first, last, nearest or leading-edge)";
  if (const std::string* c = a.last("centre"))
    if (!centre_estimator_from_string(c->c_str(), s.centre))
      return "unknown centre estimator '" + *c + "' (cog, peak, two or robust)";
  if (const std::string* w = a.last("weight")) {
    if (*w == "density") s.weight = centroid_weight::density;
    else if (*w == "linear") s.weight = centroid_weight::linear;
    else return "unknown weight '" + *w + "' (density or linear)";
  }
  if (const std::string* t = a.last("threshold")) {
    if (const io::outcome r = parse_int_option(*t, "threshold", 0, 65535, v); !r.ok()) return r.error;
    s.ggcm_threshold_dn = static_cast<std::int32_t>(v);
  }
  if (const std::string* sg = a.last("sigma")) {
    if (const io::outcome r = parse_double_option(*sg, "sigma", steger_min_sigma_q8 / 256.0,
                                      steger_max_sigma_q8 / 256.0, d); !r.ok())
      return r.error;
    s.steger_sigma_q8 = static_cast<std::int32_t>(std::lround(d * 256.0));
  }
  if (const std::string* c = a.last("curvature")) {
    if (const io::outcome r = parse_double_option(*c, "curvature", 0.0, 65536.0, d); !r.ok()) return r.error;
    s.steger_curvature_q8 = static_cast<std::int32_t>(std::lround(d * 256.0));
  }
  return {};
}

int fail(const std::string& file, const std::string& reason) { return input_error(command, file, reason); }

}  // namespace

int run_extract(int argc, char** argv) {
  const std::vector<option_spec> specs = {{"method", true}, {"axis", true},      {"k", true},
                                          {"filter", true}, {"policy", true},    {"threshold", true},
                                          {"sigma", true},  {"curvature", true}, {"centre", true},
                                          {"weight", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a, true); rc >= 0) return rc;
  method_settings s;
  std::string err = settings_from(a, s);
  if (!err.empty()) return usage_error(command, err);
  if (a.positionals.empty()) return usage_error(command, "no input files");

  frame_runner runner;
  std::vector<stripe_point> points;
  std::string out = std::string(io::point_csv_header) + "\n";
  std::fputs(out.c_str(), stdout);
  for (std::size_t frame = 0; frame < a.positionals.size(); ++frame) {
    const std::string& file = a.positionals[frame];
    io::pgm_read_result r = io::read_pgm_file(file);
    if (!r.ok()) return fail(file, r.message);
    const io::outcome o = r.image.wide() ? runner.run(s, r.image.view16(), points)
                                           : runner.run(s, r.image.view8(), points);
    if (!o.ok()) return fail(file, o.error);
    out.clear();
    const std::string prefix = std::to_string(frame) + ",";
    for (std::size_t line = 0; line < points.size(); ++line) {
      out += prefix;
      out += std::to_string(line);
      out.push_back(',');
      if (points[line].valid()) io::append_q8(out, points[line].x.q8);
      out.push_back('\n');
    }
    if (std::fwrite(out.data(), 1, out.size(), stdout) != out.size()) break;
  }
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::fprintf(stderr, "ridgeline %s: error writing to standard output\n", command);
    return exit_bad_input;
  }
  return exit_ok;
}

}  // namespace ridgeline::cli
