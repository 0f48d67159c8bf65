// ridgeline scan: the whole measuring chain (measure/scan_volume.hpp) on recorded frames
// (DIR/frame_<n>.pgm) or on the scan simulator (sim/scan_scene.hpp): extraction, mapping, depth
// map per frame; datum plane, segmentation and rim-inclusive eq.-16 volumes per scan. Writes the
// depth map files, a preview, point clouds and OUTDIR/report.json. Needs Eigen (the mapping):
// without it the command exits with status 2.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "methods.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/height_preview.hpp"
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/volume_report.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_match.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"
#endif

namespace ridgeline::cli {

#ifndef RIDGELINE_TOOL_HAS_CALIB

int run_scan(int argc, char** argv) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(usage_text("scan"), stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline scan: scan is not available in this build (built without Eigen)\n");
  return exit_usage;
}

#else

namespace {

namespace fs = std::filesystem;
using clock_type = std::chrono::steady_clock;

constexpr const char* command = "scan";

// Capacities of the chain: lines and line lengths as the other commands (tool_max_line_px),
// maps up to 16384 cells across, and the run / label tables of `ridgeline volume`.
constexpr std::int32_t max_map_width_cells = 16384;
constexpr std::int32_t max_scan_frames = io::depth_map_max_side_cells;  // one map row per frame
template <typename Pixel>
using chain_type = scan_volume<Pixel, tool_max_line_px, static_cast<std::size_t>(tool_max_line_px),
                               static_cast<std::size_t>(max_map_width_cells), io::volume_max_runs,
                               io::volume_max_labels>;

int fail(const std::string& message) {
  std::fflush(stdout);
  std::fprintf(stderr, "ridgeline %s: %s\n", command, message.c_str());
  return exit_bad_input;
}

double ms_since(clock_type::time_point t0) {
  return std::chrono::duration<double, std::milli>(clock_type::now() - t0).count();
}

std::string fixed(double v, int decimals) { return io::format_fixed(v, decimals); }

// The frames of a recorded scan: DIR/frame_<n>.pgm, n = 0, 1, 2, ... (decimal, leading zeros
// allowed: frame_7.pgm and frame_0007.pgm are both frame 7). Other files are ignored. Every
// number 0..N-1 must be there exactly once: a gap or a name given twice is an error.
std::string list_frames(const std::string& dir, std::vector<std::string>& paths) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return dir + ": not a directory (or cannot be read)";
  std::map<std::int64_t, std::string> found;
  fs::directory_iterator it(dir, ec), end;
  if (ec) return dir + ": cannot read the directory: " + ec.message();
  for (; it != end; it.increment(ec)) {
    if (ec) return dir + ": cannot read the directory: " + ec.message();
    const std::string name = it->path().filename().string();
    if (name.size() < 11 || name.compare(0, 6, "frame_") != 0 || name.compare(name.size() - 4, 4, ".pgm") != 0) continue;
    const std::string digits = name.substr(6, name.size() - 10);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::size_t nz = digits.find_first_not_of('0');
    const std::string sig = nz == std::string::npos ? "0" : digits.substr(nz);
    if (sig.size() > 9) return dir + "/" + name + ": frame number too large (at most " + std::to_string(max_scan_frames) + " frames)";
    const std::int64_t n = std::stoll(sig);
    const auto prev = found.find(n);
    if (prev != found.end())
      return dir + ": " + fs::path(prev->second).filename().string() + " and " + name + " both name frame " +
             std::to_string(n);
    found[n] = it->path().string();
  }
  if (found.empty()) return dir + ": no frame files (expected frame_0.pgm or frame_0000.pgm, frame_1.pgm, ...)";
  std::int64_t expect = 0;
  for (const auto& kv : found) {
    if (kv.first != expect)
      return dir + ": frame " + std::to_string(expect) + " is missing (found " + std::to_string(found.size()) +
             " frame files numbered up to " + std::to_string(found.rbegin()->first) +
             "): frames must be numbered 0, 1, 2, ... without gaps";
    ++expect;
  }
  if (expect > max_scan_frames)
    return dir + ": " + std::to_string(expect) + " frames, at most " + std::to_string(max_scan_frames) + " (one map row each)";
  paths.clear();
  for (const auto& kv : found) paths.push_back(kv.second);
  return {};
}


// The measured stripe points of a frame along an axis (axis auto: as calibrate chooses).
template <typename Pixel>
std::size_t measured_points(frame_runner& runner, image_view<Pixel> img, stripe_axis axis, const method_settings& k) {
  method_settings s;
  s.axis = axis;
  s.k_auto = k.k_auto;
  s.gradient_threshold_dn = k.gradient_threshold_dn;
  std::vector<stripe_point> pts;
  if (!runner.run(s, img, pts).ok()) return 0;
  std::size_t n = 0;
  for (const stripe_point& p : pts) n += p.source == point_source::measured ? 1u : 0u;
  return n;
}

const char* to_string(labelling_overflow o) {
  return o == labelling_overflow::runs ? "foreground runs" : "provisional labels (separate foreground pieces)";
}

struct scan_options {
  std::string calib_path;       // empty: the simulator's exact calibration
  std::string frames_dir;       // recorded frames, or
  std::string part_name;        // --simulate
  sim::scan_part part{};
  std::string out_dir;
  bool write_frames = false;
  bool reflection = false;
  std::uint64_t seed = 1;
  std::int32_t pitch_um = 100;
  double pitch_mm = 0.1;
  std::int32_t cell_um = scan_defaults::cell_um;
  int axis_choice = 2;  // 0 rows, 1 cols, 2 auto
  std::int32_t threshold_um = scan_defaults::threshold_um;
  double min_area_mm2 = scan_defaults::min_area_mm2;
  std::int32_t rim_cells = scan_defaults::rim_margin_cells;
  std::int32_t datum_ring_cells = scan_defaults::datum_ring_cells;
  reflection_side reflection_side_choice = reflection_side::none;
  bool reflection_side_given = false;
  bool transparent = false;            // --material transparent
  spot_policy policy = spot_policy::best;
  bool policy_given = false;
  double reflection_intensity = 0.35;  // --reflection-intensity (simulator)
  centre_estimator centre = centre_estimator::cog;
  centroid_weight weight = centroid_weight::density;  // --weight
  std::int32_t max_gap_um = scan_defaults::max_gap_um;
  method_settings k{};  // --k: only k_auto and gradient_threshold_dn are used
};

// Where the frames come from: files, or the simulator.
struct frame_source {
  bool simulate = false;
  std::vector<std::string> paths;
  sim::scan_setup setup{};
  std::unique_ptr<sim::scan_workspace> ws;
  std::vector<sim::scan_column_truth> truth;
  double render_ms = 0.0, read_ms = 0.0;

