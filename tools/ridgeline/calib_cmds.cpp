// ridgeline calibrate, map, simulate --calib: calibration from lifting-platform images, mapping
// of extracted stripe centres to world points, and simulated calibration data sets.
// Without Eigen (no ridgeline::calib) each command exits with status 2.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "methods.hpp"
#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/distortion_model.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/output_frame.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/sim/calib_poses.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#endif

namespace ridgeline::cli {

#ifndef RIDGELINE_TOOL_HAS_CALIB

namespace {
int not_available(const char* command, int argc, char** argv) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(usage_text(command), stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline %s: calibration is not available in this build (built without Eigen)\n", command);
  return exit_usage;
}


}  // namespace

int run_calibrate(int argc, char** argv) { return not_available("calibrate", argc, argv); }
int run_map(int argc, char** argv) { return not_available("map", argc, argv); }
int run_simulate_calib(int argc, char** argv) { return not_available("simulate", argc, argv); }

#else

namespace {

namespace fs = std::filesystem;

bool read_text(const std::string& path, std::string& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  out.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return !f.bad();
}

bool write_text(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  return std::fclose(f) == 0 && ok;
}

const char* const param_names[calib::auto_param::count] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2",
                                                          "k3",    "p1",    "p2",    "rx",    "ry", "rz",
                                                          "tx_mm", "ty_mm", "tz_mm", "qx",    "qy", "qz"};

// What calibrate hands the solvers besides the data.
struct solver_settings {
  calib::distortion_model distortion = calib::distortion_model::automatic;
  bool verbose = false;
};

// Two-step parameter names: the 9 intrinsics, then 6 per free pose.
std::string two_step_name(int j) {
  if (j < calib::two_step_param::count) return param_names[j];
  const int p = (j - 9) / 6, k = (j - 9) % 6;
  return "pose" + std::to_string(p) + "." + param_names[9 + k];
}
std::string auto_name(int j) { return j >= 0 && j < calib::auto_param::count ? param_names[j] : "?"; }

std::string mask_names(std::uint64_t mask, std::string (*name)(int)) {
  std::string s;
  for (int j = 0; j < 64; ++j)
    if ((mask >> j) & 1u) s += (s.empty() ? "" : ", ") + name(j);
  return s;
}

// One line per pass: what a person needs to see whether it went well.
std::string pass_line(const calib::calib_pass_report& p, std::string (*name)(int)) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "pass %s: %s after %d iterations, cost %.6g -> %.6g, reprojection RMS %.4f px, %d free",
                calib::to_string(p.pass), calib::to_string(p.stop), p.iterations, p.initial_cost, p.final_cost,
                p.reprojection_rms_px, p.free_parameters);
  std::string s = buf;
  if (p.distortion_fixed) {
    std::string f;
    for (int k = 0; k < calib::distortion_term::count; ++k)
      if ((p.distortion_fixed >> k) & 1u) f += (f.empty() ? "" : ",") + std::string(calib::distortion_term_name(k));
    s += "; fixed " + f;
  }
  if (p.correlated_i >= 0) {
    std::snprintf(buf, sizeof buf, "; most correlated %s / %s (%.6f)", name(p.correlated_i).c_str(),
                  name(p.correlated_j).c_str(), p.correlation);
    s += buf;
  }
  if (p.ill_determined_mask) s += "; NOT DETERMINED by the data: " + mask_names(p.ill_determined_mask, name);
  return s;
}

struct progress_context {
  std::string (*name)(int);
};
void print_progress(void* ctx, const calib::calib_pass_report& p) {
  const progress_context* c = static_cast<const progress_context*>(ctx);
  std::fprintf(stderr, "ridgeline calibrate: %s\n", pass_line(p, c->name).c_str());
}

// The distortion terms: estimated or fixed, and why.
std::string distortion_lines(const calib::distortion_selection& d, const double (&value)[5]) {
  std::string s = std::string("  distortion model ") + calib::to_string(d.model) + ":\n";
  char buf[160];
  for (int k = 0; k < calib::distortion_term::count; ++k) {
    const calib::distortion_term_state st = d.state[k];
    if (st == calib::distortion_term_state::estimated)
      std::snprintf(buf, sizeof buf, "    %-3s %.6g (%.1f sigma)\n", calib::distortion_term_name(k), value[k], d.significance[k]);
    else if (st == calib::distortion_term_state::not_in_model)
      std::snprintf(buf, sizeof buf, "    %-3s 0, not in the model\n", calib::distortion_term_name(k));
    else if (st == calib::distortion_term_state::undetermined)
      std::snprintf(buf, sizeof buf, "    %-3s fixed at 0: not determined by the data\n", calib::distortion_term_name(k));
    else
      std::snprintf(buf, sizeof buf, "    %-3s fixed at 0: not significant (%.2f sigma < %.1f)\n", calib::distortion_term_name(k),
                    d.significance[k], d.min_significance);
    s += buf;
  }
  return s;
}

// Text entries for the calibration file's report.
void add_distortion_notes(const calib::distortion_selection& d, io::calibration_file& f) {
  f.notes.emplace_back("distortion_model", calib::to_string(d.model));
  for (int k = 0; k < calib::distortion_term::count; ++k)
    f.notes.emplace_back(std::string("distortion_") + calib::distortion_term_name(k), calib::to_string(d.state[k]));
}

// Warnings to stderr (and into the file): a calibration a person should check before use.
void report_warnings(std::uint32_t warnings, io::calibration_file& f) {
  std::string all;
  for (int b = 0; b < 32; ++b) {
    const std::uint32_t bit = 1u << b;
    if ((warnings & bit) == 0) continue;
    std::fprintf(stderr, "ridgeline calibrate: warning: %s\n", calib::calib_warning_text(bit));
    all += (all.empty() ? "" : "; ") + std::string(calib::calib_warning_text(bit));
  }
  if (!all.empty()) f.notes.emplace_back("warnings", all);
}

// steps.csv: header "step,z_mm", then "<step>,<z>" lines (step a non-negative integer).
struct step_entry {
  std::int64_t step = 0;
  double z_mm = 0.0;
};

