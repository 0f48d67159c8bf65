// `ridgeline volume`, run as a child process on depth maps written by the io library: the
// box and spherical cap of depth_scene.hpp under every threshold and plane mode, bad files,
// usage errors, and a table overflow that must be an error.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "depth_scene.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
namespace io = ridgeline::io;


using tool_test::run_result;
run_result run_volume_tool(const std::vector<std::string>& args) {
  std::vector<std::string> a{"volume"};
  a.insert(a.end(), args.begin(), args.end());
  return tool_test::run_tool(a);
}

// A region of the report, read by finding keys in the JSON text (independent of the writer's
// code: only the documented field names are used).
struct json_region {
  double volume_mm3 = 0, above_threshold_mm3 = 0, area_mm2 = 0, max_height_mm = 0, cx = 0, cy = 0;
};

double number_after(const std::string& s, std::size_t at) {
  while (at < s.size() && (s[at] == ' ' || s[at] == '[')) ++at;
  return std::strtod(s.c_str() + at, nullptr);
}

double field(const std::string& s, const std::string& key, std::size_t from = 0) {
  const std::size_t at = s.find("\"" + key + "\":", from);
  REQUIRE_MESSAGE(at != std::string::npos, key);
  return number_after(s, at + key.size() + 3);
}

std::vector<json_region> regions_of(const std::string& json) {
  std::vector<json_region> out;
  std::size_t at = json.find("\"regions\": [");
  REQUIRE(at != std::string::npos);
  for (;;) {
    at = json.find("{\"id\":", at);
    if (at == std::string::npos) break;
    json_region r;
    r.volume_mm3 = field(json, "volume_mm3", at);
    r.above_threshold_mm3 = field(json, "volume_above_threshold_mm3", at);
    r.area_mm2 = field(json, "area_mm2", at);
    r.max_height_mm = field(json, "max_height_mm", at);
    const std::size_t c = json.find("\"centroid_mm\": [", at);
    REQUIRE(c != std::string::npos);
    r.cx = number_after(json, c + 16);
    r.cy = number_after(json, json.find(',', c + 16) + 1);
    out.push_back(r);
    ++at;
  }
  return out;
}

struct scene_result {
  json_region box, cap;
  double threshold_um = 0;
  std::string json;
};

// Runs volume with extra options on the scene and finds the box and the cap by centroid.
scene_result run_scene(const fs::path& dir, const std::vector<std::string>& extra) {
  const std::string json_path = (dir / "report.json").string();
  std::vector<std::string> args{"--map", dir.string(), "--json", json_path};
  args.insert(args.end(), extra.begin(), extra.end());
  const run_result r = run_volume_tool(args);
  REQUIRE_MESSAGE(r.exited, "killed by signal " << r.signal);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.out.find("volume_mm3") != std::string::npos);
  scene_result s;
  s.json = tool_test::read_file(json_path);
  s.threshold_um = field(s.json, "threshold_um");
  const std::vector<json_region> regions = regions_of(s.json);
  REQUIRE(regions.size() == 2);
  for (const json_region& g : regions) {
    if (std::fabs(g.cx - depth_scene::box_cx_mm) < 0.5 && std::fabs(g.cy - depth_scene::box_cy_mm) < 0.5)
      s.box = g;
    else if (std::fabs(g.cx - 28.0) < 0.5 && std::fabs(g.cy - 15.0) < 0.5)
      s.cap = g;
    else
      FAIL("a region at an unexpected place: " << g.cx << ", " << g.cy);
  }
  MESSAGE("threshold " << s.threshold_um << " um: box " << s.box.volume_mm3 << " mm3, cap " << s.cap.volume_mm3
                       << " mm3 (truth 96, " << depth_scene::cap_volume_mm3() << ")");
  return s;
}

fs::path write_scene(const std::string& name) {
  const fs::path dir = tool_test::fresh_dir(name);
  io::depth_map_data d = depth_scene::make();
  const io::outcome o = io::write_depth_map_dir(dir.string(), d.view());
  REQUIRE_MESSAGE(o.ok(), o.error);
  return dir;
}

}  // namespace

