// ridgeline stereo-calibrate: the stereo calibration of a camera pair from board image pairs
// (calib/stereo_calibrate.hpp), written as the stereo calibration file (io/stereo_file.hpp);
// ridgeline stereo-board-pairs: simulated board pairs of a random rig (sim/stereo_board.hpp)
// with the rig's truth, for users and the tests. Both need Eigen (status 2 without it).
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/stereo_calibrate.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/stereo_file.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/stereo_board.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* stereo_usage =
    "usage: ridgeline stereo-calibrate --board dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM]\n"
    "                                  (--left DIR --right DIR | --pairs LIST.csv) --out FILE.json\n"
    "                                  [--distortion auto|none|k1|k1k2|k1k2k3|k1k2p1p2|full]\n"
    "                                  [--min-poses N] [--min-common N]\n"
    "\n"
    "Calibrates a pair of cameras from images of the dot-grid board seen by both (Zhang per\n"
    "camera, then one Levenberg-Marquardt over both cameras and their relative pose) and writes\n"
    "the stereo calibration file (format ridgeline-stereo-calibration, version 1): both cameras'\n"
    "image and camera objects and right_from_left {R, t_mm}, X_right = R X_left + t, the world\n"
    "frame the left camera's.\n"
    "\n"
    "--left DIR --right DIR: the board images (binary PGM, *.pgm) of each camera; files with\n"
    "  the same name are one board pose. A name in one directory only is a pose that camera\n"
    "  alone saw. --pairs LIST.csv instead: a CSV with the header left,right and one pose a line\n"
    "  (paths relative to the list's directory; an empty field: that camera did not see it).\n"
    "--board: as for `ridgeline calibrate`. The board's columns must run along +u (within 45\n"
    "  degrees) in both images of a pose, so that both cameras number the dots alike.\n"
    "--distortion: the terms estimated per camera (default k1k2p1p2; auto: chosen by their\n"
    "  significance, which can leave out terms the common view barely shows and bias the\n"
    "  relative rotation).\n"
    "--min-poses N: views each camera needs (default 6, >= 3); --min-common N: poses both\n"
    "  cameras saw (default 3, >= 1).\n"
    "\n"
    "An image whose board is not detected is reported and left out. Exit status 1 for an\n"
    "unreadable image, images of one camera that differ in size, too few usable poses, or a\n"
    "calibration that fails; 2 for a bad command line.\n"
    "\n"
    "Simulated pairs: ridgeline stereo-board-pairs --out DIR [--seed N] [--poses N]\n"
    "  [--width W] [--height H] writes DIR/left/pose_NN.pgm, DIR/right/pose_NN.pgm and\n"
    "  DIR/truth.json (the random rig as a stereo calibration file; its report holds the board:\n"
    "  board_rows, board_cols, board_pitch_mm, board_dot_diameter_mm) and prints the --board\n"
    "  argument to use.\n";

int stereo_usage_error(const char* command, const std::string& message) {
  std::fflush(stdout);
  const char* end = std::strstr(stereo_usage, "\n\n");
  std::fprintf(stderr, "ridgeline %s: %s\n%.*s\nTry 'ridgeline %s --help'.\n", command, message.c_str(),
               static_cast<int>(end - stereo_usage), stereo_usage, command);
  return exit_usage;
}

// -1: go on; else the exit status (help printed, or a usage error).
int parse_stereo_args(int argc, char** argv, const char* command, const std::vector<option_spec>& specs, parsed_args& a) {
  const std::string err = parse_args(argc, argv, 2, specs, a);
  if (!err.empty()) return stereo_usage_error(command, err);
  if (a.help) {
    std::fputs(stereo_usage, stdout);
    return exit_ok;
  }
  if (!a.positionals.empty()) return stereo_usage_error(command, "unexpected argument '" + a.positionals[0] + "'");
  return -1;
}

}  // namespace

const char* stereo_usage_text(const std::string& command) {
  return command == "stereo-calibrate" || command == "stereo-board-pairs" ? stereo_usage : nullptr;
}

#ifndef RIDGELINE_TOOL_HAS_CALIB

namespace {
int stereo_not_available(const char* command, int argc, char** argv) {
  parsed_args a;
  if (parse_args(argc, argv, 2, {}, a).empty() && a.help) {
    std::fputs(stereo_usage, stdout);
    return exit_ok;
  }
  std::fprintf(stderr, "ridgeline %s: not available in this build (needs Eigen)\n", command);
  return exit_usage;
}
}  // namespace

