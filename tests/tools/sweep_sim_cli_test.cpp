// `ridgeline simulate-sweep`, run as a child process: every file it writes read back with the io
// readers, the truth centres triangulated with the written camera and planes (calib/, not the
// simulator's model) against the written depth map, the laser in the frames where the truth puts
// it, the laser-off and unmixing modes, and bad command lines.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/laser_planes_file.hpp"
#include "ridgeline/io/lights_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
namespace io = ridgeline::io;
using tool_test::run_tool;

struct sweep_sim_centre_row {
  int frame = 0, row = 0;
  bool found = false;
  double x = 0.0;
};

std::vector<sweep_sim_centre_row> sweep_sim_read_centres(const fs::path& p) {
  std::istringstream in(tool_test::read_file(p));
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "frame,row,x");
  std::vector<sweep_sim_centre_row> out;
  while (std::getline(in, line)) {
    sweep_sim_centre_row r;
    const std::size_t a = line.find(','), b = line.find(',', a + 1);
    REQUIRE(a != std::string::npos);
    REQUIRE(b != std::string::npos);
    r.frame = std::stoi(line.substr(0, a));
    r.row = std::stoi(line.substr(a + 1, b - a - 1));
    r.found = b + 1 < line.size();
    if (r.found) r.x = std::stod(line.substr(b + 1));
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST_CASE("simulate-sweep: the files read back and the truth centres triangulate onto the truth depth") {
  for (const char* seed : {"3", "8"}) {
    CAPTURE(seed);
    const fs::path dir = tool_test::fresh_dir(std::string("sweep_sim_") + seed);
    const auto r = run_tool({"simulate-sweep", "--out", dir.string(), "--scene", "random", "--preset", "compact",
                             "--frames", "6", "--seed", seed});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    io::calibration_file cam;
    REQUIRE(io::read_calibration_file((dir / "camera.json").string(), cam).ok());
    CHECK(cam.cal.image_width_px == 320);
    CHECK(cam.cal.image_height_px == 240);
    std::vector<ridgeline::sweep::frame_plane> planes;
    REQUIRE(io::read_laser_planes_file((dir / "lasers.csv").string(), planes).ok());
    REQUIRE(planes.size() == 6u);
    ridgeline::photometric::light_set lights;
    REQUIRE(io::read_lights_file((dir / "lights.json").string(), lights).ok());
    CHECK(lights.working_distance_mm > 0.0f);
    const io::pfm_read_result depth = io::read_pfm_file((dir / "truth_depth.pfm").string());
    REQUIRE(depth.ok());
    REQUIRE(depth.image.width_px == 320);
    REQUIRE(depth.image.channels == 1);
    const io::pfm_read_result normals = io::read_pfm_file((dir / "truth_normals.pfm").string());
    REQUIRE(normals.ok());
    REQUIRE(normals.image.channels == 3);
    REQUIRE(io::read_pgm_file((dir / "truth_mask.pgm").string()).ok());
    std::vector<io::ppm_image> frames;
    for (int n = 0; n < 6; ++n) {
      io::ppm_read_result f = io::read_ppm_file((dir / "frames" / ("frame_" + std::to_string(n) + ".ppm")).string());
      REQUIRE(f.ok());
      CHECK(f.image.maxval == 255u);
      CHECK(f.image.width_px == 320);
      frames.push_back(std::move(f.image));
    }
    CHECK(!fs::exists(dir / "frames" / "frame_6.ppm"));
    const std::vector<sweep_sim_centre_row> rows = sweep_sim_read_centres(dir / "truth_centres.csv");
    REQUIRE(rows.size() == 6u * 240u);
    int found = 0, on_depth = 0, peaked = 0;
    for (const sweep_sim_centre_row& c : rows) {
      if (!c.found) continue;
      ++found;
      const ridgeline::sweep::frame_plane& pl = planes[static_cast<std::size_t>(c.frame)];
      REQUIRE(pl.frame == c.frame);
      const auto ray = ridgeline::calib::pixel_to_ray(cam.cal.camera, c.x, c.row);
      REQUIRE(ray.has_value());
      const Eigen::Vector3d n(pl.n[0], pl.n[1], pl.n[2]);
      const double z = pl.d_mm / n.dot(*ray);  // ray = (x, y, 1): Z of the plane point
      const int u0 = static_cast<int>(std::floor(c.x));
      const float* d = depth.image.samples.data() + static_cast<std::size_t>(c.row) * 320u;
      if (u0 + 1 < 320 && std::isfinite(d[u0]) && std::isfinite(d[u0 + 1]) && std::fabs(d[u0] - d[u0 + 1]) < 2.0f) {
        const double lo = std::fmin(d[u0], d[u0 + 1]) - 0.05, hi = std::fmax(d[u0], d[u0 + 1]) + 0.05;
        CHECK(z >= lo);
        CHECK(z <= hi);
        ++on_depth;
      }
      // The red excess over a frame with the laser elsewhere peaks within 2 px of the truth.
      const ridgeline::rgb_view<std::uint8_t> v = frames[static_cast<std::size_t>(c.frame)].view8();
      const ridgeline::rgb_view<std::uint8_t> w = frames[static_cast<std::size_t>((c.frame + 3) % 6)].view8();
      int best_u = 0, best = -1000;
      for (int u = 0; u < 320; ++u) {
        const int e = v.at(u, c.row, ridgeline::rgb_channel::r) - w.at(u, c.row, ridgeline::rgb_channel::r);
        if (e > best) {
          best = e;
          best_u = u;
        }
      }
      peaked += std::fabs(best_u - c.x) <= 2.0;
    }
    CHECK(found > 300);
    CHECK(on_depth > found / 2);
    CHECK(peaked > found * 8 / 10);
  }
}

TEST_CASE("simulate-sweep: laser-off alternates exposures, unmix has no red light, 16 bits are 12 significant") {
  const fs::path dir = tool_test::fresh_dir("sweep_sim_modes");
  auto r = run_tool({"simulate-sweep", "--out", (dir / "off").string(), "--preset", "compact", "--frames", "3",
                     "--mode", "laser-off", "--bits", "16"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  std::vector<ridgeline::sweep::frame_plane> planes;
  REQUIRE(io::read_laser_planes_file((dir / "off" / "lasers.csv").string(), planes).ok());
  REQUIRE(planes.size() == 3u);
  CHECK(planes[1].frame == 2);
  const io::ppm_read_result f2 = io::read_ppm_file((dir / "off" / "frames" / "frame_2.ppm").string());
  const io::ppm_read_result f3 = io::read_ppm_file((dir / "off" / "frames" / "frame_3.ppm").string());
  const io::ppm_read_result f5 = io::read_ppm_file((dir / "off" / "frames" / "frame_5.ppm").string());
  REQUIRE(f2.ok());
  REQUIRE(f3.ok());
  REQUIRE(f5.ok());
  CHECK(f2.image.maxval == 4095u);
  CHECK(!fs::exists(dir / "off" / "frames" / "frame_6.ppm"));
  // Laser-off frames differ only by noise; the laser-on frame has a strong red excess.
  int big_on = 0, big_off = 0;
  for (std::size_t i = 0; i < f3.image.samples16.size(); i += 3) {
    big_on += f2.image.samples16[i] > f3.image.samples16[i] + 400;
    big_off += f5.image.samples16[i] > f3.image.samples16[i] + 400;
  }
  CHECK(big_on > 100);
  CHECK(big_off == 0);

  // The crosstalk goes into lights.json.
  r = run_tool({"simulate-sweep", "--out", (dir / "xt").string(), "--preset", "compact", "--frames", "1", "--crosstalk", "0.1"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  ridgeline::photometric::light_set lights;
  REQUIRE(io::read_lights_file((dir / "xt" / "lights.json").string(), lights).ok());
  CHECK(lights.crosstalk[0][1] == doctest::Approx(0.1));
  CHECK(lights.crosstalk[2][2] == doctest::Approx(1.0));

  r = run_tool({"simulate-sweep", "--out", (dir / "unmix").string(), "--preset", "compact", "--frames", "2", "--mode", "unmix"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(!fs::exists(dir / "unmix" / "lights.json"));
  const io::ppm_read_result u0 = io::read_ppm_file((dir / "unmix" / "frames" / "frame_0.ppm").string());
  REQUIRE(u0.ok());
  int red_dark = 0, total = 0;  // no red scene light: the red channel is backscatter and noise off the laser
  for (std::size_t i = 0; i < u0.image.samples8.size(); i += 3, ++total) red_dark += u0.image.samples8[i] < 20;
  CHECK(red_dark > total * 9 / 10);
}

TEST_CASE("simulate-sweep: bad command lines exit 2, an unwritable output exits 1 naming it") {
  const fs::path dir = tool_test::fresh_dir("sweep_sim_bad");
  CHECK(run_tool({"simulate-sweep"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--scene", "airplane"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--bits", "12"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--frames", "0"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--mode", "strobe"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--preset", "huge"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--crosstalk", "0.5"}).status == 2);
  CHECK(run_tool({"simulate-sweep", "--out", dir.string(), "--backscatter-variation", "-1"}).status == 2);
  tool_test::write_file(dir / "file", std::string("x"));
  const auto r = run_tool({"simulate-sweep", "--out", (dir / "file").string(), "--preset", "compact"});
  CHECK(r.status == 1);
  CHECK(r.err.find((dir / "file").string()) != std::string::npos);
  const auto h = run_tool({"help", "simulate-sweep"});
  CHECK(h.status == 0);
  CHECK(h.out.find("truth_centres.csv") != std::string::npos);
  CHECK(run_tool({"--help"}).out.find("simulate-sweep") != std::string::npos);
}
