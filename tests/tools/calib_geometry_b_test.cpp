// Geometry B (tests/data/calib-geometry-b/README.md): a lifting-platform data set from an
// independent renderer, 1280 x 960 px, the laser line down the image rows and along the board's
// 19-dot rows. The real tool end to end: calibrate from calib/, then extract the three planes
// and map them, against planes.csv (the true stripe point behind every image row); and the same
// mapping with truth.json, the bar the calibration is held to (issue 11).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/output_frame.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/pgm.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_GEOMETRY_B_DIR
#error "RIDGELINE_GEOMETRY_B_DIR must name the unpacked data set (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
using tool_test::run_result;
using tool_test::run_tool;

const fs::path data_dir{RIDGELINE_GEOMETRY_B_DIR};
constexpr int plane_images = 3;
const ridgeline::calib::dot_grid_board board_b{19, 13, 4.0, 2.0};  // dots:19x13:4.0:2.0

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == ',') { f.push_back(cur); cur.clear(); } else if (c != '\r') { cur.push_back(c); }
  }
  f.push_back(cur);
  return f;
}

// planes.csv: (frame, row) -> (X_mm, Z_mm) of the true stripe point.
const std::map<std::pair<int, int>, std::pair<double, double>>& true_points() {
  static const auto points = [] {
    std::map<std::pair<int, int>, std::pair<double, double>> p;
    std::istringstream in(tool_test::read_file(data_dir / "planes" / "planes.csv"));
    std::string line;
    std::getline(in, line);
    REQUIRE(split(line) == std::vector<std::string>{"frame", "row", "u", "X_mm", "Z_mm"});
    while (std::getline(in, line)) {
      const auto f = split(line);
      REQUIRE(f.size() == 5);
      p[{std::atoi(f[0].c_str()), std::atoi(f[1].c_str())}] = {std::atof(f[3].c_str()), std::atof(f[4].c_str())};
    }
    return p;
  }();
  return points;
}

// `ridgeline extract planes/plane_0.pgm ...` (frame j = plane_j), once, as a file for map.
const fs::path& extracted_planes() {
  static const fs::path csv = [] {
    std::vector<std::string> args{"extract"};
    for (int j = 0; j < plane_images; ++j) args.push_back((data_dir / "planes" / ("plane_" + std::to_string(j) + ".pgm")).string());
    const run_result e = run_tool(args);
    REQUIRE_MESSAGE(e.status == 0, e.err);
    const fs::path p = tool_test::fresh_dir("geometry_b_extract") / "planes.csv";
    tool_test::write_file(p, e.out);
    return p;
  }();
  return csv;
}

// How the points `ridgeline map --calib cal` gives for the planes compare with planes.csv,
// joined by (frame, row): Z directly (every frame in question has Z up and Z = 0 on the first
// step's board), X after the best offset and sign (X_true ~ sign X + offset).
struct plane_fit {
  std::size_t joined = 0;      ///< mapped points with a true point
  double z_rms_um = 0.0;
  double z_max_um = 0.0;
  double x_rms_um = 0.0;       ///< after the offset and sign
  int x_sign = 1;
  double x_offset_mm = 0.0;
};

plane_fit fit_planes(const std::string& cal) {
  const run_result m = run_tool({"map", "--calib", cal, extracted_planes().string()});
  REQUIRE_MESSAGE(m.status == 0, m.err);
  std::istringstream in(m.out);
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "frame,row,x,X_mm,Y_mm,Z_mm");
  std::vector<double> xm, xt;
  double z2 = 0.0;
  plane_fit r;
  while (std::getline(in, line)) {
    const auto f = split(line);
    REQUIRE(f.size() == 6);
    if (f[3].empty()) continue;
    const auto t = true_points().find({std::atoi(f[0].c_str()), std::atoi(f[1].c_str())});
    if (t == true_points().end()) continue;
    const double dz = std::atof(f[5].c_str()) - t->second.second;
    z2 += dz * dz;
    r.z_max_um = std::fmax(r.z_max_um, 1000.0 * std::fabs(dz));
    xm.push_back(std::atof(f[3].c_str()));
    xt.push_back(t->second.first);
  }
  r.joined = xm.size();
  REQUIRE(r.joined > 0);
  const double n = static_cast<double>(r.joined);
  r.z_rms_um = 1000.0 * std::sqrt(z2 / n);
  r.x_rms_um = 1e300;
  for (const int sign : {1, -1}) {
    double mean = 0.0;
    for (std::size_t i = 0; i < xm.size(); ++i) mean += xt[i] - sign * xm[i];
    mean /= n;
    double s2 = 0.0;
    for (std::size_t i = 0; i < xm.size(); ++i) s2 += std::pow(xt[i] - sign * xm[i] - mean, 2);
    const double rms_um = 1000.0 * std::sqrt(s2 / n);
    if (rms_um < r.x_rms_um) {
      r.x_rms_um = rms_um;
      r.x_sign = sign;
      r.x_offset_mm = mean;
    }
  }
  return r;
}

// The steps of calib/steps.csv.
std::vector<int> step_numbers() {
  std::istringstream in(tool_test::read_file(data_dir / "calib" / "steps.csv"));
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "step,z_mm");
  std::vector<int> steps;
  while (std::getline(in, line))
    if (!line.empty()) steps.push_back(std::atoi(split(line)[0].c_str()));
  return steps;
}

}  // namespace

