// The calibration commands of `ridgeline`, run as child processes: simulate --calib auto ->
// calibrate -> extract -> map against the simulator's truth; bad data sets and bad CSV input.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ridgeline/calib/output_frame.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/csv.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;


using tool_test::run_result;
using tool_test::run_tool;

// A 640 x 480 PGM of plain board (no dots): a board image in which nothing is detected.
std::string blank_pgm() { return "P5\n640 480\n255\n" + std::string(640 * 480, static_cast<char>(190)); }

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == ',') { f.push_back(cur); cur.clear(); } else { cur.push_back(c); }
  }
  f.push_back(cur);
  return f;
}

// A simulated default-scene data set, made once (about 1 s).
const fs::path& data_set() {
  static const fs::path dir = [] {
    const fs::path d = tool_test::fresh_dir("calib_set");
    const run_result r = run_tool({"simulate", "--calib", "auto", "--out", (d / "set").string()});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return d / "set";
  }();
  return dir;
}

// Extracts laser_0 .. laser_<images-1> of `set` along columns, maps the centres with the
// calibration file `cal` (and its blob, which must give the same output), and returns the RMS
// distance (um) of the mapped points from laser_truth.csv; n_out and worst_um as named.
double mapped_error_um(const fs::path& set, const fs::path& work, const std::string& cal, const std::string& blob,
                       int images, std::size_t& n_out, double& worst_um) {
  // Extract every laser image along columns and map the centres with (u, v) = (row, x).
  std::vector<std::string> ex{"extract", "--axis", "cols"};
  for (int i = 0; i < images; ++i) ex.push_back((set / ("laser_" + std::to_string(i) + ".pgm")).string());
  const run_result e = run_tool(ex);
  REQUIRE(e.status == 0);
  const std::string ext = (work / "ext.csv").string();
  tool_test::write_file(ext, e.out);
  const run_result m = run_tool({"map", "--axis", "cols", "--calib", cal, ext});
  REQUIRE_MESSAGE(m.status == 0, m.err);
  const run_result mb = run_tool({"map", "--axis", "cols", "--calib", blob}, ext);  // blob, stdin
  REQUIRE_MESSAGE(mb.status == 0, mb.err);
  CHECK(mb.out == m.out);

  std::map<std::pair<int, int>, std::vector<double>> truth_pts;
  {
    std::istringstream in(tool_test::read_file(set / "laser_truth.csv"));
    std::string line;
    std::getline(in, line);
    CHECK(line == "step,u_px,v_px,X_mm,Y_mm,Z_mm");
    while (std::getline(in, line)) {
      const auto f = split(line);
      REQUIRE(f.size() == 6);
      truth_pts[{std::atoi(f[0].c_str()), std::atoi(f[1].c_str())}] = {std::atof(f[3].c_str()), std::atof(f[4].c_str()),
                                                                       std::atof(f[5].c_str())};
    }
  }
  std::istringstream in(m.out);
  std::string line;
  std::getline(in, line);
  CHECK(line == "frame,row,x,X_mm,Y_mm,Z_mm");
  double sum = 0.0, worst = 0.0;
  std::size_t n = 0, lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    const auto f = split(line);
    REQUIRE(f.size() == 6);
    if (f[3].empty()) continue;
    const auto t = truth_pts.find({std::atoi(f[0].c_str()), std::atoi(f[1].c_str())});
    if (t == truth_pts.end()) continue;
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) d2 += std::pow(std::atof(f[3 + k].c_str()) - t->second[static_cast<std::size_t>(k)], 2);
    sum += d2;
    worst = std::fmax(worst, std::sqrt(d2));
    ++n;
  }
  CHECK(lines == static_cast<std::size_t>(images) * 640u);
  n_out = n;
  worst_um = 1000.0 * worst;
  return 1000.0 * std::sqrt(sum / static_cast<double>(n ? n : 1));
}

}  // namespace

