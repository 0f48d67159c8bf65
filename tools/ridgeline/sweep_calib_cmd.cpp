// ridgeline sweep-calibrate: the rotating laser's planes from board frames
// (calib/rotating_laser.hpp), written as the laser planes CSV `frame,nx,ny,nz,d_mm`;
// ridgeline simulate-sweep-boards: such board frames rendered for a random set-up
// (sim/sweep_board.hpp), with the camera file and the true planes. Both need Eigen (status 2
// without it).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/rotating_laser.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/laser_planes_file.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sim/sweep_board.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* sweep_calib_usage =
    "usage: ridgeline sweep-calibrate --calib CAMERA.json --boards DIR\n"
    "                                 --board dots:ROWSxCOLS:PITCH_MM[:DIAMETER_MM] --out LASERS.csv\n"
    "                                 [--angles uniform|per-frame] [--axis rows|cols] [--no-line-fit]\n"
    "\n"
    "Calibrates a laser plane that rotates about a fixed axis from board frames and writes the\n"
    "laser planes CSV (frame,nx,ny,nz,d_mm: the plane n . X = d_mm in the camera frame, mm).\n"
    "CAMERA.json is a calibration file (its camera part and image size are used).\n"
    "\n"
    "DIR holds one directory per board pose, DIR/pose_<p> (p a number), each with board.pgm (the\n"
    "board lit, laser off or dim) and the sweep's frames frame_<n>.pgm (the laser on the board;\n"
    "frame n at the same laser angle in every pose; .ppm instead of .pgm is read as the mean of\n"
    "its three channels). A frame seen in two or more poses gives a plane; the rotating model\n"
    "is fitted to all of them (docs/sweep.md).\n"
    "\n"
    "--board: as for `ridgeline calibrate`.\n"
    "--angles: uniform (default): angle0 + n step; per-frame: a free angle per frame (an\n"
    "  encoder's schedule).\n"
    "--axis: rows (default): one laser centre per image row (a line down the image); cols: per\n"
    "  column (a line across it).\n"
    "--no-line-fit: use the extracted centres as they are (default: the robust board line of\n"
    "  seed section 3.1 drops outliers and moves the centres onto the line).\n"
    "\n"
    "The CSV has one line per frame number 0 .. the largest present. Prints the RMS point-plane\n"
    "distance, the axis and the step. A pose whose board is not detected is reported and left\n"
    "out. Exit status 1 for an unreadable or malformed file (named), images whose size differs\n"
    "from the calibration's, or a calibration that fails; 2 for a bad command line.\n"
    "\n"
    "Simulated boards: ridgeline simulate-sweep-boards --out DIR [--seed N] [--poses N]\n"
    "  [--frames N] [--width W] [--height H] renders a random camera, rotating laser and board\n"
    "  poses into DIR in the layout above (lines across the image: use --axis cols), with\n"
    "  DIR/camera.json (the true camera) and DIR/truth.csv (the true planes), and prints the\n"
    "  --board argument to use.\n";

}  // namespace

const char* sweep_calib_usage_text(const std::string& command) {
  return command == "sweep-calibrate" || command == "simulate-sweep-boards" ? sweep_calib_usage : nullptr;
}

#ifndef RIDGELINE_TOOL_HAS_CALIB

namespace {
int sweep_not_available(const char* command, int argc, char** argv) {
  parsed_args a;
  if (parse_args(argc, argv, 2, {}, a).empty() && a.help) {
    std::fputs(sweep_calib_usage, stdout);
    return exit_ok;
  }
  std::fprintf(stderr, "ridgeline %s: not available in this build (needs Eigen)\n", command);
  return exit_usage;
}
}  // namespace

int run_sweep_calibrate(int argc, char** argv) { return sweep_not_available("sweep-calibrate", argc, argv); }
int run_simulate_sweep_boards(int argc, char** argv) { return sweep_not_available("simulate-sweep-boards", argc, argv); }

#else

