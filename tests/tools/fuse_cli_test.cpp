// Tests of `ridgeline fuse` (tools/ridgeline/fuse_cmd.cpp): a small simulated sweep
// (sim/sweep_scene.hpp's compact scene, 320 x 240, 16 frames) written as the command's files
// (frame_<n>.ppm, the laser planes CSV, the lights file, a calibration file); the fused
// depth.pfm against the simulator's truth, points.ply and depth.png, and bad inputs.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/laser_planes_file.hpp"
#include "ridgeline/io/lights_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"
#include "tool_test_support.hpp"

namespace fuse_cli_test {

using namespace ridgeline;
using tool_test::fs::path;

struct written_sweep {
  path dir;
  std::vector<sim::sweep_truth_pixel> truth;
  sim::sweep_scene scene;
};

// The compact scene with 12 frames, written under `name`.
written_sweep write_sweep(const std::string& name) {
  written_sweep ws;
  ws.dir = tool_test::fresh_dir(name);
  sim::sweep_scene s = sim::compact_sweep_scene(sim::sweep_object_kind::shell);
  ws.scene = s;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> render(n);
  ws.truth.assign(n, sim::sweep_truth_pixel{});
  const sim::sweep_static st{render.data(), ws.truth.data(), n};
  REQUIRE(sim::precompute_sweep(s, st) == status::ok);
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  tool_test::fs::create_directories(ws.dir / "frames");
  std::vector<sweep::frame_plane> planes;
  for (std::int32_t f = 0; f < s.laser.frame_count; ++f) {
    std::vector<std::uint8_t> img(3 * n);
    REQUIRE(sim::render_sweep_frame(s, st, f, sim::sweep_frame_options{}, mutable_rgb_view<std::uint8_t>{img.data(), w, h, 3 * w, 8}) ==
            status::ok);
    REQUIRE(io::write_ppm_file((ws.dir / "frames" / ("frame_" + std::to_string(f) + ".ppm")).string(),
                               rgb_view<std::uint8_t>(img.data(), w, h, 3 * w))
                .ok());
    planes.push_back(sim::sweep_plane(s, f));
  }
  std::string csv;
  REQUIRE(io::format_laser_planes_csv(planes, csv).ok());
  tool_test::write_file(ws.dir / "lasers.csv", csv);
  REQUIRE(io::write_lights_file((ws.dir / "lights.json").string(), s.lights).ok());
  io::calibration_file cf;
  cf.method = "truth";
  cf.cal.camera = s.camera.intrinsics;
  cf.cal.image_width_px = w;
  cf.cal.image_height_px = h;
  REQUIRE(io::write_calibration_json_file((ws.dir / "camera.json").string(), cf).ok());
  return ws;
}

std::vector<std::string> args_for(const path& dir, const path& out) {
  return {"fuse", "--calib", (dir / "camera.json").string(), "--lasers", (dir / "lasers.csv").string(), "--frames",
          (dir / "frames").string(), "--lights", (dir / "lights.json").string(), "--out", out.string()};
}

TEST_CASE("ridgeline fuse: the fused depth of a simulated sweep against the truth") {
  const written_sweep ws = write_sweep("fuse_ok");
  const path out = ws.dir / "out";
  const tool_test::run_result r = tool_test::run_tool(args_for(ws.dir, out));
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.out.find("fused depth") != std::string::npos);
  const io::pfm_read_result pfm = io::read_pfm_file((out / "depth.pfm").string());
  REQUIRE(pfm.ok());
  CHECK(pfm.image.channels == 1);
  REQUIRE(pfm.image.width_px == ws.scene.camera.width_px);
  REQUIRE(pfm.image.height_px == ws.scene.camera.height_px);
  double s2 = 0.0;
  long known = 0, truth = 0;
  for (std::size_t i = 0; i < pfm.image.samples.size(); ++i) {
    const float z = pfm.image.samples[i];
    if (std::isfinite(ws.truth[i].depth_mm)) ++truth;
    if (!std::isfinite(z)) continue;
    REQUIRE(std::isfinite(ws.truth[i].depth_mm));  // nothing invented where there is no surface
    s2 += (z - ws.truth[i].depth_mm) * (z - ws.truth[i].depth_mm);
    ++known;
  }
  const double rms = std::sqrt(s2 / static_cast<double>(known));
  MESSAGE("fuse on the compact sweep: RMS " << rms << " mm over " << known << " of " << truth << " px with truth");
  CHECK(rms < 0.15);
  CHECK(known > truth / 2);
  // points.ply: one vertex per known pixel.
  const std::string ply = tool_test::read_file(out / "points.ply");
  CHECK(ply.find("element vertex " + std::to_string(known) + "\n") != std::string::npos);
  const std::string png = tool_test::read_file(out / "depth.png");
  REQUIRE(png.size() > 8);
  CHECK(png.compare(1, 3, "PNG") == 0);
}