TEST_CASE("simulate --calib auto -> calibrate -> extract -> map matches the truth") {
  const fs::path set = data_set();
  for (const char* f : {"steps.csv", "truth.json", "laser_truth.csv", "board_0.pgm", "laser_7.pgm"})
    CHECK_MESSAGE(fs::exists(set / f), f);
  const fs::path work = tool_test::fresh_dir("calib_e2e");
  const std::string cal = (work / "cal.json").string(), blob = (work / "cal.bin").string();
  const run_result c = run_tool({"calibrate", "--method", "auto", "--board", "dots:7x9:7", "--steps", set.string(),
                                 "--out", cal, "--blob", blob});
  REQUIRE_MESSAGE(c.status == 0, c.err);
  CHECK(c.out.find("reprojection RMS") != std::string::npos);
  CHECK(c.out.find("stripe axis cols") != std::string::npos);  // the default scene's line runs along u

  // The calibration against the truth.
  ridgeline::io::calibration_file got, truth, from_blob;
  REQUIRE(ridgeline::io::read_calibration_file(cal, got).ok());
  REQUIRE(ridgeline::io::read_calibration_file((set / "truth.json").string(), truth).ok());
  REQUIRE(ridgeline::io::read_calibration_file(blob, from_blob).ok());
  CHECK(got.method == "auto");
  CHECK(truth.method == "truth");
  CHECK(std::fabs(got.cal.camera.fx_px - truth.cal.camera.fx_px) < 2.0);
  CHECK((got.cal.world_to_camera.t_mm - truth.cal.world_to_camera.t_mm).norm() < 0.2);
  CHECK(from_blob.cal.camera.fx_px == got.cal.camera.fx_px);
  double rms_px = -1.0;
  for (const auto& fig : got.figures)
    if (fig.first == "reprojection_rms_px") rms_px = fig.second;
  CHECK(rms_px > 0.0);
  CHECK(rms_px < 0.1);

  double worst_um = 0.0;
  std::size_t n = 0;
  const double rms_um = mapped_error_um(set, work, cal, blob, 8, n, worst_um);
  REQUIRE(n > 8u * 600u);
  MESSAGE("auto: map vs truth: " << n << " points, RMS " << rms_um << " um, max " << worst_um << " um");
  // Measured 5.5 um RMS, 21 um max (4.4 um RMS with the true calibration: extraction noise).
  CHECK(rms_um < 25.0);
  CHECK(worst_um < 100.0);
}

TEST_CASE("simulate --calib two-step -> calibrate --method two-step -> extract -> map matches the truth") {
  const fs::path work = tool_test::fresh_dir("calib_two_step");
  const fs::path set = work / "set";
  const run_result sim = run_tool({"simulate", "--calib", "two-step", "--out", set.string()});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  for (const char* f : {"poses.csv", "world.pgm", "truth.json", "laser_truth.csv", "board_14.pgm", "laser_14.pgm"})
    CHECK_MESSAGE(fs::exists(set / f), f);
  const std::string cal = (work / "cal.json").string(), blob = (work / "cal.bin").string();
  const run_result c = run_tool({"calibrate", "--method", "two-step", "--board", "dots:7x9:7", "--steps", set.string(),
                                 "--out", cal, "--blob", blob});
  REQUIRE_MESSAGE(c.status == 0, c.err);
  CHECK(c.out.find("method two-step, 15 poses") != std::string::npos);
  ridgeline::io::calibration_file got;
  REQUIRE(ridgeline::io::read_calibration_file(cal, got).ok());
  CHECK(got.method == "two-step");
  double worst_um = 0.0;
  std::size_t n = 0;
  const double rms_um = mapped_error_um(set, work, cal, blob, 15, n, worst_um);
  REQUIRE(n > 15u * 500u);
  MESSAGE("two-step: map vs truth: " << n << " points, RMS " << rms_um << " um, max " << worst_um << " um");
  CHECK(rms_um < 50.0);
  CHECK(worst_um < 150.0);
  // Too few poses: exit 1 with the count.
  tool_test::write_file(set / "poses.csv", "pose\n0\n1\n2\n");
  const run_result few = run_tool({"calibrate", "--method", "two-step", "--board", "dots:7x9:7", "--steps", set.string(),
                                   "--out", cal});
  CHECK(few.status == 1);
  CHECK_MESSAGE(few.err.find("3 pose(s); the two-step method needs at least 15") != std::string::npos, few.err);
}