TEST_CASE("ridgeline volume: box and cap on a tilted plane, fixed threshold, auto and ROI planes") {
  const fs::path dir = write_scene("volume_scene");
  const double cap_truth = depth_scene::cap_volume_mm3();
  for (const std::vector<std::string>& plane :
       {std::vector<std::string>{}, std::vector<std::string>{"--plane", "roi:300,0,379,299"}}) {
    const scene_result s = run_scene(dir, [&] {
      std::vector<std::string> a{"--threshold-um", "100"};
      a.insert(a.end(), plane.begin(), plane.end());
      return a;
    }());
    CHECK(s.threshold_um == 100);
    // Box: 96 mm3 exactly in the scene; the noise (+-3 um, zero mean) and plane error move the
    // sum by < 0.01 mm3.
    CHECK(std::fabs(s.box.volume_mm3 - 96.0) < 0.05);
    CHECK(s.box.area_mm2 == doctest::Approx(48.0));
    CHECK(std::fabs(s.box.max_height_mm - 2.0) < 0.006);
    CHECK(std::fabs(s.box.cx - 9.0) < 1e-6);
    CHECK(std::fabs(s.box.cy - 8.0) < 1e-6);
    // Cap: above the threshold, the discrete truth at T = 100 um within 0.05 mm3, the analytic
    // volume within 0.5 % (the rim below T holds about pi a T^2 / slope = 0.165 mm3); with the
    // rim (6 cells, the default) the analytic volume within 0.1 %.
    CHECK(std::fabs(s.cap.above_threshold_mm3 - depth_scene::cap_discrete_volume_mm3(100.0)) < 0.05);
    CHECK(std::fabs(s.cap.above_threshold_mm3 - cap_truth) < 0.005 * cap_truth);
    CHECK(std::fabs(s.cap.volume_mm3 - cap_truth) < 0.001 * cap_truth);
    CHECK(std::fabs(s.cap.cx - 28.0) < 0.02);
    CHECK(std::fabs(s.cap.cy - 15.0) < 0.02);
  }
  const scene_result roi = run_scene(dir, {"--threshold-um", "100", "--plane", "roi:300,0,379,299"});
  CHECK(roi.json.find("\"roi_cells\": [300, 0, 379, 299]") != std::string::npos);
}

TEST_CASE("ridgeline volume: Otsu 1D and 3D thresholds") {
  const fs::path dir = write_scene("volume_scene_otsu");
  // 1D Otsu: the threshold lies between the plane and the object heights; every box cell is
  // 2 mm high, so the box is whole; the cap loses its rim below T, which the discrete truth at
  // the reported T gives (0.05 mm3 as above).
  const scene_result a = run_scene(dir, {"--otsu", "1d"});
  CHECK(a.threshold_um > 20);
  CHECK(a.threshold_um < 2000);
  CHECK(a.json.find("\"mode\": \"otsu-1d\"") != std::string::npos);
  CHECK(std::fabs(a.box.volume_mm3 - 96.0) < 0.05);
  CHECK(std::fabs(a.cap.above_threshold_mm3 - depth_scene::cap_discrete_volume_mm3(a.threshold_um)) < 0.05);
  // 3D Otsu also needs the 3x3 mean and median above their thresholds: box corner cells (4 of
  // 9 neighbours inside, median on the plane) drop out, 4 x 0.02 mm3; and the rim of the cap
  // below the thresholds; on the smooth cap mean and median are close to the height, so the
  // highest of the three thresholds decides: the discrete truth there, within one ring of rim
  // cells (~80 cells x T: 1 %).
  const scene_result b = run_scene(dir, {"--otsu", "3d"});
  CHECK(b.json.find("\"mode\": \"otsu-3d\"") != std::string::npos);
  const double t3 = std::fmax(b.threshold_um, std::fmax(field(b.json, "mean_threshold_um"), field(b.json, "median_threshold_um")));
  MESSAGE("3D Otsu thresholds: height " << b.threshold_um << ", mean " << field(b.json, "mean_threshold_um")
                                        << ", median " << field(b.json, "median_threshold_um") << " um");
  CHECK(std::fabs(b.box.volume_mm3 - 96.0) < 0.2);
  CHECK(std::fabs(b.cap.above_threshold_mm3 - depth_scene::cap_discrete_volume_mm3(t3)) < 0.01 * depth_scene::cap_volume_mm3());
}

TEST_CASE("ridgeline volume: plane none, filters, and an empty result") {
  // An untilted scene written without a plane: heights already relative to the datum.
  const fs::path dir = tool_test::fresh_dir("volume_flat");
  io::depth_map_data d = depth_scene::make(0);
  for (std::int32_t j = 0; j < d.height_cells; ++j)
    for (std::int32_t i = 0; i < d.width_cells; ++i) {
      std::int32_t& v = d.heights_um[static_cast<std::size_t>(j) * d.width_cells + i];
      if (v == ridgeline::depth_invalid_um) continue;
      v = static_cast<std::int32_t>(std::floor((depth_scene::in_box(i, j) ? 2000.0 : 0.0) +
                                               depth_scene::cap_height_um(i, j) + 0.5));
    }
  REQUIRE(io::write_depth_map_dir(dir.string(), d.view()).ok());
  const scene_result s = run_scene(dir, {"--plane", "none", "--threshold-um", "0"});
  CHECK(s.json.find("\"plane\": {\"mode\": \"none\"") != std::string::npos);
  CHECK(s.box.volume_mm3 == doctest::Approx(96.0));
  CHECK(std::fabs(s.cap.above_threshold_mm3 - depth_scene::cap_discrete_volume_mm3(0.0)) < 0.01);
  // Every region filtered out: status 0, an empty regions array, the drops counted.
  const run_result r = run_volume_tool({"--map", dir.string(), "--plane", "none", "--threshold-um", "0",
                                        "--min-height-um", "5000", "--json", (dir / "r.json").string()});
  CHECK(r.status == 0);
  const std::string json = tool_test::read_file(dir / "r.json");
  CHECK(json.find("\"regions\": []") != std::string::npos);
  CHECK(json.find("\"dropped_low\": 2") != std::string::npos);
  CHECK(r.out.find("total 0 regions") != std::string::npos);
}