namespace {

namespace fs = std::filesystem;

using sweep_detector = calib::board_detector<65536, 8192, 512>;
sweep_detector& detector() {
  static sweep_detector d;  // ~1.4 MB of tables: not on the stack
  return d;
}

constexpr std::int32_t max_line_px = 4096;
constexpr std::size_t max_frames = 1024;  // ~300 KB of the calibration's stack
using laser_report = calib::rotating_laser_report<max_frames>;

// "prefix<digits>suffix" -> the number, or -1.
long parse_numbered(const std::string& name, const char* prefix, const char* suffix) {
  const std::size_t lp = std::strlen(prefix), ls = std::strlen(suffix);
  if (name.size() <= lp + ls || name.compare(0, lp, prefix) != 0 || name.compare(name.size() - ls, ls, suffix) != 0)
    return -1;
  const std::string digits = name.substr(lp, name.size() - lp - ls);
  if (digits.empty() || digits.size() > 6) return -1;
  for (char c : digits)
    if (c < '0' || c > '9') return -1;
  return std::stol(digits);
}

struct pose_dir {
  long index = 0;
  fs::path dir;
  std::map<long, fs::path> frames;
};

// Reads a grey image: a PGM as it is, a PPM as the mean of its three channels (rounded), so
// that colour board frames work too. The error message does not name the file.
bool read_grey(const fs::path& path, io::pgm_image& out, std::string& error) {
  if (path.extension() != ".ppm") {
    io::pgm_read_result r = io::read_pgm_file(path.string());
    if (!r.ok()) { error = r.message; return false; }
    out = std::move(r.image);
    return true;
  }
  io::ppm_read_result r = io::read_ppm_file(path.string());
  if (!r.ok()) { error = r.message; return false; }
  out = io::pgm_image{};
  out.width_px = r.image.width_px;
  out.height_px = r.image.height_px;
  out.maxval = r.image.maxval;
  out.bit_depth = r.image.bit_depth;
  const std::size_t n = static_cast<std::size_t>(out.width_px) * static_cast<std::size_t>(out.height_px);
  if (r.image.wide()) {
    out.pixels16.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out.pixels16[i] = static_cast<std::uint16_t>(
          (r.image.samples16[3 * i] + r.image.samples16[3 * i + 1] + r.image.samples16[3 * i + 2] + 1u) / 3u);
  } else {
    out.pixels8.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out.pixels8[i] = static_cast<std::uint8_t>(
          (r.image.samples8[3 * i] + r.image.samples8[3 * i + 1] + r.image.samples8[3 * i + 2] + 1u) / 3u);
  }
  return true;
}

// Extracts one frame.
template <typename Pixel>
status extract_frame(image_view<Pixel> img, const extractor_config& cfg, std::vector<stripe_point>& prof) {
  static frame_extractor<Pixel, max_line_px> fx;
  if (fx.configure(cfg) != status::ok) return status::invalid_argument;
  prof.assign(static_cast<std::size_t>(cfg.axis == stripe_axis::rows ? img.height_px() : img.width_px()), stripe_point{});
  return fx.extract(img, prof.data(), prof.size());
}

}  // namespace