TEST_CASE("ridgeline fuse: bad input names the file and the problem") {
  const written_sweep ws = write_sweep("fuse_bad");
  const path out = ws.dir / "out";
  SUBCASE("a frame without a plane") {
    std::vector<sweep::frame_plane> planes;
    for (std::int32_t f = 0; f < ws.scene.laser.frame_count; ++f)
      if (f != 3) planes.push_back(sim::sweep_plane(ws.scene, f));
    std::string csv;
    REQUIRE(io::format_laser_planes_csv(planes, csv).ok());
    tool_test::write_file(ws.dir / "lasers.csv", csv);
    const tool_test::run_result r = tool_test::run_tool(args_for(ws.dir, out));
    CHECK(r.status == 1);
    CHECK(r.err.find("lasers.csv") != std::string::npos);
    CHECK(r.err.find("no plane for frame 3") != std::string::npos);
  }
  SUBCASE("frames of different sizes") {
    std::vector<std::uint8_t> small(3 * 100 * 80, 50);
    REQUIRE(io::write_ppm_file((ws.dir / "frames" / "frame_5.ppm").string(), rgb_view<std::uint8_t>(small.data(), 100, 80, 300)).ok());
    const tool_test::run_result r = tool_test::run_tool(args_for(ws.dir, out));
    CHECK(r.status == 1);
    CHECK(r.err.find("frame_5.ppm") != std::string::npos);
    CHECK(r.err.find("different sizes") != std::string::npos);
  }
  SUBCASE("the image size is not the calibration's") {
    io::calibration_file cf;
    cf.cal.camera = ws.scene.camera.intrinsics;
    cf.cal.image_width_px = 640;
    cf.cal.image_height_px = 480;
    REQUIRE(io::write_calibration_json_file((ws.dir / "camera.json").string(), cf).ok());
    const tool_test::run_result r = tool_test::run_tool(args_for(ws.dir, out));
    CHECK(r.status == 1);
    CHECK(r.err.find("camera.json is for 640 x 480") != std::string::npos);
  }
  SUBCASE("a corrupt lights file and a folder without frames") {
    tool_test::write_file(ws.dir / "lights.json", std::string("{\"format\": \"nope\"}"));
    tool_test::run_result r = tool_test::run_tool(args_for(ws.dir, out));
    CHECK(r.status == 1);
    CHECK(r.err.find("lights.json") != std::string::npos);
    REQUIRE(io::write_lights_file((ws.dir / "lights.json").string(), ws.scene.lights).ok());
    tool_test::fs::remove_all(ws.dir / "frames");
    tool_test::fs::create_directories(ws.dir / "frames");
    r = tool_test::run_tool(args_for(ws.dir, out));
    CHECK(r.status == 1);
    CHECK(r.err.find("no frame_<n>.ppm files") != std::string::npos);
  }
  SUBCASE("a missing option is a usage error") {
    std::vector<std::string> a = args_for(ws.dir, out);
    a.resize(a.size() - 2);
    const tool_test::run_result r = tool_test::run_tool(a);
    CHECK(r.status == 2);
    CHECK(r.err.find("--out is required") != std::string::npos);
  }
  CHECK_FALSE(tool_test::fs::exists(out / "depth.pfm"));
}

TEST_CASE("ridgeline help fuse") {
  const tool_test::run_result r = tool_test::run_tool({"help", "fuse"});
  CHECK(r.status == 0);
  CHECK(r.out.find("depth.pfm") != std::string::npos);
}

}  // namespace fuse_cli_test