int run_stereo_calibrate(int argc, char** argv) { return stereo_not_available("stereo-calibrate", argc, argv); }
int run_stereo_board_pairs(int argc, char** argv) { return stereo_not_available("stereo-board-pairs", argc, argv); }

#else

namespace {

namespace fs = std::filesystem;

using stereo_detector = calib::board_detector<65536, 8192, 512>;
stereo_detector& detector() {
  static stereo_detector d;  // ~1.4 MB of tables: not on the stack
  return d;
}

constexpr std::size_t max_stereo_poses = 64;

struct pose_files {
  std::string name;   // for messages
  std::string path[2];  // empty: that camera did not see the board
};

// The poses of --left DIR --right DIR: *.pgm names of both, sorted.
io::outcome list_dirs(const std::string& left, const std::string& right, std::vector<pose_files>& out) {
  std::map<std::string, pose_files> by_name;
  const std::string dirs[2] = {left, right};
  for (int c = 0; c < 2; ++c) {
    std::error_code ec;
    fs::directory_iterator it(dirs[c], ec);
    if (ec) return io::outcome::failure(status::io_error, dirs[c] + ": cannot read the directory: " + ec.message());
    for (const fs::directory_entry& e : it) {
      if (e.path().extension() != ".pgm") continue;
      pose_files& p = by_name[e.path().filename().string()];
      p.name = e.path().filename().string();
      p.path[c] = e.path().string();
    }
  }
  for (auto& kv : by_name) out.push_back(kv.second);
  return io::outcome::success();
}

// The poses of --pairs LIST.csv: a header naming the columns left and right, then one pose a
// line (fields without quotes; an empty field: that camera did not see the board).
io::outcome list_pairs(const std::string& list, std::vector<pose_files>& out) {
  std::FILE* f = std::fopen(list.c_str(), "rb");
  if (f == nullptr) return io::outcome::failure(status::io_error, list + ": cannot open the file: " + std::strerror(errno));
  std::string text;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
  std::fclose(f);
  const fs::path base = fs::path(list).parent_path();
  int lc = -1, rc = -1;
  std::size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> fields(1);
    for (char ch : line) {
      if (ch == ',') fields.emplace_back();
      else fields.back().push_back(ch);
    }
    if (lc < 0) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i] == "left") lc = static_cast<int>(i);
        if (fields[i] == "right") rc = static_cast<int>(i);
      }
      if (lc < 0 || rc < 0) return io::outcome::failure(status::bad_format, list + ": line 1: the header must name the columns left and right");
      continue;
    }
    if (fields.size() <= static_cast<std::size_t>(lc > rc ? lc : rc))
      return io::outcome::failure(status::bad_format, list + ": line " + std::to_string(line_no) + ": too few fields");
    pose_files p;
    p.name = list + " line " + std::to_string(line_no);
    const std::string names[2] = {fields[static_cast<std::size_t>(lc)], fields[static_cast<std::size_t>(rc)]};
    for (int c = 0; c < 2; ++c)
      if (!names[c].empty()) p.path[c] = fs::path(names[c]).is_absolute() ? names[c] : (base / names[c]).string();
    if (p.path[0].empty() && p.path[1].empty()) continue;
    out.push_back(p);
  }
  if (lc < 0) return io::outcome::failure(status::bad_format, list + ": empty list");
  return io::outcome::success();
}

void print_camera(const char* name, const stereo::camera_view& v, const calib::stereo_camera_report& r) {
  const calib::camera_intrinsics& k = v.camera;
  std::printf("  %-5s %d x %d, %zu views: fx %.2f +- %.2f, fy %.2f +- %.2f, cx %.2f +- %.2f, cy %.2f +- %.2f px\n", name,
              v.width_px, v.height_px, r.views, k.fx_px, r.sigma(0), k.fy_px, r.sigma(1), k.cx_px, r.sigma(2), k.cy_px,
              r.sigma(3));
  std::printf("        k1 %.5f, k2 %.5f, k3 %.5f, p1 %.6f, p2 %.6f (distortion %s); RMS %.4f px, max %.4f px (alone %.4f px)\n",
              k.k1, k.k2, k.k3, k.p1, k.p2, calib::to_string(r.distortion.model), r.reprojection_rms_px,
              r.reprojection_max_px, r.mono_rms_px);
}

}  // namespace

