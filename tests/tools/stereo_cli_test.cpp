// `ridgeline stereo-board-pairs` -> `ridgeline stereo-calibrate` end to end on rendered PGMs of
// random rigs in a scratch directory, against the rig's truth; --pairs lists, poses seen by
// one camera; and every kind of bad input with its message and exit status.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/io/stereo_file.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace stereo_cli_test {

namespace fs = std::filesystem;
using tool_test::run_result;
using tool_test::run_tool;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The --board argument stereo-board-pairs printed ("board: dots:...").
std::string board_arg(const std::string& out) {
  const std::size_t a = out.find("board: ");
  REQUIRE(a != std::string::npos);
  const std::size_t e = out.find('\n', a);
  return out.substr(a + 7, e - a - 7);
}

struct rig_set {
  fs::path dir;
  std::string board;
  ridgeline::io::stereo_calibration_file truth;
};

// A rendered set of `poses` pairs of random rig `seed` under the scratch directory.
rig_set make_set(const std::string& name, int seed, int poses) {
  rig_set s;
  s.dir = tool_test::fresh_dir(name) / "set";
  const run_result r = run_tool({"stereo-board-pairs", "--out", s.dir.string(), "--seed", std::to_string(seed), "--poses",
                                 std::to_string(poses)});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  s.board = board_arg(r.out);
  const ridgeline::io::outcome o = ridgeline::io::read_stereo_calibration_file((s.dir / "truth.json").string(), s.truth);
  REQUIRE_MESSAGE(o.ok(), o.error);
  return s;
}

double figure(const ridgeline::io::stereo_calibration_file& f, const std::string& name) {
  for (const auto& kv : f.figures)
    if (kv.first == name) return kv.second;
  FAIL("no figure " << name);
  return 0.0;
}

// Calibrates `args` into dir/rig.json and checks it against the truth: the baseline within
// 4 sigma + 0.1 %, the rotation within 5 mrad, the focal lengths within 1 %.
void check_calibration(const rig_set& s, const std::vector<std::string>& inputs, const std::string& out_name) {
  const std::string out = (s.dir.parent_path() / out_name).string();
  std::vector<std::string> args = {"stereo-calibrate", "--board", s.board, "--out", out};
  args.insert(args.end(), inputs.begin(), inputs.end());
  const run_result r = run_tool(args);
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  CHECK(has(r.out, "right_from_left: baseline"));
  CHECK(has(r.out, "wrote " + out));
  ridgeline::io::stereo_calibration_file f;
  const ridgeline::io::outcome o = ridgeline::io::read_stereo_calibration_file(out, f);
  REQUIRE_MESSAGE(o.ok(), o.error);
  const double B = s.truth.rig.right_from_left.t_mm.norm();
  const double dB = std::fabs(f.rig.right_from_left.t_mm.norm() - B);
  CHECK(dB < 4.0 * figure(f, "baseline_sigma_mm") + 1e-3 * B);
  const Eigen::Matrix3d dR = f.rig.right_from_left.R * s.truth.rig.right_from_left.R.transpose();
  CHECK(std::acos(std::fmin(1.0, 0.5 * (dR.trace() - 1.0))) < 5e-3);
  CHECK(std::fabs(f.rig.left.camera.fx_px / s.truth.rig.left.camera.fx_px - 1.0) < 0.01);
  CHECK(std::fabs(f.rig.right.camera.fx_px / s.truth.rig.right.camera.fx_px - 1.0) < 0.01);
  CHECK(f.rig.left.width_px == s.truth.rig.left.width_px);
  CHECK(f.rig.right.height_px == s.truth.rig.right.height_px);
  CHECK(figure(f, "left_reprojection_rms_px") < 0.1);
  CHECK(figure(f, "right_reprojection_rms_px") < 0.1);
}

// The tests stay inside the namespace: in a unity build its names must not meet the other files'.

TEST_CASE("stereo-calibrate: rendered pairs of random rigs calibrate to their truth") {
  for (int seed : {11, 12}) {
    const rig_set s = make_set("stereo_cli_set" + std::to_string(seed), seed, 10);
    CHECK(figure(s.truth, "board_rows") >= 5);
    check_calibration(s, {"--left", (s.dir / "left").string(), "--right", (s.dir / "right").string()}, "rig.json");
  }
}

TEST_CASE("stereo-calibrate: a --pairs list, and poses one camera saw alone") {
  const rig_set s = make_set("stereo_cli_pairs", 21, 10);
  // A list with relative paths; pose 8 only left, pose 9 only right.
  std::string list = "left,right\n";
  for (int p = 0; p < 10; ++p) {
    char name[32];
    std::snprintf(name, sizeof name, "pose_%02d.pgm", p);
    list += (p == 9 ? std::string() : "left/" + std::string(name)) + "," + (p == 8 ? std::string() : "right/" + std::string(name)) + "\n";
  }
  tool_test::write_file(s.dir / "pairs.csv", list);
  check_calibration(s, {"--pairs", (s.dir / "pairs.csv").string()}, "rig_pairs.json");
  // The same by directories: a name in one of them only.
  fs::remove(s.dir / "right" / "pose_08.pgm");
  fs::remove(s.dir / "left" / "pose_09.pgm");
  const std::string out = (s.dir.parent_path() / "rig_dirs.json").string();
  const run_result r = run_tool({"stereo-calibrate", "--board", s.board, "--left", (s.dir / "left").string(), "--right",
                                 (s.dir / "right").string(), "--out", out});
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(has(r.out, "10 poses (8 seen by both, 1 left only, 1 right only)"));
}