TEST_CASE("ridgeline volume: bad inputs exit 1 with a message naming the file") {
  const fs::path dir = write_scene("volume_bad");
  const std::string json = tool_test::read_file(dir / "depth.json");
  const std::string pgm = tool_test::read_file(dir / "depth.pgm");
  auto expect_bad = [&](const fs::path& d, const std::string& needle) {
    const run_result r = run_volume_tool({"--map", d.string()});
    REQUIRE(r.exited);
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find("ridgeline volume: " + d.string() + ": ") == 0, r.err);
    CHECK_MESSAGE(r.err.find(needle) != std::string::npos, r.err);
  };
  expect_bad(dir / "missing", "depth.json: cannot open");

  const fs::path no_pgm = tool_test::fresh_dir("volume_bad_nopgm");
  tool_test::write_file(no_pgm / "depth.json", json);
  expect_bad(no_pgm, "depth.pgm: cannot open");

  const fs::path cut = tool_test::fresh_dir("volume_bad_cut");
  tool_test::write_file(cut / "depth.json", json);
  tool_test::write_file(cut / "depth.pgm", pgm.substr(0, pgm.size() / 2));
  expect_bad(cut, "depth.pgm: truncated pixel data");

  const fs::path garbage = tool_test::fresh_dir("volume_bad_garbage");
  tool_test::write_file(garbage / "depth.json", json);
  tool_test::write_file(garbage / "depth.pgm", std::string("GIF89a....."));
  expect_bad(garbage, "depth.pgm: not a PGM file");

  const fs::path mismatch = tool_test::fresh_dir("volume_bad_mismatch");
  std::string j = json;
  j.replace(j.find("\"width\": 400"), 12, "\"width\": 399");
  tool_test::write_file(mismatch / "depth.json", j);
  tool_test::write_file(mismatch / "depth.pgm", pgm);
  expect_bad(mismatch, "depth.pgm: 400 x 300 cells, but depth.json says 399 x 300");

  const fs::path syntax = tool_test::fresh_dir("volume_bad_syntax");
  tool_test::write_file(syntax / "depth.json", json.substr(0, json.size() / 2));
  tool_test::write_file(syntax / "depth.pgm", pgm);
  expect_bad(syntax, "depth.json: line ");

  const fs::path roi_dir = dir;
  const run_result r = run_volume_tool({"--map", roi_dir.string(), "--plane", "roi:0,0,500,10"});
  CHECK(r.status == 1);
  CHECK(r.err.find("not inside the 400 x 300 map") != std::string::npos);

  const run_result w = run_volume_tool({"--map", dir.string(), "--json", (dir / "no" / "such" / "r.json").string()});
  CHECK(w.status == 1);
  CHECK(w.err.find("cannot create") != std::string::npos);
}

TEST_CASE("ridgeline volume: more separate pieces than labels is an error, not a truncation") {
  // 520 x 520 cells with an isolated high cell at every (even, even) position: 67600 separate
  // pieces (8-connected), more than the 65536 labels.
  const fs::path dir = tool_test::fresh_dir("volume_overflow");
  io::depth_map_data d;
  d.width_cells = 520;
  d.height_cells = 520;
  d.dx_um = d.dy_um = 50;
  d.heights_um.resize(520 * 520);
  for (std::int32_t j = 0; j < 520; ++j)
    for (std::int32_t i = 0; i < 520; ++i)
      d.heights_um[static_cast<std::size_t>(j) * 520 + i] = (i % 2 == 0 && j % 2 == 0) ? 300 : 0;
  REQUIRE(io::write_depth_map_dir(dir.string(), d.view()).ok());
  const run_result r = run_volume_tool({"--map", dir.string(), "--plane", "none", "--threshold-um", "100",
                                        "--json", (dir / "r.json").string()});
  REQUIRE(r.exited);
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("more than 65536 provisional labels") != std::string::npos, r.err);
  CHECK_FALSE(fs::exists(dir / "r.json"));
}

TEST_CASE("ridgeline volume: usage errors exit 2") {
  const fs::path dir = write_scene("volume_usage");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{}, {"--map"}, {"--map", dir.string(), "--threshold-um", "10", "--otsu", "1d"},
        {"--map", dir.string(), "--otsu", "2d"}, {"--map", dir.string(), "--plane", "roi:1,2,3"},
        {"--map", dir.string(), "--plane", "roi:5,0,4,10"}, {"--map", dir.string(), "--plane", "best"},
        {"--map", dir.string(), "--threshold-um", "x"}, {"--map", dir.string(), "--min-area-mm2", "-1"},
        {"--map", dir.string(), "--frobnicate"}, {"--map", dir.string(), "extra"}}) {
    const run_result r = run_volume_tool(args);
    CHECK(r.status == 2);
    CHECK(r.err.find("ridgeline volume: ") == 0);
  }
  const run_result h = run_volume_tool({"--help"});
  CHECK(h.status == 0);
  CHECK(h.out.find("usage: ridgeline volume --map DIR") == 0);
}