  std::int32_t count() const { return simulate ? setup.frame_count : static_cast<std::int32_t>(paths.size()); }
  std::string name(std::int32_t n) const {
    return simulate ? "simulated frame " + std::to_string(n) : paths[static_cast<std::size_t>(n)];
  }
  // Frame n into img; "" or the error.
  std::string get(std::int32_t n, io::pgm_image& img) {
    const clock_type::time_point t0 = clock_type::now();
    if (!simulate) {
      io::pgm_read_result r = io::read_pgm_file(paths[static_cast<std::size_t>(n)]);
      read_ms += ms_since(t0);
      if (!r.ok()) return paths[static_cast<std::size_t>(n)] + ": " + r.message;
      img = std::move(r.image);
      return {};
    }
    const sim::calib_scene& sc = setup.scene;
    img.width_px = sc.width_px;
    img.height_px = sc.height_px;
    img.maxval = 255;
    img.bit_depth = 8;
    img.pixels16.clear();
    img.pixels8.resize(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px));
    const mutable_image_view<std::uint8_t> view{img.pixels8.data(), sc.width_px, sc.height_px, sc.width_px, 8};
    if (!ws) ws = std::make_unique<sim::scan_workspace>();
    truth.resize(static_cast<std::size_t>(sc.width_px));
    // The part is set by the caller through `part`.
    const status st = sim::render_scan_frame(setup, *part, n, view, truth.data(), truth.size(), *ws);
    render_ms += ms_since(t0);
    if (st != status::ok) return "simulated frame " + std::to_string(n) + ": rendering failed: " + ridgeline::to_string(st);
    return {};
  }
  const sim::scan_part* part = nullptr;
};

struct scan_outcome {
  std::vector<scan_region> regions;
  scan_volume_result result{};
  scan_volume_stats stats{};
  depth_build_stats depth{};
  io::depth_map_data map;  // the depth map, heights above the datum plane (vertical offset, um)
  std::vector<std::int32_t> labels;  // per cell: 0, or k + 1 in region k (the preview's outlines)
  stripe_axis axis = stripe_axis::rows;
  scan_volume_config used{};  // the chain's configuration, the side and leading end resolved
  std::int32_t frame_width = 0, frame_height = 0;
  std::uint32_t maxval = 0;
  int bit_depth = 0;
  double chain_ms = 0.0, finish_ms = 0.0;
};

template <typename Pixel>
image_view<Pixel> view_of(const io::pgm_image& img);
template <>
image_view<std::uint8_t> view_of<std::uint8_t>(const io::pgm_image& img) { return img.view8(); }
template <>
image_view<std::uint16_t> view_of<std::uint16_t>(const io::pgm_image& img) { return img.view16(); }

