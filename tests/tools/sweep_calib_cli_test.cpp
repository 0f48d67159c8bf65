// `ridgeline simulate-sweep-boards` -> `ridgeline sweep-calibrate` end to end on rendered PGMs
// in a scratch directory, the written laser planes against the simulator's truth.csv; and the
// bad inputs with their message and exit status.
//
// Tolerance: bench_sweep_calib measures 0.017 degrees and 0.015 mm (p95) per frame plane on
// such set-ups; the plane's depth at the mean depth of its board points is checked to 0.1 mm
// and the normals to 0.05 degrees.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace sweep_calib_cli_test {

namespace fs = std::filesystem;
using tool_test::run_result;
using tool_test::run_tool;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

struct plane_row {
  int frame;
  double n[3], d;
};

std::vector<plane_row> read_planes(const fs::path& p) {
  const std::string text = tool_test::read_file(p);
  std::vector<plane_row> rows;
  std::size_t pos = text.find('\n');
  REQUIRE(text.substr(0, pos) == "frame,nx,ny,nz,d_mm");
  while (pos + 1 < text.size()) {
    const std::size_t e = text.find('\n', pos + 1);
    const std::string line = text.substr(pos + 1, e - pos - 1);
    plane_row r{};
    REQUIRE(std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf", &r.frame, &r.n[0], &r.n[1], &r.n[2], &r.d) == 5);
    rows.push_back(r);
    pos = e;
  }
  return rows;
}

// The simulator's --board and --axis arguments, split.
std::vector<std::string> split_args(const std::string& out) {
  std::vector<std::string> v;
  std::string cur;
  for (char c : out) {
    if (c == ' ' || c == '\n') { if (!cur.empty()) v.push_back(cur); cur.clear(); }
    else cur.push_back(c);
  }
  if (!cur.empty()) v.push_back(cur);
  return v;
}

TEST_CASE("sweep-calibrate: simulated board frames give the true planes, uniform and per-frame") {
  const fs::path dir = tool_test::fresh_dir("sweep_calib") / "set";
  const run_result sim = run_tool({"simulate-sweep-boards", "--out", dir.string(), "--seed", "7", "--poses", "3", "--frames", "6"});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  const std::vector<std::string> extra = split_args(sim.out);
  REQUIRE(extra.size() == 4);
  const std::vector<plane_row> truth = read_planes(dir / "truth.csv");
  REQUIRE(truth.size() == 6);
  for (const char* angles : {"uniform", "per-frame"}) {
    CAPTURE(angles);
    const fs::path out = dir.parent_path() / (std::string("lasers_") + angles + ".csv");
    std::vector<std::string> args = {"sweep-calibrate", "--calib", (dir / "camera.json").string(), "--boards", dir.string(),
                                     "--out", out.string(), "--angles", angles};
    args.insert(args.end(), extra.begin(), extra.end());
    const run_result r = run_tool(args);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    CHECK(has(r.out, "3 poses, 6 frames with a plane"));
    CHECK(has(r.out, "step"));
    const std::vector<plane_row> est = read_planes(out);
    REQUIRE(est.size() == truth.size());
    for (std::size_t f = 0; f < est.size(); ++f) {
      CHECK(est[f].frame == static_cast<int>(f));
      const plane_row& t = truth[f];
      const plane_row& e = est[f];
      const double c = std::fabs(t.n[0] * e.n[0] + t.n[1] * e.n[1] + t.n[2] * e.n[2]);
      CHECK(std::acos(std::fmin(1.0, c)) * 180.0 / 3.14159265358979323846 < 0.05);
      // The depth error at the truth plane's point nearest (0, 0, 400).
      const double s = t.n[2] * 400.0 - t.d;
      const double x[3] = {-t.n[0] * s, -t.n[1] * s, 400.0 - t.n[2] * s};
      CHECK(std::fabs(e.n[0] * x[0] + e.n[1] * x[1] + e.n[2] * x[2] - e.d) < 0.1);
    }
  }
}

// A grey PGM (as the simulator writes it: "P5\nW H\n255\n" + samples) as a PPM whose three
// channels equal the grey.
void pgm_to_ppm(const fs::path& pgm, const fs::path& ppm) {
  const std::string t = tool_test::read_file(pgm);
  std::size_t pos = 0;
  for (int fields = 0; fields < 4; ++pos)
    if (t[pos] == '\n' || t[pos] == ' ') ++fields;
  std::string out = "P6" + t.substr(2, pos - 2);
  for (std::size_t i = pos; i < t.size(); ++i) out.append(3, t[i]);
  tool_test::write_file(ppm, out);
  fs::remove(pgm);
}

TEST_CASE("sweep-calibrate: PPM board frames read as the mean of their channels") {
  const fs::path base = tool_test::fresh_dir("sweep_calib_ppm");
  const fs::path dir = base / "set";
  const run_result sim = run_tool({"simulate-sweep-boards", "--out", dir.string(), "--seed", "5", "--poses", "2", "--frames", "4"});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  const std::vector<std::string> extra = split_args(sim.out);
  auto calibrate = [&](const fs::path& out) {
    std::vector<std::string> args = {"sweep-calibrate", "--calib", (dir / "camera.json").string(), "--boards", dir.string(),
                                     "--out", out.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_tool(args);
  };
  const run_result a = calibrate(base / "pgm.csv");
  REQUIRE_MESSAGE(a.status == 0, a.err);
  pgm_to_ppm(dir / "pose_1" / "board.pgm", dir / "pose_1" / "board.ppm");
  for (int f = 0; f < 4; ++f)
    pgm_to_ppm(dir / "pose_1" / ("frame_" + std::to_string(f) + ".pgm"), dir / "pose_1" / ("frame_" + std::to_string(f) + ".ppm"));
  const run_result b = calibrate(base / "ppm.csv");
  REQUIRE_MESSAGE(b.status == 0, b.err);
  CHECK(tool_test::read_file(base / "pgm.csv") == tool_test::read_file(base / "ppm.csv"));
  // A frame given twice (.pgm and .ppm).
  fs::copy_file(dir / "pose_0" / "frame_1.pgm", dir / "pose_0" / "frame_01.pgm");
  const run_result c = calibrate(base / "twice.csv");
  CHECK(c.status == 1);
  CHECK(has(c.err, "appears twice"));
}

TEST_CASE("sweep-calibrate: bad input names the file and exits 1") {
  const fs::path base = tool_test::fresh_dir("sweep_calib_bad");
  const fs::path dir = base / "set";
  const run_result sim = run_tool({"simulate-sweep-boards", "--out", dir.string(), "--seed", "3", "--poses", "2", "--frames", "4"});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  const std::vector<std::string> extra = split_args(sim.out);
  const std::string cam = (dir / "camera.json").string();
  auto calibrate = [&](const std::string& calib, const fs::path& boards) {
    std::vector<std::string> args = {"sweep-calibrate", "--calib", calib, "--boards", boards.string(), "--out",
                                     (base / "out.csv").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_tool(args);
  };
  {  // A missing calibration file.
    const run_result r = calibrate((base / "none.json").string(), dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "none.json"));
  }
  {  // A corrupt frame.
    tool_test::write_file(dir / "pose_1" / "frame_2.pgm", std::string("P5\n320 240\n255\nshort"));
    const run_result r = calibrate(cam, dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "frame_2.pgm"));
  }
  {  // A frame of another size.
    tool_test::write_file(dir / "pose_1" / "frame_2.pgm", std::string("P5\n4 2\n255\n") + std::string(8, '\0'));
    const run_result r = calibrate(cam, dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "frame_2.pgm"));
    CHECK(has(r.err, "4 x 2 px"));
  }
  {  // A pose without its board image.
    fs::remove(dir / "pose_1" / "board.pgm");
    const run_result r = calibrate(cam, dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "board.pgm"));
  }
  {  // One pose only.
    fs::remove_all(dir / "pose_1");
    const run_result r = calibrate(cam, dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "at least 2"));
  }
  {  // Two poses whose second shows a blank board: the pose is left out, too few poses.
    fs::create_directories(dir / "pose_5");
    tool_test::write_file(dir / "pose_5" / "board.pgm", std::string("P5\n320 240\n255\n") + std::string(320 * 240, '\x80'));
    fs::copy_file(dir / "pose_0" / "frame_0.pgm", dir / "pose_5" / "frame_0.pgm");
    const run_result r = calibrate(cam, dir);
    CHECK(r.status == 1);
    CHECK(has(r.err, "board not detected"));
    CHECK(has(r.err, "fewer than 2 board poses"));
  }
  {  // Usage errors.
    CHECK(run_tool({"sweep-calibrate", "--calib", cam}).status == 2);
    CHECK(run_tool({"sweep-calibrate", "--calib", cam, "--boards", dir.string(), "--board", "dots:7x9:5", "--out", "x.csv",
                    "--angles", "sometimes"}).status == 2);
    CHECK(run_tool({"help", "sweep-calibrate"}).status == 0);
  }
}

}  // namespace sweep_calib_cli_test