int run_sweep_calibrate(int argc, char** argv) {
  constexpr const char* command = "sweep-calibrate";
  const std::vector<option_spec> specs = {{"calib", true}, {"boards", true}, {"board", true}, {"out", true},
                                          {"angles", true}, {"axis", true},  {"no-line-fit", false}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* cal_path = a.last("calib");
  if (cal_path == nullptr || cal_path->empty()) return usage_error(command, "--calib CAMERA.json is required");
  const std::string* boards = a.last("boards");
  if (boards == nullptr || boards->empty()) return usage_error(command, "--boards DIR is required");
  const std::string* board_spec = a.last("board");
  if (board_spec == nullptr) return usage_error(command, "--board dots:ROWSxCOLS:PITCH_MM is required");
  calib::dot_grid_board board;
  if (!parse_board(*board_spec, board))
    return usage_error(command, "--board: expected dots:ROWSxCOLS:PITCH_MM (3..64 rows and columns, at most 512 dots), got '" +
                                    *board_spec + "'");
  const std::string* out_path = a.last("out");
  if (out_path == nullptr || out_path->empty()) return usage_error(command, "--out LASERS.csv is required");
  calib::rotating_laser_options opt;
  if (const std::string* s = a.last("angles")) {
    if (*s == "uniform") opt.angles = calib::laser_angles::uniform;
    else if (*s == "per-frame") opt.angles = calib::laser_angles::per_frame;
    else return usage_error(command, "--angles: expected uniform or per-frame, got '" + *s + "'");
  }
  stripe_axis axis = stripe_axis::rows;
  if (const std::string* s = a.last("axis")) {
    if (*s == "rows") axis = stripe_axis::rows;
    else if (*s == "cols") axis = stripe_axis::cols;
    else return usage_error(command, "--axis: expected rows or cols, got '" + *s + "'");
  }
  const bool line_fit = !a.has("no-line-fit");

  io::calibration_file cf;
  if (const io::outcome o = io::read_calibration_file(*cal_path, cf); !o.ok()) return bad_input(command, o.error);
  const calib::camera_intrinsics cam = cf.cal.camera;
  const std::int32_t width = cf.cal.image_width_px, height = cf.cal.image_height_px;

  // The layout: DIR/pose_<p>/board.pgm and frame_<n>.pgm.
  std::vector<pose_dir> poses;
  {
    std::error_code ec;
    fs::directory_iterator it(*boards, ec);
    if (ec) return bad_input(command, *boards + ": cannot read the directory: " + ec.message());
    std::map<long, pose_dir> by_index;
    for (const fs::directory_entry& e : it) {
      const long p = parse_numbered(e.path().filename().string(), "pose_", "");
      if (p < 0 || !e.is_directory()) continue;
      pose_dir pd;
      pd.index = p;
      pd.dir = e.path();
      std::error_code ec2;
      fs::directory_iterator fit(e.path(), ec2);
      if (ec2) return bad_input(command, e.path().string() + ": cannot read the directory: " + ec2.message());
      for (const fs::directory_entry& fe : fit) {
        long n = parse_numbered(fe.path().filename().string(), "frame_", ".pgm");
        if (n < 0) n = parse_numbered(fe.path().filename().string(), "frame_", ".ppm");
        if (n < 0) continue;
        if (static_cast<std::size_t>(n) >= max_frames)
          return bad_input(command, fe.path().string() + ": frame number above " + std::to_string(max_frames - 1));
        if (pd.frames.count(n))
          return bad_input(command, fe.path().string() + ": frame " + std::to_string(n) + " appears twice (with " +
                                   pd.frames[n].filename().string() + ")");
        pd.frames[n] = fe.path();
      }
      by_index[p] = pd;
    }
    for (auto& kv : by_index) poses.push_back(kv.second);
  }
  if (poses.size() < 2)
    return bad_input(command, *boards + ": " + std::to_string(poses.size()) + " pose directories (pose_<p>): at least 2 are needed");

  std::vector<calib::laser_board_point> pts;
  std::vector<stripe_point> prof;
  const std::size_t ndots = static_cast<std::size_t>(board.rows * board.cols);
  std::vector<calib::board_dot> dots(ndots);
  long max_frame = -1;
  std::size_t used_poses = 0, outliers = 0, centres = 0;
  for (const pose_dir& pd : poses) {
    std::string board_path = (pd.dir / "board.pgm").string();
    if (!fs::exists(board_path) && fs::exists(pd.dir / "board.ppm")) board_path = (pd.dir / "board.ppm").string();
    struct { io::pgm_image image; } img;
    std::string error;
    if (!read_grey(board_path, img.image, error)) return bad_input(command, board_path + ": " + error);
    if (img.image.width_px != width || img.image.height_px != height)
      return bad_input(command, board_path + ": " + std::to_string(img.image.width_px) + " x " + std::to_string(img.image.height_px) +
                               " px, but the calibration is for " + std::to_string(width) + " x " + std::to_string(height));
    const calib::board_detection d = img.image.wide()
                                         ? detector().detect(img.image.view16(), board, calib::board_detect_config{}, dots.data(), ndots)
                                         : detector().detect(img.image.view8(), board, calib::board_detect_config{}, dots.data(), ndots);
    if (!d.ok()) {
      std::fprintf(stderr, "ridgeline %s: %s: board not detected (%s): pose left out\n", command, board_path.c_str(),
                   calib::to_string(d.error));
      continue;
    }
    calib::pose bp;
    calib::two_step_report<4> tr;
    if (calib::two_step_board_pose(board, cam, dots.data(), static_cast<std::size_t>(d.found), bp, tr) != status::ok) {
      std::fprintf(stderr, "ridgeline %s: %s: no board pose from its dots: pose left out\n", command, board_path.c_str());
      continue;
    }
    ++used_poses;
    for (const auto& fr : pd.frames) {
      const std::string path = fr.second.string();
      struct { io::pgm_image image; } fi;
      if (!read_grey(fr.second, fi.image, error)) return bad_input(command, path + ": " + error);
      if (fi.image.width_px != width || fi.image.height_px != height)
        return bad_input(command, path + ": " + std::to_string(fi.image.width_px) + " x " + std::to_string(fi.image.height_px) +
                                 " px, but the calibration is for " + std::to_string(width) + " x " + std::to_string(height));
      extractor_config cfg = default_config_for_bit_depth(fi.image.bit_depth);
      cfg.axis = axis;
      const status es = fi.image.wide() ? extract_frame(fi.image.view16(), cfg, prof) : extract_frame(fi.image.view8(), cfg, prof);
      if (es != status::ok) return bad_input(command, path + ": extraction failed (" + to_string(es) + ")");
      std::vector<calib::laser_board_point> buf(prof.size());
      std::size_t n = 0;
      calib::profile_points_report rep;
      calib::board_points_from_profile<max_line_px>(cam, bp, static_cast<std::int32_t>(pd.index), static_cast<std::int32_t>(fr.first),
                                                    axis, prof.data(), prof.size(), line_fit, buf.data(), buf.size(), &n, &rep);
      pts.insert(pts.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
      outliers += rep.outliers;
      centres += rep.centres;
      if (fr.first > max_frame) max_frame = fr.first;
    }
  }
  if (max_frame < 0) return bad_input(command, *boards + ": no frame_<n>.pgm in the pose directories");

  static laser_report rep;
  sweep::rotating_laser laser;
  const status s = calib::rotating_laser_calibrate<max_frames>(pts.data(), pts.size(), laser, rep, opt);
  if (s != status::ok)
    return bad_input(command, *boards + ": calibration failed: " + calib::to_string(rep.issue) + " (" + std::to_string(used_poses) +
                             " poses with a board, " + std::to_string(rep.frames) + " frames with a plane, " +
                             std::to_string(pts.size()) + " points)");
  std::vector<sweep::frame_plane> planes;
  for (long f = 0; f <= max_frame; ++f) planes.push_back(calib::calibrated_plane(laser, rep, static_cast<std::int32_t>(f)));
  if (const io::outcome o = io::write_laser_planes_file(*out_path, planes); !o.ok()) return bad_input(command, o.error);

  const double deg = 180.0 / 3.14159265358979323846;
  std::printf("sweep-calibrate: %zu poses, %zu frames with a plane (%d..%d), %zu points (%zu centres, %zu line outliers)\n",
              used_poses, rep.frames, rep.first_frame, rep.last_frame, rep.points, centres, outliers);
  std::printf("  angles %s; RMS %.4f mm, max %.4f mm (per-frame plane fits %.4f mm, LM %s in %d iterations)\n",
              opt.angles == calib::laser_angles::uniform ? "uniform" : "per-frame", rep.rms_mm, rep.max_abs_mm,
              rep.frame_fit_rms_mm, calib::to_string(rep.stop), rep.iterations);
  std::printf("  axis point (%.3f, %.3f, %.3f) mm, direction (%.6f, %.6f, %.6f)\n", laser.axis_point_mm[0],
              laser.axis_point_mm[1], laser.axis_point_mm[2], laser.axis_dir[0], laser.axis_dir[1], laser.axis_dir[2]);
  std::printf("  angle0 %.5f deg, step %.6f deg per frame\n", laser.angle0_rad * deg, laser.step_rad * deg);
  std::printf("  wrote %s (%zu planes)\n", out_path->c_str(), planes.size());
  return exit_ok;
}

int run_simulate_sweep_boards(int argc, char** argv) {
  constexpr const char* command = "simulate-sweep-boards";
  const std::vector<option_spec> specs = {{"out", true},    {"seed", true},  {"poses", true},
                                          {"frames", true}, {"width", true}, {"height", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* out = a.last("out");
  if (out == nullptr || out->empty()) return usage_error(command, "--out DIR is required");
  std::int64_t seed = 1, npose = 3, nframe = 8, w = 320, h = 240;
  if (const io::outcome o = parse_int_options(a, {{"seed", 0, 1000000000, &seed},
                                                  {"poses", 2, sim::max_sweep_board_poses, &npose},
                                                  {"frames", 3, 1000, &nframe},
                                                  {"width", 160, 2048, &w},
                                                  {"height", 120, 2048, &h}});
      !o.ok())
    return usage_error(command, o.error);
  sim::sweep_board_setup su;
  if (sim::make_sweep_board_setup(static_cast<std::uint64_t>(seed), static_cast<std::int32_t>(w), static_cast<std::int32_t>(h),
                                  static_cast<std::int32_t>(nframe), static_cast<std::int32_t>(npose), su) != status::ok)
    return bad_input(command, "no set-up could be placed for this seed and size");
  std::error_code ec;
  fs::create_directories(*out, ec);
  if (ec) return bad_input(command, *out + ": cannot create the directory: " + ec.message());
  const sim::calib_scene& sc = su.scene;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
  std::vector<sim::dot_truth> dt(static_cast<std::size_t>(sc.board.rows * sc.board.cols));
  std::vector<sim::stripe_truth> st(static_cast<std::size_t>(w));
  const mutable_image_view<std::uint8_t> view{img.data(), static_cast<std::int32_t>(w), static_cast<std::int32_t>(h),
                                              static_cast<std::int32_t>(w), 8};
  const image_view<std::uint8_t> cview(img.data(), static_cast<std::int32_t>(w), static_cast<std::int32_t>(h),
                                       static_cast<std::int32_t>(w));
  for (std::int32_t p = 0; p < su.pose_count; ++p) {
    const fs::path dir = fs::path(*out) / ("pose_" + std::to_string(p));
    fs::create_directories(dir, ec);
    if (ec) return bad_input(command, dir.string() + ": cannot create the directory: " + ec.message());
    if (sim::render_board_image(sc, su.board_to_camera[static_cast<std::size_t>(p)], static_cast<std::uint64_t>(seed) * 31 + p, view,
                                dt.data(), dt.size()) != status::ok)
      return bad_input(command, "rendering failed");
    if (const io::outcome o = io::write_pgm_file((dir / "board.pgm").string(), cview, 255); !o.ok()) return bad_input(command, o.error);
    for (std::int32_t f = 0; f < su.frames; ++f) {
      if (sim::render_sweep_board_frame(sc, su.board_to_camera[static_cast<std::size_t>(p)], su.laser, f,
                                        static_cast<std::uint64_t>(seed) * 977 + p * 101 + f, view, st.data(), st.size()) != status::ok)
        return bad_input(command, "rendering failed");
      if (const io::outcome o = io::write_pgm_file((dir / ("frame_" + std::to_string(f) + ".pgm")).string(), cview, 255); !o.ok())
        return bad_input(command, o.error);
    }
  }
  io::calibration_file cf;
  cf.method = "truth";
  cf.cal.camera = sc.camera;
  cf.cal.image_width_px = static_cast<std::int32_t>(w);
  cf.cal.image_height_px = static_cast<std::int32_t>(h);
  cf.cal.laser_in_camera = sim::to_calib_plane(sweep::plane_of_frame(su.laser, 0));
  if (const io::outcome o = io::write_calibration_json_file((fs::path(*out) / "camera.json").string(), cf); !o.ok())
    return bad_input(command, o.error);
  std::vector<sweep::frame_plane> planes;
  for (std::int32_t f = 0; f < su.frames; ++f) planes.push_back(sweep::plane_of_frame(su.laser, f));
  if (const io::outcome o = io::write_laser_planes_file((fs::path(*out) / "truth.csv").string(), planes); !o.ok())
    return bad_input(command, o.error);
  std::printf("--board dots:%dx%d:%.6g:%.6g --axis cols\n", sc.board.rows, sc.board.cols, sc.board.pitch_mm,
              sc.board.dot_diameter_mm);
  return exit_ok;
}

#endif

}  // namespace ridgeline::cli