io::outcome parse_steps_csv(const std::string& path, std::vector<step_entry>& out) {
  std::string text;
  if (!read_text(path, text)) return io::outcome::failure(status::io_error, path + ": cannot read the file");
  std::size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ": line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (line != "step,z_mm") return io::outcome::failure(status::bad_format, where + "expected the header \"step,z_mm\"");
      continue;
    }
    const std::vector<std::string_view> f = io::split_csv_line(line);
    if (f.size() != 2) return io::outcome::failure(status::bad_format, where + "expected 2 fields, found " + std::to_string(f.size()));
    step_entry e;
    std::int64_t s = 0;
    double z = 0.0;
    if (!parse_int_option(std::string(f[0]), "step", 0, 999999, s).ok()) return io::outcome::failure(status::bad_format, where + "bad step number");
    if (!parse_double_option(std::string(f[1]), "z_mm", -1e6, 1e6, z).ok()) return io::outcome::failure(status::bad_format, where + "bad z_mm value");
    for (const step_entry& o : out)
      if (o.step == s) return io::outcome::failure(status::bad_format, where + "step " + std::to_string(s) + " listed twice");
    e.step = s;
    e.z_mm = z;
    out.push_back(e);
  }
  if (line_no == 0) return io::outcome::failure(status::bad_format, path + ": empty file (expected the header \"step,z_mm\")");
  return io::outcome::success();
}


// Stripe centres of a laser image as image points, for an axis.
io::outcome stripe_points(frame_runner& runner, const io::pgm_image& img, stripe_axis axis,
                            std::vector<calib::image_point>& out) {
  method_settings s;
  s.axis = axis;
  std::vector<stripe_point> pts;
  const io::outcome o = img.wide() ? runner.run(s, img.view16(), pts) : runner.run(s, img.view8(), pts);
  if (!o.ok()) return o;
  out.clear();
  for (std::size_t line = 0; line < pts.size(); ++line) {
    if (pts[line].source != point_source::measured) continue;  // gap-filled points are guesses
    const double x = pts[line].x.px();
    out.push_back(axis == stripe_axis::rows ? calib::image_point{x, static_cast<double>(line)}
                                            : calib::image_point{static_cast<double>(line), x});
  }
  return io::outcome::success();
}

// Room for the largest board --board takes (512 dots) in images up to about 4096 x 3072 (a
// run per dot and image row, plus noise): ~1.4 MB of tables, kept out of the stack.
using tool_detector = calib::board_detector<65536, 8192, 512>;
tool_detector& detector() {
  static tool_detector d;
  return d;
}

// The board description with rows and columns swapped: "dots:16x21:3:1.2" -> "dots:21x16:3:1.2".
std::string swapped_spec(const std::string& spec) {
  const std::size_t x = spec.find('x', 5), colon = spec.find(':', 5);
  if (spec.compare(0, 5, "dots:") != 0 || x == std::string::npos || colon == std::string::npos || x > colon) return spec;
  return "dots:" + spec.substr(x + 1, colon - x - 1) + "x" + spec.substr(5, x - 5) + spec.substr(colon);
}
// --frame: the solvers' board-frame calibration re-expressed in `frame` before it is written;
// success or why it cannot be, with express_in_frame's status (calib/output_frame.hpp).
io::outcome express_in(calib::output_frame frame, calib::sensor_calibration& cal) {
  const status st = calib::express_in_frame(cal, frame, cal);
  if (st == status::ok) return io::outcome::success();
  const char* why = st == status::numeric_failure ? "the laser plane is parallel to the platform or passes through the camera"
                    : st == status::not_found     ? "the optical axis does not meet the laser plane in front of the camera"
                                                  : "the calibration is not finite";
  return io::outcome::failure(st, std::string("no ") + calib::to_string(frame) + " frame: " + why);
}


// Why a board was not detected, for the user: the detector's reason and, once it has grown a
// grid, the extent found against the description; where that extent is the description turned
// round, the swapped description (and, for an image whose board must be aligned, the other
// explanation: the board turned by 90 degrees).
std::string not_detected_reason(const calib::board_detection& det, const calib::dot_grid_board& board,
                                const std::string& spec, bool aligned) {
  std::string m = std::string("board not detected: ") + calib::to_string(det.error) + "; " +
                  std::to_string(det.candidates) + " dot-like blobs";
  if (det.grid_cols > 0) {
    m += "; found " + std::to_string(det.grid_cols) + " columns x " + std::to_string(det.grid_rows) + " rows";
    if (det.grid_cols == board.rows && det.grid_rows == board.cols && board.rows != board.cols) {
      m += ": did you mean " + swapped_spec(spec) + "?";
      if (aligned) m += " (or turn the board by 90 degrees: its columns must run along the image's u here)";
    } else {
      m += ", the board has " + std::to_string(board.cols) + " columns x " + std::to_string(board.rows) + " rows";
    }
  }
  return m;
}

enum class board_read { ok, bad_file, not_detected };

// Reads one board image and detects its board into dots (resized to the found count). bad_file:
// unreadable, or not the size of the first image (why: the message, with the path); not_detected:
// the detector's reason (why, without the path). `aligned`: the board's columns must run along
// +u (any_turn off), as for the automatic method's steps and world.pgm, which fix the world frame.
board_read detect_board(const std::string& path, const calib::dot_grid_board& board, const std::string& spec,
                        bool aligned, std::int32_t& width, std::int32_t& height, std::vector<calib::board_dot>& dots,
                        std::string& why) {
  io::pgm_read_result b = io::read_pgm_file(path);
  if (!b.ok()) {
    why = path + ": " + b.message;
    return board_read::bad_file;
  }
  if (width == 0) { width = b.image.width_px; height = b.image.height_px; }
  if (b.image.width_px != width || b.image.height_px != height) {
    why = path + ": size " + std::to_string(b.image.width_px) + " x " + std::to_string(b.image.height_px) +
          " differs from the first image's " + std::to_string(width) + " x " + std::to_string(height);
    return board_read::bad_file;
  }
  const std::size_t ndots = static_cast<std::size_t>(board.rows * board.cols);
  dots.assign(ndots, calib::board_dot{});
  calib::board_detect_config cfg{};
  cfg.any_turn = !aligned;
  const calib::board_detection det = b.image.wide() ? detector().detect(b.image.view16(), board, cfg, dots.data(), ndots)
                                                    : detector().detect(b.image.view8(), board, cfg, dots.data(), ndots);
  if (!det.ok()) {
    why = not_detected_reason(det, board, spec, aligned);
    return board_read::not_detected;
  }
  dots.resize(static_cast<std::size_t>(det.found));
  return board_read::ok;
}