TEST_CASE("calibrate --method two-step: a pose whose board is not detected is named and left out") {
  const fs::path work = tool_test::fresh_dir("calib_two_step_skip");
  const fs::path set = work / "set";
  const run_result sim = run_tool({"simulate", "--calib", "two-step", "--poses", "16", "--out", set.string()});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  const std::string cal = (work / "cal.json").string();
  auto calibrate = [&](const std::string& board) {
    return run_tool({"calibrate", "--method", "two-step", "--board", board, "--steps", set.string(), "--out", cal});
  };
  tool_test::write_file(set / "board_5.pgm", blank_pgm());
  run_result r = calibrate("dots:7x9:7");
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK_MESSAGE(r.err.find("board_5.pgm: pose 5: board not detected: too few dots; 0 dot-like blobs; left out") !=
                    std::string::npos,
                r.err);
  CHECK_MESSAGE(r.out.find("method two-step, 15 poses (15 with a laser image, left out: pose 5)") != std::string::npos,
                r.out);
  ridgeline::io::calibration_file got;
  REQUIRE(ridgeline::io::read_calibration_file(cal, got).ok());
  double poses = -1.0, left_out = -1.0;
  for (const auto& fig : got.figures) {
    if (fig.first == "poses") poses = fig.second;
    if (fig.first == "poses_left_out") left_out = fig.second;
  }
  CHECK(poses == 15.0);
  CHECK(left_out == 1.0);

  // Rows and columns swapped: the free poses are read as the board turned by 90 degrees, but
  // world.pgm, which fixes the world frame, must show the board as described.
  r = calibrate("dots:9x7:7");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("world.pgm: world board: board not detected: the grid fits the board only with rows and "
                           "columns swapped; 63 dot-like blobs; found 9 columns x 7 rows: did you mean dots:7x9:7?") !=
                    std::string::npos,
                r.err);
  CHECK_MESSAGE(r.err.find("world.pgm defines the world frame and cannot be left out") != std::string::npos, r.err);

  // One pose more left out: fewer than the library's minimum remain.
  tool_test::write_file(set / "board_9.pgm", blank_pgm());
  r = calibrate("dots:7x9:7");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("14 of 16 poses usable (board not detected in poses 5 and 9); the two-step method needs at "
                           "least 15") != std::string::npos,
                r.err);

  // world.pgm is not left out.
  fs::copy_file(set / "board_0.pgm", set / "board_5.pgm", fs::copy_options::overwrite_existing);
  fs::copy_file(set / "board_0.pgm", set / "board_9.pgm", fs::copy_options::overwrite_existing);
  tool_test::write_file(set / "world.pgm", blank_pgm());
  r = calibrate("dots:7x9:7");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("world.pgm: world board: board not detected: too few dots") != std::string::npos, r.err);
}

