// ridgeline volume: datum plane, segmentation and region measures of a depth map directory
// (depth.json + depth.pgm), as a table on stdout and a JSON report.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/volume_report.hpp"

namespace ridgeline::cli {

namespace {

constexpr const char* command = "volume";

// "roi:X0,Y0,X1,Y1" (inclusive cells) to a cell_rect; the size check against the map comes later.
bool parse_roi(const std::string& text, cell_rect& out) {
  if (text.compare(0, 4, "roi:") != 0) return false;
  std::int64_t v[4] = {0, 0, 0, 0};
  std::size_t pos = 4;
  for (int k = 0; k < 4; ++k) {
    const std::size_t end = k < 3 ? text.find(',', pos) : text.size();
    if (end == std::string::npos) return false;
    if (!parse_int_option(text.substr(pos, end - pos), "plane", 0, 32766, v[k]).ok()) return false;
    pos = end + 1;
  }
  if (v[2] < v[0] || v[3] < v[1]) return false;
  out = cell_rect{static_cast<std::int32_t>(v[0]), static_cast<std::int32_t>(v[1]),
                  static_cast<std::int32_t>(v[2] - v[0] + 1), static_cast<std::int32_t>(v[3] - v[1] + 1)};
  return true;
}

}  // namespace

int run_volume(int argc, char** argv) {
  const std::vector<option_spec> specs = {{"map", true},           {"plane", true},         {"threshold-um", true},
                                          {"otsu", true},          {"min-height-um", true}, {"min-area-mm2", true},
                                          {"drop-border", false},  {"rim-cells", true},     {"datum-ring-cells", true},
                                          {"json", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* dir = a.last("map");
  if (dir == nullptr || dir->empty()) return usage_error(command, "--map DIR is required");

  io::volume_options opt;
  if (const std::string* p = a.last("plane")) {
    if (*p == "auto") {
      opt.plane = io::volume_plane_mode::automatic;
    } else if (*p == "none") {
      opt.plane = io::volume_plane_mode::none;
    } else if (parse_roi(*p, opt.plane_roi)) {
      opt.plane = io::volume_plane_mode::roi;
    } else {
      return usage_error(command, "--plane: expected auto, none or roi:X0,Y0,X1,Y1 (cells, X0 <= X1, Y0 <= Y1), got '" +
                                      *p + "'");
    }
  }
  const std::string* t = a.last("threshold-um");
  const std::string* o = a.last("otsu");
  if (t != nullptr && o != nullptr) return usage_error(command, "--threshold-um and --otsu exclude each other");
  if (t != nullptr) {
    std::int64_t v = 0;
    if (const io::outcome r = parse_int_option(*t, "threshold-um", -1000000000, 1000000000, v); !r.ok())
      return usage_error(command, r.error);
    opt.threshold = io::volume_threshold_mode::fixed;
    opt.threshold_um = static_cast<std::int32_t>(v);
  } else if (o != nullptr) {
    if (*o == "1d")
      opt.threshold = io::volume_threshold_mode::otsu_1d;
    else if (*o == "3d")
      opt.threshold = io::volume_threshold_mode::otsu_3d;
    else
      return usage_error(command, "--otsu: expected 1d or 3d, got '" + *o + "'");
  }
  std::int64_t min_height = 0, rim = opt.rim_margin_cells, ring = opt.datum_ring_cells;
  if (const io::outcome r = parse_int_options(a, {int_option{"min-height-um", -1000000000, 1000000000, &min_height},
                                    int_option{"rim-cells", 0, scan_limits::max_rim_margin_cells, &rim},
                                    int_option{"datum-ring-cells", 0, scan_limits::max_datum_ring_cells, &ring}}); !r.ok())
    return usage_error(command, r.error);
  opt.min_height_um = static_cast<std::int32_t>(min_height);
  opt.rim_margin_cells = static_cast<std::int32_t>(rim);
  opt.datum_ring_cells = static_cast<std::int32_t>(ring);
  if (const std::string* v = a.last("min-area-mm2"))
    if (const io::outcome r = parse_double_option(*v, "min-area-mm2", 0.0, scan_limits::max_min_area_mm2, opt.min_area_mm2); !r.ok())
      return usage_error(command, r.error);
  opt.drop_border_regions = a.has("drop-border");

  io::depth_map_data data;
  io::outcome r = io::read_depth_map_dir(*dir, data);
  if (!r.ok()) return input_error(command, *dir, r.error);
  io::volume_report report;
  r = io::analyse_depth_map(data.view(), opt, report);
  if (!r.ok()) return input_error(command, *dir, r.error);

  if (report.plane_mode == io::volume_plane_mode::none)
    std::printf("map %d x %d cells, %d x %d um, %lld valid; plane: none\n", report.width_cells,
                report.height_cells, report.dx_um, report.dy_um, static_cast<long long>(report.valid_cells));
  else
    std::printf("map %d x %d cells, %d x %d um, %lld valid; plane (%s): tilt %.4f deg, rms %.2f um, %lld cells used, "
                "%lld rejected\n",
                report.width_cells, report.height_cells, report.dx_um, report.dy_um,
                static_cast<long long>(report.valid_cells), io::to_string(report.plane_mode), report.plane_tilt_deg,
                report.plane.rms_residual_um, static_cast<long long>(report.plane.used_cells),
                static_cast<long long>(report.plane.rejected_cells));
  const segment_stats& g = report.segmentation;
  std::printf("threshold (%s): %d um; %zu runs, %zu blobs, %zu kept, %zu too low, %zu too small, %zu at the border\n",
              io::to_string(report.threshold_mode), report.threshold_um, g.runs, g.blobs, g.kept, g.dropped_low,
              g.dropped_small, g.dropped_border);
  std::fputs(io::volume_report_table(report).c_str(), stdout);

  if (const std::string* json = a.last("json")) {
    const std::string text = io::volume_report_json(report);
    r = io::write_bytes_file(*json, text.data(), text.size());
    if (!r.ok()) return input_error(command, *json, r.error);
  }
  return exit_ok;
}

}  // namespace ridgeline::cli