// Reports an image left out (its board not detected) on stderr.
void report_left_out(const char* command, const std::string& path, const std::string& what, const std::string& why) {
  std::fflush(stdout);
  std::fprintf(stderr, "ridgeline %s: %s: %s: %s; left out\n", command, path.c_str(), what.c_str(), why.c_str());
}

// "3, 7 and 12"
std::string list_of(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return out;
}

// The classic method: DIR/poses.csv (header "pose", one pose number >= 0 a line), board_<i>.pgm
// for every pose, laser_<i>.pgm where the pose has one, world.pgm (the board on the platform
// at Z = 0). A pose whose board is not detected is reported and left out while the library's
// minimum of poses remains; world.pgm fixes the world frame and cannot be left out.
int calibrate_two_step(const calib::dot_grid_board& board, const std::string& spec, const fs::path& d,
                       const std::string& out_path, const std::string* blob, int axis_choice,
                       const solver_settings& settings, calib::output_frame frame) {
  constexpr const char* command = "calibrate";
  constexpr std::size_t max_poses = 64;
  const std::string list = (d / "poses.csv").string();
  std::string text;
  if (!read_text(list, text)) return bad_input(command, list + ": cannot read the file");
  std::vector<std::int64_t> ids;
  {
    std::size_t pos = 0, line_no = 0;
    while (pos < text.size()) {
      std::size_t end = text.find('\n', pos);
      if (end == std::string::npos) end = text.size();
      std::string line = text.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const std::string where = list + ": line " + std::to_string(line_no) + ": ";
      if (line_no == 1) {
        if (line != "pose") return bad_input(command, where + "expected the header \"pose\"");
        continue;
      }
      std::int64_t v = 0;
      if (!parse_int_option(line, "pose", 0, 999999, v).ok()) return bad_input(command, where + "bad pose number");
      for (std::int64_t o : ids)
        if (o == v) return bad_input(command, where + "pose " + line + " listed twice");
      ids.push_back(v);
    }
  }
  const std::size_t need = calib::two_step_options{}.min_poses;  // the library's minimum
  if (ids.size() < need)
    return bad_input(command, list + ": " + std::to_string(ids.size()) + " pose(s); the two-step method needs at least " +
                             std::to_string(need));
  if (ids.size() > max_poses) return bad_input(command, list + ": more than " + std::to_string(max_poses) + " poses");
  std::int32_t width = 0, height = 0;
  std::vector<std::vector<calib::board_dot>> dots(ids.size());
  std::vector<std::vector<calib::image_point>> stripes(ids.size());
  frame_runner runner;
  stripe_axis axis = axis_choice >= 0 ? static_cast<stripe_axis>(axis_choice) : stripe_axis::rows;
  bool axis_known = axis_choice >= 0;
  std::size_t laser_images = 0;
  std::vector<std::size_t> used;       // the poses (indices into ids) whose board was detected
  std::vector<std::string> left_out;   // the numbers of the others
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const std::string n = std::to_string(ids[i]);
    const std::string bpath = (d / ("board_" + n + ".pgm")).string();
    std::string why;
    const board_read br = detect_board(bpath, board, spec, false, width, height, dots[i], why);
    if (br == board_read::bad_file) return bad_input(command, why);
    if (br == board_read::not_detected) {
      report_left_out(command, bpath, "pose " + n, why);
      left_out.push_back(n);
      continue;
    }
    used.push_back(i);
    const std::string lpath = (d / ("laser_" + n + ".pgm")).string();
    if (!fs::exists(lpath)) continue;
    io::pgm_read_result l = io::read_pgm_file(lpath);
    if (!l.ok()) return bad_input(command, lpath + ": " + l.message);
    if (l.image.width_px != width || l.image.height_px != height)
      return bad_input(command, lpath + ": size differs from the board image's");
    if (!axis_known) {
      std::vector<calib::image_point> pr, pc;
      io::outcome o = stripe_points(runner, l.image, stripe_axis::rows, pr);
      if (o.ok()) o = stripe_points(runner, l.image, stripe_axis::cols, pc);
      if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
      axis = pc.size() > pr.size() ? stripe_axis::cols : stripe_axis::rows;
      axis_known = true;
    }
    const io::outcome o = stripe_points(runner, l.image, axis, stripes[i]);
    if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
    ++laser_images;
  }
  if (used.size() < need)
    return bad_input(command, d.string() + ": " + std::to_string(used.size()) + " of " + std::to_string(ids.size()) +
                             " poses usable (board not detected in pose" + (left_out.size() > 1 ? "s " : " ") +
                             list_of(left_out) + "); the two-step method needs at least " + std::to_string(need));
  std::vector<calib::board_dot> world;
  const std::string wpath = (d / "world.pgm").string();
  std::string world_why;
  const board_read wr = detect_board(wpath, board, spec, true, width, height, world, world_why);
  if (wr == board_read::bad_file) return bad_input(command, world_why);
  if (wr == board_read::not_detected)
    return bad_input(command,
                wpath + ": world board: " + world_why + "; world.pgm defines the world frame and cannot be left out");
  std::vector<calib::board_pose_view> views(used.size());
  for (std::size_t k = 0; k < used.size(); ++k) {
    const std::size_t i = used[k];
    views[k].dots = dots[i].data();
    views[k].dot_count = dots[i].size();
    views[k].stripe = stripes[i].empty() ? nullptr : stripes[i].data();
    views[k].stripe_count = stripes[i].size();
  }
  calib::sensor_calibration cal;
  auto report = std::make_unique<calib::two_step_report<max_poses>>();
  calib::two_step_options topt;
  topt.distortion = settings.distortion;
  progress_context pctx{two_step_name};
  if (settings.verbose) { topt.progress = print_progress; topt.progress_context = &pctx; }
  const status st = calib::two_step_calibrate<max_poses>(board, views.data(), views.size(), world.data(), world.size(),
                                                         width, height, cal, *report, topt);
  const calib::two_step_report<max_poses>& r = *report;
  if (st != status::ok) {
    std::string why = calib::to_string(r.issue);
    if (r.issue == calib::calib_issue::too_few_dots || r.issue == calib::calib_issue::collinear_dots)
      why += r.bad_pose < used.size() ? " (pose " + std::to_string(ids[used[r.bad_pose]]) + ")" : " (world board)";
    if (r.issue == calib::calib_issue::refinement_failed && r.pass_count > 0)
      why += " (" + pass_line(r.passes[r.pass_count - 1], two_step_name) + ")";
    return bad_input(command, d.string() + ": calibration failed: " + why);
  }
  if (const io::outcome e = express_in(frame, cal); !e.ok()) return bad_input(command, d.string() + ": " + e.error);
  io::calibration_file f;
  f.cal = cal;
  f.method = "two-step";
  f.frame = frame;
  f.figures = {{"poses", static_cast<double>(used.size())},
               {"poses_left_out", static_cast<double>(left_out.size())},
               {"laser_images", static_cast<double>(laser_images)},
               {"dots_used", static_cast<double>(r.dots_used)},
               {"stripe_points_used", static_cast<double>(r.stripe_points_used)},
               {"stripe_points_dropped", static_cast<double>(r.stripe_points_dropped)},
               {"reprojection_rms_px", r.reprojection_rms_px},
               {"reprojection_max_px", r.reprojection_max_px},
               {"plane_rms_um", r.plane_rms_um},
               {"plane_sigma_angle_rad", r.plane_sigma_angle_rad},
               {"plane_sigma_d_mm", r.plane_sigma_d_mm},
               {"world_rms_px", r.world_rms_px},
               {"iterations", static_cast<double>(r.iterations)},
               {"world_iterations", static_cast<double>(r.world_iterations)}};
  const calib::camera_intrinsics& c = cal.camera;
  const double vals[] = {c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.k1, c.k2, c.k3, c.p1, c.p2};
  for (int j = 0; j < calib::two_step_param::count; ++j) f.parameters.push_back({param_names[j], vals[j], r.intrinsic_sigma(j)});
  add_distortion_notes(r.distortion, f);
  report_warnings(r.warnings, f);
  io::outcome o = io::write_calibration_json_file(out_path, f);
  if (!o.ok()) return bad_input(command, o.error);
  if (blob != nullptr) {
    o = io::write_calibration_blob_file(*blob, cal);
    if (!o.ok()) return bad_input(command, o.error);
  }
  const std::string left =
      left_out.empty() ? "" : ", left out: pose" + std::string(left_out.size() > 1 ? "s " : " ") + list_of(left_out);
  std::printf("ridgeline calibrate: method two-step, %zu poses (%zu with a laser image%s), %d x %d px, stripe axis %s, "
              "world frame %s\n",
              used.size(), laser_images, left.c_str(), width, height, axis == stripe_axis::rows ? "rows" : "cols",
              calib::to_string(frame));
  std::printf("  dots used %zu, stripe points used %zu (dropped %zu)\n", r.dots_used, r.stripe_points_used,
              r.stripe_points_dropped);
  std::printf("  reprojection RMS %.4f px, max %.4f px; world board RMS %.4f px\n", r.reprojection_rms_px,
              r.reprojection_max_px, r.world_rms_px);
  std::printf("  laser plane RMS %.2f um, sigma angle %.3g rad, sigma d %.3g mm\n", r.plane_rms_um,
              r.plane_sigma_angle_rad, r.plane_sigma_d_mm);
  std::printf("  iterations %d (world pose %d)\n  parameters (value +- standard deviation):\n", r.iterations,
              r.world_iterations);
  for (int j = 0; j < calib::two_step_param::count; ++j)
    std::printf("    %-6s %.9g +- %.3g\n", param_names[j], vals[j], r.intrinsic_sigma(j));
  const double dv[5] = {c.k1, c.k2, c.k3, c.p1, c.p2};
  std::fputs(distortion_lines(r.distortion, dv).c_str(), stdout);
  for (std::size_t p = 0; p < r.pass_count; ++p) std::printf("  %s\n", pass_line(r.passes[p], two_step_name).c_str());
  std::printf("  pose  dots  rms_px  worst_px (row,col)  stripe used/dropped\n");
  for (std::size_t p = 0; p < r.pose_count; ++p) {
    const calib::calib_view_stats& v = r.views[p];
    std::printf("  %4lld  %4u  %.4f  %.4f (%d,%d)  %u/%u\n", static_cast<long long>(ids[used[p]]), v.dots,
                v.reprojection_rms_px, v.worst_px, v.worst_row, v.worst_col, v.stripe_used, v.stripe_dropped);
  }
  std::printf("  written: %s%s%s\n", out_path.c_str(), blob ? ", " : "", blob ? blob->c_str() : "");
  return exit_ok;
}

}  // namespace