TEST_CASE("geometry B: the true calibration maps the planes to 3.7 um in Z; every dot of every board is found") {
  const std::string truth = (data_dir / "truth.json").string();
  const plane_fit t = fit_planes(truth);
  MESSAGE("geometry B, truth.json: " << t.joined << " of " << true_points().size() << " rows, Z RMS " << t.z_rms_um
                                     << " um (max " << t.z_max_um << "), X RMS " << t.x_rms_um << " um (sign "
                                     << t.x_sign << ", offset " << t.x_offset_mm << " mm)");
  // Every row of the three planes has a stripe point and maps (2872 rows in planes.csv).
  CHECK(t.joined == true_points().size());
  CHECK(t.joined > 2800u);
  // The README's figure, the extraction's own noise: measured 3.71 um.
  CHECK(t.z_rms_um > 2.5);
  CHECK(t.z_rms_um < 5.0);
  // The truth's frame is the data's: X as in planes.csv (measured 0.42 um RMS).
  CHECK(t.x_sign == 1);
  CHECK(std::fabs(t.x_offset_mm) < 1e-3);
  CHECK(t.x_rms_um < 2.0);

  // The truth's platform frame is the profiler frame of its own calibration (X along the line,
  // the camera on the -Y side, X = 0 below the point the camera looks at): an independent
  // check of calib/output_frame.hpp.
  ridgeline::io::calibration_file f;
  REQUIRE(ridgeline::io::read_calibration_file(truth, f).ok());
  const ridgeline::result<ridgeline::calib::pose> change = ridgeline::calib::world_to_profiler(f.cal);
  REQUIRE(change.has_value());
  CHECK((change->R - Eigen::Matrix3d::Identity()).norm() < 1e-9);
  CHECK(change->t_mm.norm() < 1e-6);

  // Board detection: all 19 x 13 dots, each grid index once, in every board image.
  auto detector = std::make_unique<ridgeline::calib::board_detector<>>();
  const std::vector<int> steps = step_numbers();
  CHECK(steps.size() == 5u);
  for (const int k : steps) {
    CAPTURE(k);
    const ridgeline::io::pgm_read_result img =
        ridgeline::io::read_pgm_file((data_dir / "calib" / ("board_" + std::to_string(k) + ".pgm")).string());
    REQUIRE_MESSAGE(img.ok(), img.message);
    CHECK(img.image.width_px == 1280);
    CHECK(img.image.height_px == 960);
    const std::size_t n = static_cast<std::size_t>(board_b.rows * board_b.cols);
    std::vector<ridgeline::calib::board_dot> dots(n);
    const ridgeline::calib::board_detection det =
        img.image.wide() ? detector->detect(img.image.view16(), board_b, ridgeline::calib::board_detect_config{}, dots.data(), n)
                         : detector->detect(img.image.view8(), board_b, ridgeline::calib::board_detect_config{}, dots.data(), n);
    REQUIRE_MESSAGE(det.ok(), ridgeline::calib::to_string(det.error));
    CHECK(det.found == static_cast<std::int32_t>(n));
    std::set<std::pair<int, int>> seen;
    for (std::size_t i = 0; i < static_cast<std::size_t>(det.found); ++i) {
      CHECK(dots[i].row >= 0);
      CHECK(dots[i].row < board_b.rows);
      CHECK(dots[i].col >= 0);
      CHECK(dots[i].col < board_b.cols);
      seen.insert({dots[i].row, dots[i].col});
    }
    CHECK(seen.size() == n);
  }
}

// Before issue 11 calibrate exited 1 here with "refinement did not converge" (the covariance's
// pivot test failed on k3 after LM had converged).
TEST_CASE("geometry B: calibrate --method auto maps the planes within 1.2 x the truth's Z RMS") {
  const fs::path work = tool_test::fresh_dir("geometry_b_calibrate");
  const std::string cal = (work / "c.json").string();
  // --frame profiler: X along the laser line as in planes.csv (the board frame's X runs along
  // the board's 13-dot columns, across the line here).
  const run_result c = run_tool({"calibrate", "--method", "auto", "--board", "dots:19x13:4.0:2.0", "--steps",
                                 (data_dir / "calib").string(), "--out", cal, "--frame", "profiler"});
  MESSAGE("geometry B, calibrate: exit " << c.status << "\n" << c.out << c.err);
  REQUIRE(c.status == 0);
  const plane_fit t = fit_planes((data_dir / "truth.json").string());
  const plane_fit got = fit_planes(cal);
  MESSAGE("geometry B, calibrated: " << got.joined << " rows, Z RMS " << got.z_rms_um << " um (max " << got.z_max_um
                                     << "; truth " << t.z_rms_um << "), X RMS " << got.x_rms_um << " um after sign "
                                     << got.x_sign << " and offset " << got.x_offset_mm << " mm (truth " << t.x_rms_um
                                     << ")");
  CHECK(got.joined == t.joined);
  CHECK(got.z_rms_um <= 1.2 * t.z_rms_um);
  // X along the line at all (across it the residual would be the planes' 25 mm spread).
  CHECK(got.x_rms_um < 1000.0);
  // k3 is not determined by dots that reach only r ~ 0.2: the automatic model fixes it, and
  // says so; the result carries no warning.
  CHECK(c.out.find("k3  fixed at 0") != std::string::npos);
  CHECK(c.err.find("warning") == std::string::npos);
}