TEST_CASE("stereo-calibrate: bad input gives a message and exit status 1") {
  const rig_set s = make_set("stereo_cli_bad", 31, 8);
  const fs::path work = s.dir.parent_path();
  const std::string L = (s.dir / "left").string(), R = (s.dir / "right").string();
  const std::string out = (work / "out.json").string();
  const auto calibrate = [&](const std::string& left, const std::string& right, const std::vector<std::string>& more = {}) {
    std::vector<std::string> args = {"stereo-calibrate", "--board", s.board, "--left", left, "--right", right, "--out", out};
    args.insert(args.end(), more.begin(), more.end());
    return run_tool(args);
  };
  {
    // An unreadable image.
    const fs::path d = work / "unreadable";
    fs::create_directories(d / "left");
    fs::copy(R, d / "right");
    for (const auto& e : fs::directory_iterator(L)) fs::copy_file(e.path(), d / "left" / e.path().filename());
    tool_test::write_file(d / "left" / "pose_03.pgm", std::string("P5\n640 480\n255\n") + "short");
    const run_result r = calibrate((d / "left").string(), (d / "right").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "pose_03.pgm"));
  }
  {
    // A left image of another size.
    const fs::path d = work / "sizes";
    fs::create_directories(d / "left");
    fs::copy(R, d / "right");
    for (const auto& e : fs::directory_iterator(L)) fs::copy_file(e.path(), d / "left" / e.path().filename());
    tool_test::write_file(d / "left" / "pose_05.pgm", "P5\n320 240\n255\n" + std::string(320 * 240, static_cast<char>(190)));
    const run_result r = calibrate((d / "left").string(), (d / "right").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "pose_05.pgm: size 320 x 240 differs"));
  }
  {
    // No board in the right images: each is reported and left out, then too few poses.
    const fs::path d = work / "noboard";
    fs::create_directories(d / "right");
    for (const auto& e : fs::directory_iterator(L))
      tool_test::write_file(d / "right" / e.path().filename(), "P5\n640 480\n255\n" + std::string(640 * 480, static_cast<char>(190)));
    const run_result r = calibrate(L, (d / "right").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "board not detected"));
    CHECK(has(r.err, "left out"));
    CHECK(has(r.err, "too few poses: the right camera has 0 usable board images (8 images left out), 6 are needed"));
  }
  {
    // Too few poses: 4 of them, and too few in common.
    const fs::path d = work / "few";
    fs::create_directories(d / "left");
    fs::create_directories(d / "right");
    for (int p = 0; p < 4; ++p) {
      const std::string n = "pose_0" + std::to_string(p) + ".pgm";
      fs::copy_file(fs::path(L) / n, d / "left" / n);
      fs::copy_file(fs::path(R) / n, d / "right" / n);
    }
    run_result r = calibrate((d / "left").string(), (d / "right").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "too few poses: the left camera has 4 usable board images, 6 are needed"));
    r = calibrate((d / "left").string(), (d / "right").string(), {"--min-poses", "3", "--min-common", "5"});
    CHECK(r.status == 1);
    CHECK(has(r.err, "too few poses seen by both cameras: 4, 5 are needed"));
  }
  {
    // Empty and missing directories, a bad list.
    const fs::path d = work / "empty";
    fs::create_directories(d / "a");
    fs::create_directories(d / "b");
    run_result r = calibrate((d / "a").string(), (d / "b").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "no board images found"));
    r = calibrate((d / "missing").string(), (d / "b").string());
    CHECK(r.status == 1);
    CHECK(has(r.err, "cannot read the directory"));
    tool_test::write_file(d / "list.csv", "a,b\nx.pgm,y.pgm\n");
    r = run_tool({"stereo-calibrate", "--board", s.board, "--pairs", (d / "list.csv").string(), "--out", out});
    CHECK(r.status == 1);
    CHECK(has(r.err, "the header must name the columns left and right"));
  }
  // The output cannot be written.
  run_result r = calibrate(L, R, {"--out", (work / "no" / "dir" / "rig.json").string()});
  CHECK(r.status == 1);
  CHECK(has(r.err, "cannot create"));
  // Command-line errors: status 2.
  r = run_tool({"stereo-calibrate", "--board", "dots:2x9:5", "--left", L, "--right", R, "--out", out});
  CHECK(r.status == 2);
  CHECK(has(r.err, "--board: expected dots:ROWSxCOLS:PITCH_MM"));
  r = run_tool({"stereo-calibrate", "--board", s.board, "--left", L, "--out", out});
  CHECK(r.status == 2);
  r = run_tool({"stereo-calibrate", "--board", s.board, "--left", L, "--right", R, "--out", out, "--distortion", "k9"});
  CHECK(r.status == 2);
  r = run_tool({"stereo-calibrate", "--help"});
  CHECK(r.status == 0);
  CHECK(has(r.out, "ridgeline-stereo-calibration"));
  // `ridgeline help` knows both commands and shows the same text; the overview lists them.
  for (const char* cmd : {"stereo-calibrate", "stereo-board-pairs"}) {
    CAPTURE(cmd);
    const auto h = run_tool({"help", cmd});
    CHECK(h.status == 0);
    CHECK(h.out == r.out);
  }
  const auto overview = run_tool({"--help"});
  CHECK(has(overview.out, "  stereo-calibrate "));
  CHECK(has(overview.out, "  stereo-board-pairs "));
  CHECK(has(overview.out, "  grid "));
  r = run_tool({"stereo-board-pairs", "--poses", "0", "--out", out});
  CHECK(r.status == 2);
}

}  // namespace stereo_cli_test