// "dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM]" (diameter default: half the pitch). The diameter is
// part of the dot model: a circular dot's centroid is not the image of its centre. Declared in
// cli.hpp: stereo-calibrate reads --board with it too.
bool parse_board(const std::string& spec, calib::dot_grid_board& b) {
  if (spec.compare(0, 5, "dots:") != 0) return false;
  const std::size_t x = spec.find('x', 5), colon = spec.find(':', 5);
  if (x == std::string::npos || colon == std::string::npos || x > colon) return false;
  const std::size_t colon2 = spec.find(':', colon + 1);
  std::int64_t rows = 0, cols = 0;
  double pitch = 0.0;
  if (!parse_int_option(spec.substr(5, x - 5), "board", 3, 64, rows).ok()) return false;
  if (!parse_int_option(spec.substr(x + 1, colon - x - 1), "board", 3, 64, cols).ok()) return false;
  if (!parse_double_option(spec.substr(colon + 1, colon2 == std::string::npos ? std::string::npos : colon2 - colon - 1),
                           "board", 1e-3, 1e4, pitch).ok())
    return false;
  double diameter = pitch / 2.0;
  if (colon2 != std::string::npos &&
      (!parse_double_option(spec.substr(colon2 + 1), "board", 0.0, 1e4, diameter).ok() || !(diameter < pitch)))
    return false;
  if (rows * cols > 512) return false;
  b.rows = static_cast<std::int32_t>(rows);
  b.cols = static_cast<std::int32_t>(cols);
  b.pitch_mm = pitch;
  b.dot_diameter_mm = diameter;
  return true;
}