TEST_CASE("calibrate --frame profiler: the board frame's points turned about Z, X along the laser line") {
  const fs::path set = data_set();
  const fs::path work = tool_test::fresh_dir("calib_frame");
  const std::string cal_b = (work / "board.json").string(), cal_p = (work / "profiler.json").string(),
                    blob_p = (work / "profiler.bin").string();
  const run_result b = run_tool({"calibrate", "--board", "dots:7x9:7", "--steps", set.string(), "--out", cal_b});
  REQUIRE_MESSAGE(b.status == 0, b.err);
  CHECK(b.out.find("world frame board") != std::string::npos);
  const run_result p = run_tool({"calibrate", "--board", "dots:7x9:7", "--steps", set.string(), "--out", cal_p, "--blob",
                                 blob_p, "--frame", "profiler"});
  REQUIRE_MESSAGE(p.status == 0, p.err);
  CHECK(p.out.find("world frame profiler") != std::string::npos);
  ridgeline::io::calibration_file fb, fp;
  REQUIRE(ridgeline::io::read_calibration_file(cal_b, fb).ok());
  REQUIRE(ridgeline::io::read_calibration_file(cal_p, fp).ok());
  CHECK(fb.frame == ridgeline::calib::output_frame::board);
  CHECK(fp.frame == ridgeline::calib::output_frame::profiler);
  CHECK(tool_test::read_file(cal_p).find("\"world_frame\": \"profiler\"") != std::string::npos);
  // The same solution, re-expressed: camera and laser plane untouched.
  CHECK(fp.cal.camera.fx_px == fb.cal.camera.fx_px);
  CHECK(fp.cal.laser_in_camera.d_mm == fb.cal.laser_in_camera.d_mm);
  const ridgeline::result<ridgeline::calib::pose> change = ridgeline::calib::world_to_profiler(fb.cal);
  REQUIRE(change.has_value());

  std::vector<std::string> ex{"extract", "--axis", "cols"};
  for (int i = 0; i < 8; ++i) ex.push_back((set / ("laser_" + std::to_string(i) + ".pgm")).string());
  const run_result e = run_tool(ex);
  REQUIRE(e.status == 0);
  const std::string ext = (work / "ext.csv").string();
  tool_test::write_file(ext, e.out);
  const run_result mb = run_tool({"map", "--axis", "cols", "--calib", cal_b, ext});
  const run_result mp = run_tool({"map", "--axis", "cols", "--calib", cal_p, ext});
  const run_result mblob = run_tool({"map", "--axis", "cols", "--calib", blob_p, ext});
  REQUIRE((mb.status == 0 && mp.status == 0 && mblob.status == 0));
  CHECK(mblob.out == mp.out);
  // Line by line: X_p = C X_b + c (6 decimals printed: 1 nm), Z the same, the points on the
  // laser plane Y = k Z (k of the calibrated plane, nearly 0: it is nearly vertical).
  const Eigen::Vector3d n_p = fp.cal.world_to_camera.R.transpose() * fp.cal.laser_in_camera.n;
  const double k = -n_p.z() / n_p.y();
  std::istringstream ib(mb.out), ip(mp.out);
  std::string lb, lp;
  std::getline(ib, lb);
  std::getline(ip, lp);
  std::size_t n = 0;
  double worst = 0.0, x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  while (std::getline(ib, lb) && std::getline(ip, lp)) {
    const auto fb_ = split(lb), fp_ = split(lp);
    REQUIRE((fb_.size() == 6 && fp_.size() == 6));
    REQUIRE(fb_[3].empty() == fp_[3].empty());
    if (fb_[3].empty()) continue;
    const Eigen::Vector3d xb(std::atof(fb_[3].c_str()), std::atof(fb_[4].c_str()), std::atof(fb_[5].c_str()));
    const Eigen::Vector3d xp(std::atof(fp_[3].c_str()), std::atof(fp_[4].c_str()), std::atof(fp_[5].c_str()));
    worst = std::fmax(worst, (xp - (change->R * xb + change->t_mm)).norm());
    CHECK(std::fabs(xp.z() - xb.z()) <= 1.5e-6);
    CHECK(std::fabs(xp.y() - k * xp.z()) < 1e-5);
    x_lo = std::fmin(x_lo, xp.x());
    x_hi = std::fmax(x_hi, xp.x());
    y_lo = std::fmin(y_lo, xp.y());
    y_hi = std::fmax(y_hi, xp.y());
    ++n;
  }
  CHECK(n > 8u * 600u);
  CHECK(worst < 3e-6);
  MESSAGE("profiler frame: " << n << " points, X " << x_lo << " .. " << x_hi << " mm, Y " << y_lo << " .. " << y_hi
                             << " mm (k = " << k << ")");
  CHECK(x_hi - x_lo > 40.0);  // along the line
  CHECK(y_hi - y_lo < 0.1);   // across it: the plane's tilt times the 14 mm of lift

  CHECK(run_tool({"calibrate", "--board", "dots:7x9:7", "--steps", set.string(), "--out", cal_b, "--frame", "world"})
            .status == 2);
}