// Runs the chain over every frame of src (frame 0 already in `first`). "" or the error.
template <typename Pixel>
std::string run_chain(const scan_options& opt, const calib::sensor_calibration& cal, frame_source& src,
                      io::pgm_image& first, const fs::path& frames_out, scan_outcome& out) {
  out.frame_width = first.width_px;
  out.frame_height = first.height_px;
  out.maxval = first.maxval;
  out.bit_depth = first.bit_depth;
  // The stripe axis.
  if (opt.axis_choice == 2) {
    frame_runner runner;
    const std::size_t pr = measured_points(runner, view_of<Pixel>(first), stripe_axis::rows, opt.k);
    const std::size_t pc = measured_points(runner, view_of<Pixel>(first), stripe_axis::cols, opt.k);
    out.axis = pc > pr ? stripe_axis::cols : stripe_axis::rows;
  } else {
    out.axis = opt.axis_choice == 1 ? stripe_axis::cols : stripe_axis::rows;
  }
  const std::int32_t lines = out.axis == stripe_axis::cols ? first.width_px : first.height_px;
  const std::int32_t line_len = out.axis == stripe_axis::cols ? first.height_px : first.width_px;
  if (lines > tool_max_line_px || line_len > tool_max_line_px)
    return src.name(0) + ": frame " + std::to_string(first.width_px) + " x " + std::to_string(first.height_px) +
           " px: lines of at most " + std::to_string(tool_max_line_px) + " px and at most " +
           std::to_string(tool_max_line_px) + " lines";

  // The map (measure/scan_plan.hpp): X over the platform the camera sees, Y = frame index x pitch.
  const std::int32_t height = src.count();
  const result<scan_map_plan> plan = plan_scan_map(cal, opt.cell_um, height, opt.pitch_um, max_map_width_cells);
  if (!plan) {
    double x_lo = 0.0, x_hi = 0.0;
    switch (plan.error()) {
      case status::not_found:
        return "the calibration does not see the platform (no image border point maps to world Z = 0)";
      case status::too_large:
        (void)calib::platform_x_range_mm(cal, x_lo, x_hi);
        return "the platform the camera sees is " + fixed(x_hi - x_lo, 1) + " mm wide: " +
               fixed(std::ceil(x_hi * 1000.0 / opt.cell_um) - std::floor(x_lo * 1000.0 / opt.cell_um) + 1.0, 0) +
               " cells of " + std::to_string(opt.cell_um) + " um, at most " + std::to_string(max_map_width_cells) +
               " (use a larger --cell-um)";
      case status::numeric_failure: return "the platform view lies beyond +-2000 m: a broken calibration";
      default: return "cannot plan a depth map of " + std::to_string(height) + " rows";
    }
  }
  std::vector<std::int32_t> cells(plan->cell_count());
  const result<depth_map> map = plan->map_over(cells.data());
  if (!map)
    return "cannot make a depth map of " + std::to_string(plan->width_cells) + " x " + std::to_string(height) + " cells";

  scan_settings settings;
  settings.extraction = default_config_for_bit_depth(first.bit_depth);
  settings.extraction.axis = out.axis;
  settings.extraction.centre = opt.centre;
  settings.extraction.weight = opt.weight;
  settings.extraction.k_mode = opt.k.k_auto ? threshold_mode::automatic : threshold_mode::fixed;
  if (!opt.k.k_auto) settings.extraction.gradient_threshold_dn = opt.k.gradient_threshold_dn;
  settings.extraction.policy = opt.policy;
  settings.policy_given = opt.policy_given;
  settings.cell_um = opt.cell_um;
  settings.pitch_um = opt.pitch_um;
  settings.max_gap_um = opt.max_gap_um;
  settings.threshold_um = opt.threshold_um;
  settings.min_area_mm2 = opt.min_area_mm2;
  settings.rim_margin_cells = opt.rim_cells;
  settings.datum_ring_cells = opt.datum_ring_cells;
  settings.transparent = opt.transparent;
  settings.reflection = opt.reflection_side_choice;
  settings.reflection_given = opt.reflection_side_given;
  if (validate(settings) != status::ok) return "the scan settings are out of range";
  const scan_volume_config cfg = make_scan_volume_config(settings);
  auto chain = std::make_unique<chain_type<Pixel>>();
  if (chain->begin(cal, *map, cfg) != status::ok) {
    if (needs_rising_end(cfg))
      return "the calibration does not say which way the stripe moves along the " +
             std::string(out.axis == stripe_axis::cols ? "columns" : "rows") +
             " when the surface rises (needed by --policy leading-edge and --reflection-side auto): give the "
             "side with --reflection-side after|before and another --policy";
    return "the chain refused its configuration";
  }
  out.used = chain->config();

  io::pgm_image img;
  for (std::int32_t n = 0; n < height; ++n) {
    io::pgm_image& f = n == 0 ? first : img;
    if (n > 0) {
      const std::string e = src.get(n, img);
      if (!e.empty()) return e;
      if (img.width_px != out.frame_width || img.height_px != out.frame_height)
        return src.name(n) + ": size " + std::to_string(img.width_px) + " x " + std::to_string(img.height_px) +
               " px differs from frame 0's " + std::to_string(out.frame_width) + " x " +
               std::to_string(out.frame_height) + " px";
      if (img.maxval != out.maxval)
        return src.name(n) + ": maxval " + std::to_string(img.maxval) + " differs from frame 0's " +
               std::to_string(out.maxval);
    }
    if (!frames_out.empty()) {
      std::string num = std::to_string(n);
      if (num.size() < 4) num.insert(0, 4 - num.size(), '0');
      const std::string p = (frames_out / ("frame_" + num + ".pgm")).string();
      const io::outcome o = io::write_pgm_file(p, f.view8(), 255);
      if (!o.ok()) return p + ": " + o.error;
    }
    const clock_type::time_point t0 = clock_type::now();
    const status st = chain->push_frame_trigger(view_of<Pixel>(f), n);
    out.chain_ms += ms_since(t0);
    if (st != status::ok) return src.name(n) + ": the chain refused the frame: " + ridgeline::to_string(st);
  }
  out.stats = chain->stats();

  const clock_type::time_point t0 = clock_type::now();
  out.regions.assign(io::volume_max_labels, scan_region{});
  std::vector<std::uint8_t> mask(cells.size());
  const result<scan_volume_result> r = chain->finish(out.regions.data(), out.regions.size(), mask.data(), mask.size());
  out.finish_ms = ms_since(t0);
  // The builder's last row is flushed by finish(): the map and its counts are complete only now
  // (and the heights are above the datum plane once the plane fit succeeded).
  out.depth = chain->depth_stats();
  out.map = io::depth_map_data::copy_of(chain->map());
  if (!r) {
    if (r.error() == status::buffer_full)
      return "segmentation tables overflowed: more than " +
             std::to_string(chain->segmentation().overflow() == labelling_overflow::runs ? io::volume_max_runs
                                                                                         : io::volume_max_labels) +
             " " + to_string(chain->segmentation().overflow()) + " at threshold " + std::to_string(opt.threshold_um) +
             " um; the map is too fragmented (noise above the threshold?): raise --threshold-um";
    std::int64_t valid = 0;
    for (std::int32_t v : out.map.heights_um) valid += v != depth_invalid_um ? 1 : 0;
    if (r.error() == status::not_found)
      return "datum plane fit failed: too few valid cells (" + std::to_string(valid) + " of " +
             std::to_string(cells.size()) + "): no stripe found in the frames, or a calibration of another sensor?";
    return std::string("the analysis failed: ") + ridgeline::to_string(r.error());
  }
  out.result = *r;
  out.regions.resize(r->regions_written);
  io::region_labels_of(chain->segmentation(), out.map.width_cells, out.map.height_cells, out.labels);
  return {};
}

}  // namespace