int run_calibrate(int argc, char** argv) {
  constexpr const char* command = "calibrate";
  const std::vector<option_spec> specs = {{"method", true}, {"board", true},      {"steps", true},
                                          {"out", true},    {"blob", true},       {"axis", true},
                                          {"distortion", true}, {"verbose", false}, {"frame", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string method = a.has("method") ? *a.last("method") : "auto";
  if (method != "auto" && method != "two-step")
    return usage_error(command, "unknown method '" + method + "' (auto or two-step)");
  const std::string* board_spec = a.last("board");
  if (board_spec == nullptr) return usage_error(command, "--board dots:ROWSxCOLS:PITCH_MM is required");
  calib::dot_grid_board board;
  if (!parse_board(*board_spec, board))
    return usage_error(command, "--board: expected dots:ROWSxCOLS:PITCH_MM (3..64 rows and columns, at most 512 dots), got '" +
                                    *board_spec + "'");
  const std::string* dir = a.last("steps");
  if (dir == nullptr || dir->empty()) return usage_error(command, "--steps DIR is required");
  const std::string* out_path = a.last("out");
  if (out_path == nullptr || out_path->empty()) return usage_error(command, "--out FILE.json is required");
  int axis_choice = -1;  // -1 auto, else stripe_axis
  if (const std::string* ax = a.last("axis")) {
    if (*ax == "rows") axis_choice = 0;
    else if (*ax == "cols") axis_choice = 1;
    else if (*ax != "auto") return usage_error(command, "unknown axis '" + *ax + "' (rows, cols or auto)");
  }
  solver_settings settings;
  if (const std::string* dm = a.last("distortion")) {
    if (!calib::distortion_model_from_string(dm->c_str(), settings.distortion))
      return usage_error(command, "unknown distortion model '" + *dm + "' (auto, none, k1, k1k2, k1k2k3, k1k2p1p2 or full)");
  }
  settings.verbose = a.has("verbose");
  calib::output_frame frame = calib::output_frame::board;  // the solvers' frame, as before --frame
  if (const std::string* fr = a.last("frame"))
    if (!calib::output_frame_from_string(fr->c_str(), frame))
      return usage_error(command, "unknown frame '" + *fr + "' (board or profiler)");
  const fs::path d(*dir);
  if (method == "two-step")
    return calibrate_two_step(board, *board_spec, d, *out_path, a.last("blob"), axis_choice, settings, frame);

  std::vector<step_entry> steps;
  if (const io::outcome o = parse_steps_csv((d / "steps.csv").string(), steps); !o.ok()) return bad_input(command, o.error);
  if (steps.size() < 3)
    return bad_input(command, (d / "steps.csv").string() + ": " + std::to_string(steps.size()) +
                             " step(s); the automatic method needs at least 3 at distinct Z");
  if (steps.size() > calib::max_platform_steps)
    return bad_input(command, (d / "steps.csv").string() + ": more than " + std::to_string(calib::max_platform_steps) + " steps");

  // A step whose board is not detected is reported and left out while 3 steps remain: the
  // world frame is the board at Z = 0 whichever steps are used (each step's Z is known).
  std::vector<std::vector<calib::board_dot>> dots(steps.size());
  std::vector<std::vector<calib::image_point>> stripes(steps.size());
  std::int32_t width = 0, height = 0;
  frame_runner runner;
  stripe_axis axis = stripe_axis::rows;
  bool axis_known = false;
  std::vector<std::size_t> used;      // the steps (indices into steps) whose board was detected
  std::vector<std::string> left_out;  // the numbers of the others
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string n = std::to_string(steps[i].step);
    const std::string bpath = (d / ("board_" + n + ".pgm")).string();
    const std::string lpath = (d / ("laser_" + n + ".pgm")).string();
    std::string why;
    const board_read br = detect_board(bpath, board, *board_spec, true, width, height, dots[i], why);
    if (br == board_read::bad_file) return bad_input(command, why);
    if (br == board_read::not_detected) {
      report_left_out(command, bpath, "step " + n, why);
      left_out.push_back(n);
      continue;
    }
    used.push_back(i);
    io::pgm_read_result l = io::read_pgm_file(lpath);
    if (!l.ok()) return bad_input(command, lpath + ": " + l.message);
    if (l.image.width_px != width || l.image.height_px != height)
      return bad_input(command, lpath + ": size differs from the board image's");
    if (!axis_known) {
      axis_known = true;
      if (axis_choice >= 0) {
        axis = static_cast<stripe_axis>(axis_choice);
      } else {
        // The axis along which the stripe crosses each line once gives more points.
        std::vector<calib::image_point> pr, pc;
        io::outcome o = stripe_points(runner, l.image, stripe_axis::rows, pr);
        if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
        o = stripe_points(runner, l.image, stripe_axis::cols, pc);
        if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
        axis = pc.size() > pr.size() ? stripe_axis::cols : stripe_axis::rows;
      }
    }
    const io::outcome o = stripe_points(runner, l.image, axis, stripes[i]);
    if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
  }
  if (used.size() < 3)
    return bad_input(command, *dir + ": " + std::to_string(used.size()) + " of " + std::to_string(steps.size()) +
                             " steps usable (board not detected in step" + (left_out.size() > 1 ? "s " : " ") +
                             list_of(left_out) + "); the automatic method needs at least 3");

  std::vector<calib::platform_step> ps(used.size());
  std::size_t total = 0;
  for (std::size_t k = 0; k < used.size(); ++k) {
    const std::size_t i = used[k];
    ps[k].z_mm = steps[i].z_mm;
    ps[k].dots = dots[i].data();
    ps[k].dot_count = dots[i].size();
    ps[k].stripe = stripes[i].data();
    ps[k].stripe_count = stripes[i].size();
    total += stripes[i].size();
  }
  std::vector<calib::stripe_sample> ws(total + 1);
  calib::sensor_calibration cal;
  auto report = std::make_unique<calib::auto_calib_report>();
  calib::auto_calib_options aopt;
  aopt.distortion = settings.distortion;
  progress_context pctx{auto_name};
  if (settings.verbose) { aopt.progress = print_progress; aopt.progress_context = &pctx; }
  const status st = calib::auto_calibrate(board, ps.data(), ps.size(), width, height, ws.data(), ws.size(), cal, *report, aopt);
  if (st != status::ok) {
    std::string why = calib::to_string(report->issue);
    if (report->issue == calib::calib_issue::refinement_failed && report->pass_count > 0)
      why += " (" + pass_line(report->passes[report->pass_count - 1], auto_name) + ")";
    return bad_input(command, *dir + ": calibration failed: " + why);
  }
  if (const io::outcome e = express_in(frame, cal); !e.ok()) return bad_input(command, *dir + ": " + e.error);

  io::calibration_file f;
  f.cal = cal;
  f.method = "auto";
  f.frame = frame;
  const calib::auto_calib_report& r = *report;
  f.figures = {{"steps", static_cast<double>(used.size())},
               {"steps_left_out", static_cast<double>(left_out.size())},
               {"dots_used", static_cast<double>(r.dots_used)},
               {"stripe_points_used", static_cast<double>(r.stripe_points_used)},
               {"stripe_points_dropped", static_cast<double>(r.stripe_points_dropped)},
               {"reprojection_rms_px", r.reprojection_rms_px},
               {"reprojection_max_px", r.reprojection_max_px},
               {"stripe_world_rms_um", r.stripe_world_rms_um},
               {"stripe_world_max_um", r.stripe_world_max_um},
               {"plane_rms_um", r.plane_rms_um},
               {"iterations", static_cast<double>(r.iterations)},
               {"final_cost", r.final_cost}};
  for (int j = 0; j < calib::auto_param::count; ++j) f.parameters.push_back({param_names[j], r.value(j), r.sigma(j)});
  add_distortion_notes(r.distortion, f);
  report_warnings(r.warnings, f);
  io::outcome o = io::write_calibration_json_file(*out_path, f);
  if (!o.ok()) return bad_input(command, o.error);
  if (const std::string* blob = a.last("blob")) {
    o = io::write_calibration_blob_file(*blob, cal);
    if (!o.ok()) return bad_input(command, o.error);
  }
  const std::string left =
      left_out.empty() ? "" : " (left out: step" + std::string(left_out.size() > 1 ? "s " : " ") + list_of(left_out) + ")";
  std::printf("ridgeline calibrate: method auto, %zu steps%s, %d x %d px, stripe axis %s, world frame %s\n", used.size(),
              left.c_str(), width, height, axis == stripe_axis::rows ? "rows" : "cols", calib::to_string(frame));
  std::printf("  dots used %zu, stripe points used %zu (dropped %zu)\n", r.dots_used, r.stripe_points_used,
              r.stripe_points_dropped);
  std::printf("  reprojection RMS %.4f px, max %.4f px\n", r.reprojection_rms_px, r.reprojection_max_px);
  std::printf("  stripe world RMS %.2f um, max %.2f um; plane RMS %.2f um\n", r.stripe_world_rms_um,
              r.stripe_world_max_um, r.plane_rms_um);
  std::printf("  iterations %d\n  parameters (value +- standard deviation):\n", r.iterations);
  for (int j = 0; j < calib::auto_param::count; ++j)
    std::printf("    %-6s %.9g +- %.3g\n", param_names[j], r.value(j), r.sigma(j));
  const double dv[5] = {r.value(4), r.value(5), r.value(6), r.value(7), r.value(8)};
  std::fputs(distortion_lines(r.distortion, dv).c_str(), stdout);
  for (std::size_t p = 0; p < r.pass_count; ++p) std::printf("  %s\n", pass_line(r.passes[p], auto_name).c_str());
  std::printf("  step  z_mm  dots  rms_px  worst_px (row,col)  stripe used/dropped  plane_rms_um\n");
  for (std::size_t i = 0; i < r.step_count; ++i) {
    const calib::calib_view_stats& v = r.steps[i];
    std::printf("  %4lld  %.3f  %4u  %.4f  %.4f (%d,%d)  %u/%u  %.2f\n", static_cast<long long>(steps[used[i]].step), steps[used[i]].z_mm,
                v.dots, v.reprojection_rms_px, v.worst_px, v.worst_row, v.worst_col, v.stripe_used, v.stripe_dropped,
                v.plane_rms_um);
  }
  std::printf("  written: %s%s%s\n", out_path->c_str(), a.has("blob") ? ", " : "", a.has("blob") ? a.last("blob")->c_str() : "");
  return exit_ok;
}

int run_map(int argc, char** argv) {
  constexpr const char* command = "map";
  const std::vector<option_spec> specs = {{"calib", true}, {"axis", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a, true); rc >= 0) return rc;
  const std::string* cal_path = a.last("calib");
  if (cal_path == nullptr || cal_path->empty()) return usage_error(command, "--calib FILE is required");
  stripe_axis axis = stripe_axis::rows;
  if (const std::string* ax = a.last("axis")) {
    if (*ax == "rows") axis = stripe_axis::rows;
    else if (*ax == "cols") axis = stripe_axis::cols;
    else return usage_error(command, "unknown axis '" + *ax + "' (rows or cols)");
  }
  if (a.positionals.size() > 1) return usage_error(command, "expected at most one CSV file");
  io::calibration_file f;
  io::outcome o = io::read_calibration_file(*cal_path, f);
  if (!o.ok()) return bad_input(command, o.error);
  std::string text;
  std::string name = "<stdin>";
  if (a.positionals.empty() || a.positionals[0] == "-") {
    char buf[65536];
    std::size_t got = 0;
    while ((got = std::fread(buf, 1, sizeof buf, stdin)) > 0) text.append(buf, got);
    if (std::ferror(stdin)) return bad_input(command, "<stdin>: read error");
  } else {
    name = a.positionals[0];
    if (!read_text(name, text)) return bad_input(command, name + ": cannot read the file");
  }
  std::vector<io::point_row> rows;
  o = io::parse_point_csv(text, rows);
  if (!o.ok()) return bad_input(command, name + ": " + o.error);
  std::string out = "frame,row,x,X_mm,Y_mm,Z_mm\n";
  for (const io::point_row& r : rows) {
    out += std::to_string(r.frame) + "," + std::to_string(r.row) + ",";
    if (r.has_x) {
      io::append_fixed(out, r.x, 8);
      const double u = axis == stripe_axis::rows ? r.x : static_cast<double>(r.row);
      const double v = axis == stripe_axis::rows ? static_cast<double>(r.row) : r.x;
      const result<Eigen::Vector3d> w = calib::map_to_world(f.cal, u, v);
      if (w) {
        for (int k = 0; k < 3; ++k) {
          out.push_back(',');
          io::append_fixed(out, (*w)(k), 6);
        }
      } else {
        out += ",,,";
      }
    } else {
      out += ",,,";
    }
    out.push_back('\n');
  }
  if (std::fwrite(out.data(), 1, out.size(), stdout) != out.size() || std::fflush(stdout) != 0) {
    std::fprintf(stderr, "ridgeline %s: error writing to standard output\n", command);
    return exit_bad_input;
  }
  return exit_ok;
}

int run_simulate_calib(int argc, char** argv) {
  constexpr const char* command = "simulate";
  const std::vector<option_spec> specs = {{"calib", true}, {"steps", true},  {"step-mm", true}, {"seed", true},
                                          {"width", true}, {"height", true}, {"out", true},     {"poses", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string kind = *a.last("calib");
  if (kind != "auto" && kind != "two-step") return usage_error(command, "--calib: expected auto or two-step, got '" + kind + "'");
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out DIR is required");
  std::int64_t nsteps = 8, width = 640, height = 480, seed = 1, nposes = 15;
  double step_mm = 2.0;
  struct int_opt {
    const char* name;
    std::int64_t lo, hi;
    std::int64_t* value;
  };
  for (const int_opt& o : {int_opt{"steps", 1, 64, &nsteps}, int_opt{"poses", 1, 64, &nposes}, int_opt{"width", 64, 8192, &width},
                           int_opt{"height", 64, 8192, &height}, int_opt{"seed", 0, INT64_MAX / 4, &seed}})
    if (const std::string* v = a.last(o.name))
      if (const io::outcome r = parse_int_option(*v, o.name, o.lo, o.hi, *o.value); !r.ok()) return usage_error(command, r.error);
  if (const std::string* v = a.last("step-mm"))
    if (const io::outcome r = parse_double_option(*v, "step-mm", 0.01, 100.0, step_mm); !r.ok()) return usage_error(command, r.error);

  sim::calib_scene s = sim::default_calib_scene(static_cast<std::int32_t>(width), static_cast<std::int32_t>(height));
  s.lift_steps = static_cast<std::int32_t>(nsteps);
  s.lift_step_mm = step_mm;
  if (sim::validate(s) != status::ok) return usage_error(command, "the scene cannot be rendered at this size");

  std::error_code ec;
  const fs::path dir(*out_dir);
  fs::create_directories(dir, ec);
  if (ec) return bad_input(command, *out_dir + ": cannot create the directory: " + ec.message());
  std::vector<std::uint8_t> px(static_cast<std::size_t>(width * height));
  mutable_image_view<std::uint8_t> view{px.data(), static_cast<std::int32_t>(width), static_cast<std::int32_t>(height),
                                        static_cast<std::int32_t>(width), 8};
  std::vector<sim::dot_truth> dt(static_cast<std::size_t>(s.board.rows * s.board.cols));
  std::vector<sim::stripe_truth> lt(static_cast<std::size_t>(width));
  // Everything is written in the frame calibrate recovers: the board at step 0, dot (0, 0) at
  // the origin (the scene's world frame has it at (board_origin_x_mm, board_origin_y_mm, 0)).
  const double origin[3] = {s.board_origin_x_mm, s.board_origin_y_mm, 0.0};
  std::string laser_truth = "step,u_px,v_px,X_mm,Y_mm,Z_mm\n";
  if (kind == "two-step") {
    // Free poses: board_<k>.pgm and laser_<k>.pgm for every pose, world.pgm (step 0 of the
    // platform), poses.csv; laser_truth.csv in the world frame (from the camera-frame truth).
    sim::free_pose_sequence seq;
    if (sim::make_free_poses(s, static_cast<std::int32_t>(nposes), static_cast<std::uint64_t>(seed), seq) != status::ok)
      return usage_error(command, "the free poses cannot be placed in this scene");
    const calib::pose w2c = lift_board_to_camera(s, 0);  // the world frame = the board at Z = 0
    std::string poses_csv = "pose\n";
    for (std::int32_t k = 0; k < seq.count; ++k) {
      const std::string n = std::to_string(k);
      const std::uint64_t sd = static_cast<std::uint64_t>(seed) + 2u * static_cast<std::uint64_t>(k);
      const calib::pose& p = seq.board_to_camera[static_cast<std::size_t>(k)];
      if (sim::render_board_image(s, p, sd, view, dt.data(), dt.size()) != status::ok)
        return usage_error(command, "the scene cannot be rendered");
      const std::string bpath = (dir / ("board_" + n + ".pgm")).string();
      io::outcome o = io::write_pgm_file(bpath, view.view(), 255);
      if (!o.ok()) return bad_input(command, bpath + ": " + o.error);
      if (sim::render_laser_image(s, p, seq.laser_in_camera, sd + 1u, view, lt.data(), lt.size()) != status::ok)
        return usage_error(command, "the scene cannot be rendered");
      const std::string lpath = (dir / ("laser_" + n + ".pgm")).string();
      o = io::write_pgm_file(lpath, view.view(), 255);
      if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
      poses_csv += n + "\n";
      for (std::int32_t u = 0; u < width; ++u) {
        const sim::stripe_truth& t = lt[static_cast<std::size_t>(u)];
        if (!t.present) continue;
        const Eigen::Vector3d xw =
            w2c.R.transpose() * (Eigen::Vector3d(t.camera_mm[0], t.camera_mm[1], t.camera_mm[2]) - w2c.t_mm);
        laser_truth += n + "," + std::to_string(u) + ",";
        io::append_fixed(laser_truth, t.v_px, 6);
        for (int k2 = 0; k2 < 3; ++k2) {
          laser_truth.push_back(',');
          io::append_fixed(laser_truth, xw(k2), 6);
        }
        laser_truth.push_back('\n');
      }
    }
    if (sim::render_lift_board(s, 0, static_cast<std::uint64_t>(seed) + 1000003u, view, dt.data(), dt.size()) != status::ok)
      return usage_error(command, "the scene cannot be rendered");
    const std::string wpath = (dir / "world.pgm").string();
    const io::outcome wo = io::write_pgm_file(wpath, view.view(), 255);
    if (!wo.ok()) return bad_input(command, wpath + ": " + wo.error);
    const std::string poses_path = (dir / "poses.csv").string();
    if (!write_text(poses_path, poses_csv)) return bad_input(command, poses_path + ": write error");
  }
  std::string steps_csv = "step,z_mm\n";
  for (std::int32_t i = 0; kind == "auto" && i < s.lift_steps; ++i) {
    const std::string n = std::to_string(i);
    const std::uint64_t sd = static_cast<std::uint64_t>(seed) + 2u * static_cast<std::uint64_t>(i);
    if (sim::render_lift_board(s, i, sd, view, dt.data(), dt.size()) != status::ok)
      return usage_error(command, "the scene cannot be rendered");
    const std::string bpath = (dir / ("board_" + n + ".pgm")).string();
    io::outcome o = io::write_pgm_file(bpath, view.view(), 255);
    if (!o.ok()) return bad_input(command, bpath + ": " + o.error);
    if (sim::render_lift_laser(s, i, sd + 1u, view, lt.data(), lt.size()) != status::ok)
      return usage_error(command, "the scene cannot be rendered");
    const std::string lpath = (dir / ("laser_" + n + ".pgm")).string();
    o = io::write_pgm_file(lpath, view.view(), 255);
    if (!o.ok()) return bad_input(command, lpath + ": " + o.error);
    steps_csv += n + ",";
    io::append_fixed(steps_csv, sim::lift_z_mm(s, i), 9);
    steps_csv.push_back('\n');
    for (std::int32_t u = 0; u < width; ++u) {
      const sim::stripe_truth& t = lt[static_cast<std::size_t>(u)];
      if (!t.present) continue;
      laser_truth += n + "," + std::to_string(u) + ",";
      io::append_fixed(laser_truth, t.v_px, 6);
      for (int k = 0; k < 3; ++k) {
        laser_truth.push_back(',');
        io::append_fixed(laser_truth, t.point_mm[k] - origin[k], 6);
      }
      laser_truth.push_back('\n');
    }
  }
  const std::string steps_path = (dir / "steps.csv").string();
  if (kind == "auto" && !write_text(steps_path, steps_csv)) return bad_input(command, steps_path + ": write error");
  const std::string lt_path = (dir / "laser_truth.csv").string();
  if (!write_text(lt_path, laser_truth)) return bad_input(command, lt_path + ": write error");
  io::calibration_file truth;
  truth.method = "truth";
  truth.cal.camera = s.camera;
  truth.cal.world_to_camera = s.world_to_camera;
  truth.cal.world_to_camera.t_mm += s.world_to_camera.R * Eigen::Vector3d(origin[0], origin[1], origin[2]);
  truth.cal.laser_in_camera = sim::laser_in_camera(s);
  truth.cal.image_width_px = s.width_px;
  truth.cal.image_height_px = s.height_px;
  const std::string truth_path = (dir / "truth.json").string();
  const io::outcome o = io::write_calibration_json_file(truth_path, truth);
  if (!o.ok()) return bad_input(command, o.error);
  if (kind == "two-step") {
    std::printf("ridgeline simulate: two-step calibration set, %lld free poses, board dots:%dx%d:%g, %lld x %lld px, "
                "in %s (poses.csv, world.pgm, truth.json, laser_truth.csv)\n",
                static_cast<long long>(nposes), s.board.rows, s.board.cols, s.board.pitch_mm,
                static_cast<long long>(width), static_cast<long long>(height), out_dir->c_str());
    return exit_ok;
  }
  std::printf("ridgeline simulate: lifting-platform calibration set, %d steps of %g mm, board dots:%dx%d:%g, "
              "%lld x %lld px, in %s (steps.csv, truth.json, laser_truth.csv)\n",
              s.lift_steps, s.lift_step_mm, s.board.rows, s.board.cols, s.board.pitch_mm,
              static_cast<long long>(width), static_cast<long long>(height), out_dir->c_str());
  return exit_ok;
}

#endif  // RIDGELINE_TOOL_HAS_CALIB

}  // namespace ridgeline::cli