TEST_CASE("calibrate: bad data sets exit 1 with the reason") {
  const fs::path set = data_set();
  const fs::path work = tool_test::fresh_dir("calib_bad");
  const std::string out = (work / "cal.json").string();
  auto calibrate = [&](const fs::path& dir) {
    return run_tool({"calibrate", "--board", "dots:7x9:7", "--steps", dir.string(), "--out", out});
  };
  auto copy_set = [&](const std::string& name) {
    const fs::path d = work / name;
    fs::create_directories(d);
    for (const auto& entry : fs::directory_iterator(set)) fs::copy_file(entry.path(), d / entry.path().filename());
    return d;
  };
  SUBCASE("no steps.csv") {
    const fs::path d = work / "empty";
    fs::create_directories(d);
    const run_result r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("steps.csv: cannot read the file") != std::string::npos, r.err);
  }
  SUBCASE("malformed steps.csv") {
    const fs::path d = copy_set("malformed");
    tool_test::write_file(d / "steps.csv", "step,z\n0,0\n");
    run_result r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("line 1: expected the header \"step,z_mm\"") != std::string::npos, r.err);
    tool_test::write_file(d / "steps.csv", "step,z_mm\n0,0\n1,abc\n");
    r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("line 3: bad z_mm value") != std::string::npos, r.err);
  }
  SUBCASE("too few steps") {
    const fs::path d = copy_set("few");
    tool_test::write_file(d / "steps.csv", "step,z_mm\n0,0\n1,2\n");
    const run_result r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("at least 3") != std::string::npos, r.err);
  }
  SUBCASE("a missing image") {
    const fs::path d = copy_set("missing");
    fs::remove(d / "laser_3.pgm");
    const run_result r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("laser_3.pgm") != std::string::npos, r.err);
  }
  SUBCASE("a board that cannot be detected: the step is left out") {
    const fs::path d = copy_set("nodots");
    fs::copy_file(d / "laser_2.pgm", d / "board_2.pgm", fs::copy_options::overwrite_existing);
    const run_result r = calibrate(d);
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK_MESSAGE(r.err.find("board_2.pgm: step 2: board not detected: ") != std::string::npos, r.err);
    CHECK_MESSAGE(r.err.find("; left out") != std::string::npos, r.err);
    CHECK_MESSAGE(r.out.find("method auto, 7 steps (left out: step 2)") != std::string::npos, r.out);
  }
  SUBCASE("too few steps with a detected board: exit 1 with how many were usable") {
    const fs::path d = copy_set("mostly_blank");
    for (int i : {0, 2, 3, 5, 6, 7}) tool_test::write_file(d / ("board_" + std::to_string(i) + ".pgm"), blank_pgm());
    const run_result r = calibrate(d);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("2 of 8 steps usable (board not detected in steps 0, 2, 3, 5, 6 and 7); the automatic "
                             "method needs at least 3") != std::string::npos,
                  r.err);
  }
  SUBCASE("rows and columns swapped in --board: the swapped description is suggested") {
    const run_result r = run_tool({"calibrate", "--board", "dots:9x7:7", "--steps", set.string(), "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("board_0.pgm: step 0: board not detected: the grid fits the board only with rows and "
                             "columns swapped; 63 dot-like blobs; found 9 columns x 7 rows: did you mean dots:7x9:7?") !=
                      std::string::npos,
                  r.err);
    CHECK_MESSAGE(r.err.find("0 of 8 steps usable") != std::string::npos, r.err);
  }
  SUBCASE("a board description that does not fit: the extent found against it") {
    const run_result r = run_tool({"calibrate", "--board", "dots:7x10:7", "--steps", set.string(), "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("found 9 columns x 7 rows, the board has 10 columns x 7 rows") != std::string::npos, r.err);
  }
  SUBCASE("usage errors, and a two-step calibration of a lifting-platform set") {
    CHECK(run_tool({"calibrate", "--board", "dots:7x9", "--steps", set.string(), "--out", out}).status == 2);
    CHECK(run_tool({"calibrate", "--board", "dots:7x9:7", "--out", out}).status == 2);
    CHECK(run_tool({"calibrate", "--method", "three-step", "--board", "dots:7x9:7", "--steps", set.string(), "--out", out}).status == 2);
    const run_result r = run_tool({"calibrate", "--method", "two-step", "--board", "dots:7x9:7", "--steps", set.string(), "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("poses.csv: cannot read the file") != std::string::npos, r.err);
  }
}

TEST_CASE("map: bad CSV and bad calibration exit 1 with the line") {
  const fs::path work = tool_test::fresh_dir("map_bad");
  const std::string cal = (data_set() / "truth.json").string();
  const std::string csv = (work / "in.csv").string();
  auto map_text = [&](const std::string& text) {
    tool_test::write_file(csv, text);
    return run_tool({"map", "--calib", cal, csv});
  };
  run_result r = map_text("frame,row,x\n0,0,1.5\n0,1,\n");
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.out.find("0,1,,,,\n") != std::string::npos);  // no point: empty X, Y, Z
  r = map_text("frame,row,u\n");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("line 1: expected the header") != std::string::npos, r.err);
  r = map_text("frame,row,x\n0,0,1.5\n0,1,abc\n");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("line 3: bad x value") != std::string::npos, r.err);
  r = map_text("frame,row,x\n0,0,1.5,7\n");
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("line 2: expected 3 fields, found 4") != std::string::npos, r.err);
  tool_test::write_file(work / "bad.json", "{\"format\": \"ridgeline-calibration\", \"version\": 1");
  r = run_tool({"map", "--calib", (work / "bad.json").string(), csv});
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("bad.json: line 1") != std::string::npos, r.err);
  CHECK(run_tool({"map", csv}).status == 2);
  CHECK(run_tool({"map", "--calib", cal, "--axis", "diagonal", csv}).status == 2);
}