int run_scan(int argc, char** argv) {
  const std::vector<option_spec> specs = {
      {"calib", true},        {"frames", true},       {"simulate", true},     {"write-frames", false},
      {"pitch-mm", true},     {"seed", true},         {"cell-um", true},      {"axis", true},
      {"threshold-um", true}, {"min-area-mm2", true}, {"rim-cells", true},    {"max-gap-um", true},
      {"reflection", false},  {"datum-ring-cells", true}, {"reflection-side", true},
      {"material", true},     {"policy", true},       {"reflection-intensity", true},
      {"centre", true},       {"k", true},            {"weight", true},       {"out", true},
      {"preview-range-mm", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  std::string err;

  scan_options opt;
  const std::string* frames = a.last("frames");
  const std::string* simulate = a.last("simulate");
  if ((frames == nullptr) == (simulate == nullptr))
    return usage_error(command, frames ? "--frames and --simulate exclude each other" : "--frames DIR or --simulate PART is required");
  if (frames != nullptr) {
    if (frames->empty()) return usage_error(command, "--frames: empty directory name");
    opt.frames_dir = *frames;
    for (const char* o : {"seed", "write-frames", "reflection", "reflection-intensity"})
      if (a.has(o)) return usage_error(command, std::string("--") + o + " needs --simulate");
  } else {
    opt.part_name = *simulate;
    sim::scan_part_kind kind = sim::scan_part_kind::straight;
    if (sim::part_kind_from_string(opt.part_name.c_str(), kind) == status::ok) opt.part = sim::make_part(kind);
    else
      return usage_error(command, "--simulate: expected straight, curved, annular or dots, got '" + opt.part_name + "'");
  }
  if (const std::string* c = a.last("calib")) {
    if (c->empty()) return usage_error(command, "--calib: empty file name");
    opt.calib_path = *c;
  } else if (frames != nullptr) {
    return usage_error(command, "--calib FILE is required with --frames");
  }
  io::height_preview_options preview_opt;
  if (const std::string* v = a.last("preview-range-mm"))
    if (const io::outcome r = io::parse_preview_range_mm(*v, preview_opt); !r.ok())
      return usage_error(command, "--preview-range-mm: " + r.error);
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out OUTDIR is required");
  opt.out_dir = *out_dir;
  opt.write_frames = a.has("write-frames");
  opt.reflection = a.has("reflection") || a.has("reflection-intensity");
  if (const std::string* v = a.last("reflection-intensity"))
    if (const io::outcome r = parse_double_option(*v, "reflection-intensity", 0.0, 1.0, opt.reflection_intensity); !r.ok())
      return usage_error(command, r.error);
  if (const std::string* m = a.last("material")) {
    if (*m == "transparent") opt.transparent = true;
    else if (*m != "opaque") return usage_error(command, "--material: expected opaque or transparent, got '" + *m + "'");
  }
  if (const std::string* p = a.last("policy")) {
    if (!parse_policy(*p, opt.policy))
      return usage_error(command, "--policy: expected best, strongest, first, last, nearest or leading-edge, got '" + *p + "'");
    opt.policy_given = true;
  }

  if (const std::string* p = a.last("pitch-mm")) {
    if (const io::outcome r = parse_double_option(*p, "pitch-mm", 0.001, 100.0, opt.pitch_mm); !r.ok()) return usage_error(command, r.error);
    const double um = opt.pitch_mm * 1000.0;
    if (std::fabs(um - std::round(um)) > 1e-6)
      return usage_error(command, "--pitch-mm: must be a whole number of um (0.001 mm steps), got '" + *p + "'");
    opt.pitch_um = static_cast<std::int32_t>(std::lround(um));
  } else if (frames != nullptr) {
    return usage_error(command, "--pitch-mm P is required with --frames (the travel per frame)");
  }
  std::int64_t seed = 1, cell = opt.cell_um, thr = opt.threshold_um, rim = opt.rim_cells, ring = opt.datum_ring_cells,
               gap = opt.max_gap_um;
  if (const io::outcome r = parse_int_options(a, {int_option{"seed", 0, INT64_MAX / 4, &seed},
                                    int_option{"cell-um", 1, scan_limits::max_cell_um, &cell},
                                    int_option{"threshold-um", 0, scan_limits::max_threshold_um, &thr},
                                    int_option{"rim-cells", 0, scan_limits::max_rim_margin_cells, &rim},
                                    int_option{"datum-ring-cells", 0, scan_limits::max_datum_ring_cells, &ring},
                                    int_option{"max-gap-um", 0, scan_limits::max_gap_um, &gap}}); !r.ok())
    return usage_error(command, r.error);
  opt.seed = static_cast<std::uint64_t>(seed);
  opt.cell_um = static_cast<std::int32_t>(cell);
  opt.threshold_um = static_cast<std::int32_t>(thr);
  opt.rim_cells = static_cast<std::int32_t>(rim);
  opt.datum_ring_cells = static_cast<std::int32_t>(ring);
  opt.max_gap_um = static_cast<std::int32_t>(gap);
  if (const std::string* v = a.last("min-area-mm2"))
    if (const io::outcome r = parse_double_option(*v, "min-area-mm2", 0.0, scan_limits::max_min_area_mm2, opt.min_area_mm2); !r.ok()) return usage_error(command, r.error);
  if (const std::string* ax = a.last("axis")) {
    if (*ax == "rows") opt.axis_choice = 0;
    else if (*ax == "cols") opt.axis_choice = 1;
    else if (*ax == "auto") opt.axis_choice = 2;
    else return usage_error(command, "--axis: expected rows, cols or auto, got '" + *ax + "'");
  }
  if (const std::string* k = a.last("k"))
    if (const io::outcome r = parse_k_option(*k, opt.k); !r.ok()) return usage_error(command, r.error);
  if (const std::string* rs = a.last("reflection-side")) {
    if (!reflection_side_from_string(rs->c_str(), opt.reflection_side_choice))
      return usage_error(command, "--reflection-side: expected none, after, before or auto, got '" + *rs + "'");
    opt.reflection_side_given = true;
  }
  if (const std::string* wt = a.last("weight")) {
    if (*wt == "density") opt.weight = centroid_weight::density;
    else if (*wt == "linear") opt.weight = centroid_weight::linear;
    else return usage_error(command, "--weight: expected density or linear, got '" + *wt + "'");
  }
  if (const std::string* ce = a.last("centre"))
    if (!centre_estimator_from_string(ce->c_str(), opt.centre))
      return usage_error(command, "--centre: expected cog, peak, two or robust, got '" + *ce + "'");

  const clock_type::time_point t_start = clock_type::now();
  // The calibration.
  io::calibration_file cal_file;
  frame_source src;
  if (!opt.calib_path.empty()) {
    const io::outcome o = io::read_calibration_file(opt.calib_path, cal_file);
    if (!o.ok()) return fail(o.error);
  }
  if (frames != nullptr) {
    if (!(err = list_frames(opt.frames_dir, src.paths)).empty()) return fail(err);
  } else {
    src.simulate = true;
    src.part = &opt.part;
    src.setup = sim::default_scan_setup(opt.part, opt.pitch_mm);
    src.setup.seed = opt.seed;
    src.setup.reflection.enabled = opt.reflection;
    src.setup.reflection.relative_intensity = opt.reflection_intensity;
    if (src.setup.frame_count > max_scan_frames)
      return usage_error(command, "--pitch-mm: " + std::to_string(src.setup.frame_count) + " frames, at most " +
                                      std::to_string(max_scan_frames));
    if (opt.calib_path.empty()) {
      cal_file.cal = sim::exact_sensor_calibration(src.setup.scene);
      cal_file.method = "truth";
    }
  }
  const calib::sensor_calibration& cal = cal_file.cal;

  // Frame 0: size and bit depth of the scan.
  io::pgm_image first;
  if (!(err = src.get(0, first)).empty()) return fail(err);
  if (first.width_px != cal.image_width_px || first.height_px != cal.image_height_px)
    return fail(src.name(0) + ": frame " + std::to_string(first.width_px) + " x " + std::to_string(first.height_px) +
                " px, but the calibration is for " + std::to_string(cal.image_width_px) + " x " +
                std::to_string(cal.image_height_px) + " px images");

  std::error_code ec;
  const fs::path out_path(opt.out_dir);
  fs::create_directories(out_path, ec);
  if (ec) return fail(opt.out_dir + ": cannot create the directory: " + ec.message());
  fs::path frames_out;
  if (opt.write_frames) {
    frames_out = out_path / "frames";
    fs::create_directories(frames_out, ec);
    if (ec) return fail(frames_out.string() + ": cannot create the directory: " + ec.message());
    io::calibration_file truth;
    truth.cal = cal;
    truth.method = cal_file.method;
    const io::outcome o = io::write_calibration_json_file((frames_out / "calibration.json").string(), truth);
    if (!o.ok()) return fail(o.error);
  }

  scan_outcome res;
  err = first.wide() ? run_chain<std::uint16_t>(opt, cal, src, first, frames_out, res)
                     : run_chain<std::uint8_t>(opt, cal, src, first, frames_out, res);
  if (!err.empty()) return fail(err);

  // Outputs: the depth map (heights above the datum plane) and its views, then the report.
  const depth_map out_map = res.map.view();
  io::outcome o = io::write_depth_map_dir(opt.out_dir, out_map);
  if (!o.ok()) return fail(o.error);
  const std::string png = (out_path / "preview.png").string(), ply = (out_path / "points.ply").string(),
                    csv = (out_path / "points.csv").string(), report_path = (out_path / "report.json").string();
  {
    // The picture: heights above the datum, the regions outlined with their volumes.
    double total_mm3 = 0.0;
    for (const scan_region& r : res.regions) total_mm3 += r.volume_with_rim_mm3;
    char title[200];
    int n = std::snprintf(title, sizeof title, "scan %s  %zu region%s  %.2f mm3",
                          src.simulate ? opt.part_name.c_str() : "frames", res.regions.size(),
                          res.regions.size() == 1 ? "" : "s", total_mm3);
    if (src.simulate && n > 0 && static_cast<std::size_t>(n) < sizeof title)
      std::snprintf(title + n, sizeof title - static_cast<std::size_t>(n), "  true %.2f mm3", sim::part_volume_mm3(opt.part));
    preview_opt.title = title;
    const std::vector<io::preview_region> pr = io::preview_regions_of(res.regions.data(), res.regions.size());
    io::height_preview pic;
    if (!(o = io::render_height_preview(out_map, res.labels.data(), pr.data(), pr.size(), preview_opt, pic)).ok())
      return fail(png + ": " + o.error);
    if (!(o = io::write_preview_png_file(png, pic)).ok()) return fail(o.error);
  }
  if (!(o = io::write_depth_ply_file(ply, out_map)).ok()) return fail(ply + ": " + o.error);
  if (!(o = io::write_depth_csv_file(csv, out_map)).ok()) return fail(csv + ": " + o.error);

  std::vector<sim::region_match> matches(res.regions.size());
  if (src.simulate) sim::match_regions_to_features(res.regions.data(), res.regions.size(), opt.part, src.setup, matches.data());
  std::vector<std::int32_t> match(res.regions.size(), -1);
  for (std::size_t k = 0; k < matches.size(); ++k) match[k] = matches[k].feature;
  std::int64_t valid = 0;
  for (std::int32_t v : res.map.heights_um) valid += v != depth_invalid_um ? 1 : 0;
  double total = 0.0, total_thr = 0.0, total_area = 0.0;
  for (const scan_region& r : res.regions) {
    total += r.volume_with_rim_mm3;
    total_thr += r.measure.volume_mm3;
    total_area += r.measure.area_mm2;
  }
  const double rad_to_deg = 180.0 / 3.14159265358979323846;
  const double tilt_deg = res.result.rectified.tilt_rad * rad_to_deg;

  io::json_writer w;
  w.begin_object();
  w.field("format", "ridgeline-scan-report").field("version", 1);
  w.key("source").begin_object(true);
  if (src.simulate) {
    w.field("kind", "simulate").field("part", opt.part_name).field("seed", opt.seed).field("reflection", opt.reflection);
    w.key("reflection_intensity");
    if (opt.reflection) w.fixed(opt.reflection_intensity, 3);
    else w.null();
    w.key("calibration");
    if (opt.calib_path.empty()) w.null();
    else w.value(opt.calib_path);
  } else {
    w.field("kind", "frames").field("frames_dir", opt.frames_dir).field("calibration", opt.calib_path);
  }
  w.end_object();
  w.field("calibration_method", cal_file.method);
  w.field("frames", res.stats.frames);
  w.key("frame_size_px").begin_array(true).value(res.frame_width).value(res.frame_height).end_array();
  w.field("bit_depth", res.bit_depth).field("axis", res.axis == stripe_axis::cols ? "cols" : "rows");
  w.field_fixed("pitch_mm", opt.pitch_um / 1000.0, 3);
  w.key("map").begin_object(true).field("width_cells", out_map.width_cells()).field("height_cells", out_map.height_cells());
  w.field("dx_um", out_map.dx_um()).field("dy_um", out_map.dy_um()).field("x0_um", out_map.x0_um());
  w.field("y0_um", out_map.y0_um()).field("valid_cells", valid).end_object();
  const plane_fit_result& pf = res.result.plane;
  w.key("plane").begin_object(true);
  w.key("normal").begin_array().g17(pf.plane.nx).g17(pf.plane.ny).g17(pf.plane.nz).end_array();
  w.field_g17("d_um", pf.plane.d_um).field_fixed("tilt_deg", tilt_deg, 6).field_fixed("rms_um", pf.rms_residual_um, 3);
  w.field("used_cells", pf.used_cells).field("rejected_cells", pf.rejected_cells).field("iterations", pf.iterations);
  w.end_object();
  w.field("threshold_um", opt.threshold_um).field_fixed("min_area_mm2", opt.min_area_mm2, 6);
  w.field("rim_cells", opt.rim_cells).field("datum_ring_cells", opt.datum_ring_cells);
  w.field("material", opt.transparent ? "transparent" : "opaque").field("policy", to_string(res.used.extraction.policy));
  w.field("reflection_side", to_string(res.used.reflection.side)).field("centre", to_string(res.used.extraction.centre));
  w.field("max_gap_um", opt.max_gap_um);
  const scan_volume_stats& cs = res.stats;
  const depth_build_stats& d = res.depth;
  w.key("chain").begin_object();
  w.field("frames", cs.frames).field("frames_extracted", cs.frames_extracted).field("frames_failed", cs.frames_failed);
  w.field("points_mapped", cs.points_mapped).field("points_no_stripe", cs.points_no_stripe);
  w.field("points_map_failed", cs.points_map_failed).field_fixed("max_y_spread_um", cs.max_y_spread_um, 3);
  w.field("points_reflection_corrected", cs.points_reflection_corrected);
  w.field("frames_without_ground", cs.frames_without_ground);
  w.key("depth").begin_object(true);
  w.field("profiles_received", d.profiles_received).field("profiles_accepted", d.profiles_accepted);
  w.field("profiles_backward", d.profiles_backward).field("profiles_outside_y", d.profiles_outside_y);
  w.field("profiles_averaged", d.profiles_averaged).field("rows_written", d.rows_written);
  w.field("rows_without_data", d.rows_without_data).field("rows_filled_y", d.rows_filled_y);
  w.field("rows_left_empty", d.rows_left_empty).field("points_received", d.points_received);
  w.field("points_binned", d.points_binned).field("points_invalid", d.points_invalid);
  w.field("points_out_of_range_z", d.points_out_of_range_z).field("points_out_of_order", d.points_out_of_order);
  w.field("points_outside_x", d.points_outside_x).field("cells_interpolated_x", d.cells_interpolated_x);
  w.field("cells_filled_y", d.cells_filled_y).end_object();
  w.end_object();
  const segment_stats& g = res.result.segmentation;
  w.key("segmentation").begin_object(true).field("runs", g.runs).field("blobs", g.blobs).field("kept", g.kept);
  w.field("dropped_low", g.dropped_low).field("dropped_small", g.dropped_small).field("dropped_border", g.dropped_border);
  w.field("max_runs", io::volume_max_runs).field("max_labels", io::volume_max_labels).end_object();
  w.field_fixed("total_volume_mm3", total, 6).field_fixed("total_volume_above_threshold_mm3", total_thr, 6);
  w.field_fixed("total_area_mm2", total_area, 6);
  if (src.simulate) {
    std::size_t matched = 0;
    for (std::int32_t m : match) matched += m >= 0 ? 1u : 0u;
    w.key("simulation").begin_object(true).field("part", opt.part_name).field("features", opt.part.feature_count);
    w.field_fixed("true_total_volume_mm3", sim::part_volume_mm3(opt.part), 6).field("regions_matched", matched);
    w.end_object();
  }
  w.key("regions").begin_array();
  for (std::size_t k = 0; k < res.regions.size(); ++k) {
    w.begin_object(true);
    io::region_json_fields(w, k + 1, res.regions[k]);
    if (src.simulate) {
      if (match[k] >= 0) {
        const double t = sim::feature_volume_mm3(opt.part.features[static_cast<std::size_t>(match[k])]);
        w.field("true_feature", match[k]).field_fixed("true_volume_mm3", t, 6);
        w.field_fixed("true_error_pct", 100.0 * (res.regions[k].volume_with_rim_mm3 - t) / t, 4);
      } else {
        w.key("true_feature").null().key("true_volume_mm3").null().key("true_error_pct").null();
      }
    }
    w.end_object();
  }
  w.end_array();
  w.end_object();
  const std::string& s = w.str();
  if (!(o = io::write_bytes_file(report_path, s.data(), s.size())).ok()) return fail(report_path + ": " + o.error);

  // The table.
  const double frames_n = res.stats.frames > 0 ? res.stats.frames : 1;
  std::printf("ridgeline scan: %u frames of %d x %d px (%d-bit), axis %s, pitch %.3f mm; map %d x %d cells of %d x %d um\n",
              res.stats.frames, res.frame_width, res.frame_height, res.bit_depth,
              res.axis == stripe_axis::cols ? "cols" : "rows", opt.pitch_um / 1000.0, out_map.width_cells(),
              out_map.height_cells(), out_map.dx_um(), out_map.dy_um());
  std::printf("chain: %u extracted, %u failed; points %llu mapped, %llu without stripe, %llu map failed; "
              "%u profiles accepted\n",
              cs.frames_extracted, cs.frames_failed, static_cast<unsigned long long>(cs.points_mapped),
              static_cast<unsigned long long>(cs.points_no_stripe), static_cast<unsigned long long>(cs.points_map_failed),
              d.profiles_accepted);
  std::printf("selection: %s, %s part, policy %s; reflection side %s, %llu points corrected, %u frames without ground\n",
              to_string(res.used.extraction.centre), opt.transparent ? "transparent" : "opaque",
              to_string(res.used.extraction.policy), to_string(res.used.reflection.side),
              static_cast<unsigned long long>(cs.points_reflection_corrected), cs.frames_without_ground);
  std::printf("plane: tilt %.4f deg, rms %.2f um; threshold %d um, rim %d cells; %zu runs, %zu blobs, %zu kept\n",
              tilt_deg, pf.rms_residual_um, opt.threshold_um, opt.rim_cells, g.runs, g.blobs, g.kept);
  std::printf("%4s %12s %12s %10s %8s %9s %9s %9s %8s%s\n", "id", "volume_mm3", "above_thr", "area_mm2", "max_h",
              "cx_mm", "cy_mm", "length", "width", src.simulate ? "     true_mm3    err%" : "");
  for (std::size_t k = 0; k < res.regions.size(); ++k) {
    const region_measure& m = res.regions[k].measure;
    std::printf("%4zu %12.4f %12.4f %10.4f %8.3f %9.3f %9.3f %9.3f %8.3f", k + 1, res.regions[k].volume_with_rim_mm3,
                m.volume_mm3, m.area_mm2, m.max_height_mm, m.centroid_x_mm, m.centroid_y_mm, m.length_mm, m.width_mm);
    if (src.simulate && match[k] >= 0) {
      const double t = sim::feature_volume_mm3(opt.part.features[static_cast<std::size_t>(match[k])]);
      std::printf(" %12.4f %+7.2f", t, 100.0 * (res.regions[k].volume_with_rim_mm3 - t) / t);
    } else if (src.simulate) {
      std::printf(" %12s %7s", "-", "-");
    }
    std::printf("\n");
  }
  std::printf("total %zu region%s: %.4f mm3 (above threshold %.4f), %.4f mm2", res.regions.size(),
              res.regions.size() == 1 ? "" : "s", total, total_thr, total_area);
  if (src.simulate) std::printf("; true %.4f mm3", sim::part_volume_mm3(opt.part));
  std::printf("\n");
  std::printf("time: %s %.2f ms/frame, chain %.2f ms/frame, analysis %.1f ms, total %.2f s\n",
              src.simulate ? "render" : "read", (src.simulate ? src.render_ms : src.read_ms) / frames_n,
              res.chain_ms / frames_n, res.finish_ms, ms_since(t_start) / 1000.0);
  std::printf("written: %s (depth.pgm, depth.json, preview.png, points.ply, points.csv, report.json%s)\n",
              opt.out_dir.c_str(), opt.write_frames ? ", frames/" : "");
  return exit_ok;
}

#endif  // RIDGELINE_TOOL_HAS_CALIB

}  // namespace ridgeline::cli