int run_stereo_calibrate(int argc, char** argv) {
  constexpr const char* command = "stereo-calibrate";
  const std::vector<option_spec> specs = {{"board", true}, {"left", true},       {"right", true},      {"pairs", true},
                                          {"out", true},   {"distortion", true}, {"min-poses", true}, {"min-common", true}};
  parsed_args a;
  if (const int rc = parse_stereo_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* board_spec = a.last("board");
  if (board_spec == nullptr) return stereo_usage_error(command, "--board dots:ROWSxCOLS:PITCH_MM is required");
  calib::dot_grid_board board;
  if (!parse_board(*board_spec, board))
    return stereo_usage_error(command, "--board: expected dots:ROWSxCOLS:PITCH_MM (3..64 rows and columns, at most 512 dots), got '" +
                                           *board_spec + "'");
  const std::string* left = a.last("left");
  const std::string* right = a.last("right");
  const std::string* pairs = a.last("pairs");
  if (pairs != nullptr && (left != nullptr || right != nullptr))
    return stereo_usage_error(command, "give either --pairs or --left and --right");
  if (pairs == nullptr && (left == nullptr || right == nullptr))
    return stereo_usage_error(command, "--left DIR and --right DIR (or --pairs LIST.csv) are required");
  const std::string* out_path = a.last("out");
  if (out_path == nullptr || out_path->empty()) return stereo_usage_error(command, "--out FILE.json is required");
  calib::stereo_calib_options opt;
  if (const std::string* d = a.last("distortion"))
    if (!calib::distortion_model_from_string(d->c_str(), opt.distortion))
      return stereo_usage_error(command, "--distortion: expected auto, none, k1, k1k2, k1k2k3, k1k2p1p2 or full, got '" + *d + "'");
  std::int64_t min_poses = 6, min_common = 3;
  if (const io::outcome o = parse_int_options(a, {{"min-poses", 3, 64, &min_poses}, {"min-common", 1, 64, &min_common}}); !o.ok())
    return stereo_usage_error(command, o.error);
  opt.min_poses_per_camera = static_cast<std::size_t>(min_poses);
  opt.min_common_poses = static_cast<std::size_t>(min_common);

  std::vector<pose_files> files;
  const io::outcome lo = pairs ? list_pairs(*pairs, files) : list_dirs(*left, *right, files);
  if (!lo.ok()) return bad_input(command, lo.error);
  if (files.empty()) return bad_input(command, "no board images found");
  if (files.size() > max_stereo_poses)
    return bad_input(command, std::to_string(files.size()) + " poses: at most " + std::to_string(max_stereo_poses) + " are taken");

  // Detect every image's board; a board not found leaves that view out.
  const std::size_t ndots = static_cast<std::size_t>(board.rows * board.cols);
  std::vector<std::vector<calib::board_dot>> dots(2 * files.size());
  std::int32_t width[2] = {0, 0}, height[2] = {0, 0};
  std::string first[2];
  std::size_t left_out = 0;
  for (std::size_t p = 0; p < files.size(); ++p)
    for (int c = 0; c < 2; ++c) {
      const std::string& path = files[p].path[c];
      if (path.empty()) continue;
      io::pgm_read_result img = io::read_pgm_file(path);
      if (!img.ok()) return bad_input(command, path + ": " + img.message);
      if (width[c] == 0) {
        width[c] = img.image.width_px;
        height[c] = img.image.height_px;
        first[c] = path;
      }
      if (img.image.width_px != width[c] || img.image.height_px != height[c])
        return bad_input(command, path + ": size " + std::to_string(img.image.width_px) + " x " + std::to_string(img.image.height_px) +
                                 " differs from " + first[c] + "'s " + std::to_string(width[c]) + " x " + std::to_string(height[c]));
      std::vector<calib::board_dot>& d = dots[2 * p + static_cast<std::size_t>(c)];
      d.assign(ndots, calib::board_dot{});
      const calib::board_detect_config cfg{};  // any_turn off: both cameras number the dots alike
      const calib::board_detection det = img.image.wide() ? detector().detect(img.image.view16(), board, cfg, d.data(), ndots)
                                                          : detector().detect(img.image.view8(), board, cfg, d.data(), ndots);
      if (!det.ok()) {
        std::fflush(stdout);
        std::fprintf(stderr, "ridgeline %s: %s: board not detected: %s; %d dot-like blobs; left out\n", command, path.c_str(),
                     calib::to_string(det.error), det.candidates);
        d.clear();
        ++left_out;
        continue;
      }
      d.resize(static_cast<std::size_t>(det.found));
    }
  std::vector<calib::stereo_pose_view> views(files.size());
  std::size_t seen[2] = {0, 0}, both = 0;
  for (std::size_t p = 0; p < files.size(); ++p) {
    const std::vector<calib::board_dot>& l = dots[2 * p];
    const std::vector<calib::board_dot>& r = dots[2 * p + 1];
    views[p] = calib::stereo_pose_view{l.empty() ? nullptr : l.data(), l.size(), r.empty() ? nullptr : r.data(), r.size()};
    seen[0] += !l.empty();
    seen[1] += !r.empty();
    both += !l.empty() && !r.empty();
  }
  const std::string lost = left_out ? " (" + std::to_string(left_out) + " image" + (left_out > 1 ? "s" : "") + " left out)" : "";
  for (int c = 0; c < 2; ++c)
    if (seen[c] < opt.min_poses_per_camera)
      return bad_input(command, std::string("too few poses: the ") + (c == 0 ? "left" : "right") + " camera has " +
                               std::to_string(seen[c]) + " usable board image" + (seen[c] == 1 ? "" : "s") + lost + ", " +
                               std::to_string(opt.min_poses_per_camera) + " are needed");
  if (both < opt.min_common_poses)
    return bad_input(command, "too few poses seen by both cameras: " + std::to_string(both) + lost + ", " +
                             std::to_string(opt.min_common_poses) + " are needed");

  stereo::stereo_rig rig;
  static calib::stereo_calib_report<max_stereo_poses> rep;  // ~10 KB a pose of solver and report
  const status st = calib::stereo_calibrate<max_stereo_poses>(board, views.data(), views.size(), width[0], height[0], width[1],
                                                              height[1], rig, rep, opt);
  if (st != status::ok) {
    std::string why = std::string("calibration failed: ") + calib::to_string(rep.issue);
    if (rep.issue == calib::calib_issue::too_few_dots || rep.issue == calib::calib_issue::collinear_dots ||
        rep.issue == calib::calib_issue::dot_out_of_board || rep.issue == calib::calib_issue::init_failed)
      why += " (" + files[rep.bad_pose].path[static_cast<int>(rep.bad_camera)] + ")";
    else if (rep.issue == calib::calib_issue::parallel_poses || rep.issue == calib::calib_issue::refinement_failed)
      why += std::string(" (") + calib::to_string(rep.bad_camera) + " camera or joint solution)";
    return bad_input(command, why);
  }

  std::printf("stereo calibration: %zu poses (%zu seen by both, %zu left only, %zu right only)%s, board %dx%d pitch %g mm\n",
              files.size(), both, seen[0] - both, seen[1] - both, lost.c_str(), board.rows, board.cols, board.pitch_mm);
  print_camera("left", rig.left, rep.camera[0]);
  print_camera("right", rig.right, rep.camera[1]);
  const Eigen::Vector3d r = calib::vector_from_rotation(rig.right_from_left.R);
  const Eigen::Vector3d& t = rig.right_from_left.t_mm;
  const double deg = 180.0 / 3.14159265358979323846;
  std::printf("  right_from_left: baseline %.3f +- %.3f mm, t (%.3f, %.3f, %.3f) mm, rotation (%.4f, %.4f, %.4f) deg +- %.4f deg\n",
              rep.baseline_mm, rep.baseline_sigma_mm, t.x(), t.y(), t.z(), r.x() * deg, r.y() * deg, r.z() * deg,
              rep.rotation_sigma_rad * deg);
  std::printf("  joint LM: %d iterations (%s); start from %zu of %zu poses (spread %.3f mrad, %.3f mm)\n", rep.iterations,
              calib::to_string(rep.stop), rep.init_inliers, both, 1e3 * rep.init_spread_rad, rep.init_spread_mm);

  io::stereo_calibration_file f;
  f.rig = rig;
  f.figures = {{"poses", static_cast<double>(files.size())},
               {"common_poses", static_cast<double>(both)},
               {"left_reprojection_rms_px", rep.camera[0].reprojection_rms_px},
               {"right_reprojection_rms_px", rep.camera[1].reprojection_rms_px},
               {"baseline_mm", rep.baseline_mm},
               {"baseline_sigma_mm", rep.baseline_sigma_mm},
               {"rotation_sigma_rad", rep.rotation_sigma_rad},
               {"iterations", static_cast<double>(rep.iterations)}};
  for (int c = 0; c < 2; ++c)
    for (int j = 0; j < calib::two_step_param::count; ++j)
      if (std::isfinite(rep.camera[c].sigma(j)))
        f.figures.emplace_back(std::string(c == 0 ? "left_" : "right_") + calib::two_step_param_name(j) + "_sigma",
                               rep.camera[c].sigma(j));
  const io::outcome w = io::write_stereo_calibration_file(*out_path, f);
  if (!w.ok()) return bad_input(command, w.error);
  std::printf("wrote %s\n", out_path->c_str());
  return exit_ok;
}

int run_stereo_board_pairs(int argc, char** argv) {
  constexpr const char* command = "stereo-board-pairs";
  const std::vector<option_spec> specs = {{"out", true}, {"seed", true}, {"poses", true}, {"width", true}, {"height", true}};
  parsed_args a;
  if (const int rc = parse_stereo_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return stereo_usage_error(command, "--out DIR is required");
  std::int64_t seed = 1, nposes = 12, width = 640, height = 480;
  if (const io::outcome o = parse_int_options(a, {{"seed", 0, INT64_MAX / 4, &seed},
                                                  {"poses", 1, static_cast<std::int64_t>(max_stereo_poses), &nposes},
                                                  {"width", 160, 8192, &width},
                                                  {"height", 120, 8192, &height}});
      !o.ok())
    return stereo_usage_error(command, o.error);
  const sim::stereo_board_scene s =
      sim::random_stereo_board_scene(static_cast<std::uint64_t>(seed), static_cast<std::int32_t>(width), static_cast<std::int32_t>(height));
  std::vector<calib::pose> poses(static_cast<std::size_t>(nposes));
  if (sim::make_stereo_board_poses(s, static_cast<std::int32_t>(nposes), static_cast<std::uint64_t>(seed) + 1, poses.data()) != status::ok)
    return bad_input(command, "the random rig's board cannot be placed in both views at this size (try another --seed)");
  const fs::path dir(*out_dir);
  std::error_code ec;
  for (const char* sub : {"left", "right"}) {
    fs::create_directories(dir / sub, ec);
    if (ec) return bad_input(command, (dir / sub).string() + ": cannot create the directory: " + ec.message());
  }
  std::vector<std::uint8_t> px(static_cast<std::size_t>(width * height));
  const mutable_image_view<std::uint8_t> view{px.data(), static_cast<std::int32_t>(width), static_cast<std::int32_t>(height),
                                              static_cast<std::int32_t>(width), 8};
  std::vector<sim::dot_truth> truth(static_cast<std::size_t>(s.board.rows * s.board.cols));
  for (int c = 0; c < 2; ++c) {
    const sim::calib_scene cs = sim::camera_scene(s, c);
    for (std::size_t p = 0; p < poses.size(); ++p) {
      const std::uint64_t image_seed = static_cast<std::uint64_t>(seed) * 1000003u + 2 * p + static_cast<std::uint64_t>(c);
      if (sim::render_board_image(cs, sim::board_to_camera(s, poses[p], c), image_seed, view, truth.data(), truth.size()) != status::ok)
        return bad_input(command, "cannot render the board image");
      char name[32];
      std::snprintf(name, sizeof name, "pose_%02zu.pgm", p);
      const std::string path = (dir / (c == 0 ? "left" : "right") / name).string();
      const io::outcome o = io::write_pgm_file(path, view.view(), 255);
      if (!o.ok()) return bad_input(command, o.error);
    }
  }
  io::stereo_calibration_file f;
  f.rig = s.rig;
  f.figures = {{"board_rows", static_cast<double>(s.board.rows)},
               {"board_cols", static_cast<double>(s.board.cols)},
               {"board_pitch_mm", s.board.pitch_mm},
               {"board_dot_diameter_mm", s.board.dot_diameter_mm},
               {"seed", static_cast<double>(seed)}};
  const io::outcome w = io::write_stereo_calibration_file((dir / "truth.json").string(), f);
  if (!w.ok()) return bad_input(command, w.error);
  std::printf("wrote %zu board pairs of %" PRId64 " x %" PRId64 " to %s (baseline %.2f mm); truth.json holds the rig\n",
              poses.size(), width, height, out_dir->c_str(), s.rig.right_from_left.t_mm.norm());
  std::printf("board: dots:%dx%d:%.9g:%.9g\n", s.board.rows, s.board.cols, s.board.pitch_mm, s.board.dot_diameter_mm);
  return exit_ok;
}

#endif  // RIDGELINE_TOOL_HAS_CALIB

}  // namespace ridgeline::cli
